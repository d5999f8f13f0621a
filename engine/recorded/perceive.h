#pragma once
// The perception chain on recorded data (`twinguard perceive`, tg.perceive): depth PNGs and
// PCD clouds in, per frame the clusters (PCD and PLY, coloured and labelled), the volumes
// (JSON) and an image of both over the depth frame (or a top view of a cloud) out.
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "core/clock.h"
#include "geometry/volume.h"
#include "perception/pipeline.h"

namespace tg::recorded {

// The frame a crop box or top view is in: the cloud's own (a PCD's points as stored, the
// sensor's; a depth frame's camera: x right, y down, z forward), or the world (a PCD's points
// through its VIEWPOINT, a depth frame's through its pose or trajectory).
enum class Frame { Cloud, World };

// An axis-aligned box: points with lo <= p <= hi on every axis are inside.
struct CropBox {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
};

// "cloud" or "world"; tg::Error naming `option` otherwise.
Frame parse_frame(const std::string& text, const std::string& option);

// How option names are spelt in messages: `--crop-frame` on the command line, `crop_frame` in Lua.
enum class Spelling { Lua, CommandLine };

struct PerceiveOptions {
  std::vector<std::string> inputs;      // depth PNGs and PCD files, one frame each, in order
  std::string intrinsics;               // JSON for every PNG without an X.json beside it
  std::optional<double> depth_scale;    // units per metre, overriding the JSON's
  std::string trajectory;               // Redwood .log: the pose of the k-th depth frame
  std::vector<std::string> background;  // depth PNGs of the scene without the obstacles (or folders of them)
  bool independent = false;             // frames are unrelated: no tracking from one to the next
  int cameras = 1;                      // > 1: depth PNGs come in frame sets of this many cameras
  perception::PerceptionParams params;
  // Clouds take params.min_depth and max_depth (along z in the cloud frame) only when given:
  // their defaults are a depth camera's range.
  bool min_depth_given = false, max_depth_given = false;
  // The perception parameters the user named (--set, tg.perceive's options): one that does not
  // apply to these inputs (the self-filter's, with no robot here; the background's, without a
  // background; the tracker's, with independent frames) is an error, not silence.
  std::vector<std::string> params_given;
  std::optional<CropBox> crop;          // keep the points inside it
  std::optional<Frame> crop_frame;      // the box's frame (default Frame::Cloud)
  std::optional<double> plane_tolerance;  // remove planes (PCL's SACSegmentation): inlier distance, m
  std::optional<int> planes;            // at most this many planes, largest first (default 1)
  std::optional<int> plane_min_points;  // a plane of fewer points stays (default 1000)
  std::optional<Frame> top_view;        // a cloud's image (default: World with a VIEWPOINT, else Cloud)
  std::string out_dir;                  // required; created when missing
};

// A plane taken out of a frame's cloud: a x + b y + c z + d = 0 in the world frame ((a, b, c)
// of length 1, d >= 0) and the points of the downsampled cloud it held.
struct RemovedPlane {
  Eigen::Vector4d coefficients = Eigen::Vector4d::Zero();
  long long points = 0;
};

// A stage's timings over the frames it ran on.
struct NamedStage {
  std::string name;
  StageStats stats;
};

struct FrameResult {
  std::string input, stem;          // the (first) file of the frame, and the name of its outputs
  std::vector<std::string> inputs;   // every file of the frame set (camera order)
  bool cloud_file = false;           // a PCD, not a depth image
  long long valid_pixels = 0;        // depth frames: pixels with a measurement
  long long foreground = 0;          // depth frames: pixels in front of the background, in the depth range
  long long points_read = 0;         // PCD: the points of the file, finite or not
  long long non_finite = 0;          // PCD: non-finite points left out
  long long outside_depth = 0;       // PCD: points, depth frames: valid pixels, outside the depth range
  long long outside_crop = 0;        // points outside the crop box
  long long voxels = 0;              // cloud points after downsampling (every point kept at voxel 0)
  std::vector<RemovedPlane> planes;  // the planes removed, largest first
  long long smaller_plane = 0;       // the points of the plane left for being under plane_min_points
  long long clustered = 0;           // points that clustering saw (voxels less the planes')
  std::vector<int> cluster_sizes;    // points per cluster, largest first: cluster label k + 1
  // Components clustering left out: below min_points (noise), above max_points (an object the
  // volumes then do not see), and their points.
  int small_clusters = 0, large_clusters = 0;
  long long small_cluster_points = 0, large_cluster_points = 0;
  std::vector<geometry::Volume> volumes;
  std::vector<int> track_ids;
  std::vector<int> volume_labels;    // the cluster label of each volume (0: its track found no cluster in this frame)
  std::vector<int> volume_missed;    // per volume: frames since its track last had a cluster (0: this frame)
  std::vector<char> volume_coasting; // per volume: missed while hidden beside the robot (perception.md)
  double total_ms = 0.0;
};

struct PerceiveResult {
  std::vector<FrameResult> frames;
  std::vector<NamedStage> stages;  // the stages that ran, in chain order, then "total"
};

// The rules of the options themselves, as the command line and tg.perceive report them: inputs
// and an output folder given, cameras 1..16, a depth scale > 0 when given, the crop box and
// plane removal's numbers, every option applying to the inputs given (no background, intrinsics,
// depth scale or trajectory for clouds alone, no top view for depth frames alone), the
// perception parameters (perception::validate). tg::Error naming the first that fails, the
// option spelt as `spelling` writes it.
void validate(const PerceiveOptions& options, Spelling spelling = Spelling::Lua);

// The crop box's own rule (finite bounds, each min below its max): tg::Error naming `option`.
void check_crop(const CropBox& box, const std::string& option);

// Runs the chain over the inputs (after validate) and writes the files. tg::Error for bad input (a missing
// file, wrong bit depth, sizes that do not match, missing intrinsics, a corrupt PCD).
PerceiveResult perceive(const PerceiveOptions& options, std::ostream* log);

}  // namespace tg::recorded
