#pragma once
// The perception chain on recorded data (`twinguard perceive`, tg.perceive): depth PNGs and
// PCD clouds in, per frame the clusters (PCD and PLY, coloured and labelled), the volumes
// (JSON) and an image of both over the depth frame (or a top view of a cloud) out.
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "geometry/volume.h"
#include "perception/pipeline.h"

namespace tg::recorded {

struct PerceiveOptions {
  std::vector<std::string> inputs;      // depth PNGs and PCD files, one frame each, in order
  std::string intrinsics;               // JSON for every PNG without an X.json beside it
  std::optional<double> depth_scale;    // units per metre, overriding the JSON's
  std::string trajectory;               // Redwood .log: the pose of the k-th depth frame
  std::vector<std::string> background;  // depth PNGs of the scene without the obstacles (or folders of them)
  bool independent = false;             // frames are unrelated: no tracking from one to the next
  int cameras = 1;                      // > 1: depth PNGs come in frame sets of this many cameras
  perception::PerceptionParams params;
  std::string out_dir;                  // required; created when missing
};

struct FrameResult {
  std::string input, stem;          // the (first) file of the frame, and the name of its outputs
  std::vector<std::string> inputs;   // every file of the frame set (camera order)
  bool cloud_file = false;           // a PCD, not a depth image
  long long valid_pixels = 0;        // depth frames: pixels with a measurement
  long long foreground = 0;          // depth frames: pixels in front of the background
  long long points = 0;              // cloud points after downsampling
  long long dropped = 0;             // PCD: non-finite points left out
  std::vector<int> cluster_sizes;    // points per cluster
  std::vector<geometry::Volume> volumes;
  std::vector<int> track_ids;
  double total_ms = 0.0;
};

struct PerceiveResult {
  std::vector<FrameResult> frames;
  perception::PerceptionTimings timings;
};

// The rules of the options themselves, as the command line and tg.perceive report them: inputs
// and an output folder given, cameras 1..16, a depth scale > 0 when given, the perception
// parameters (perception::validate). tg::Error naming the first that fails.
void validate(const PerceiveOptions& options);

// Runs the chain over the inputs (after validate) and writes the files. tg::Error for bad input (a missing
// file, wrong bit depth, sizes that do not match, missing intrinsics, a corrupt PCD).
PerceiveResult perceive(const PerceiveOptions& options, std::ostream* log);

}  // namespace tg::recorded
