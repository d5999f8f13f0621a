#pragma once
// Tracking obstacle volumes over sensor frames (paper, end of section 3.2): each cluster is
// matched to last frame's volume; the match starts from the previous volume, adds the points
// it does not cover, drops its support points that are too far from the current data, and
// runs Algorithm 1 again. Unmatched clusters start tracks; tracks unseen for too long retire.
#include <span>
#include <vector>

#include "geometry/fit_volume.h"

namespace tg::geometry {

struct TrackParams {
  FitParams fit;
  double match_distance = 0.3;  // m, largest centroid jump between frames for a match
  double drop_distance = 0.05;  // m, previous support points farther from the data are dropped
  int max_missed = 3;           // frames a track survives without a cluster
};

void validate(const TrackParams& p);

struct Track {
  int id = 0;
  Volume volume;
  Vec3 centroid = Vec3::Zero();
  int age = 0;     // frames since birth
  int missed = 0;  // consecutive frames without a cluster
  int cluster = -1;  // index of this frame's cluster, -1 when missed
};

class VolumeTracker {
 public:
  explicit VolumeTracker(const TrackParams& params = {});
  // One sensor frame: every cluster is a span of world points. tg::Error for bad points.
  void update(const std::vector<std::span<const Vec3>>& clusters);
  const std::vector<Track>& tracks() const { return tracks_; }
  int born() const { return born_; }
  int retired() const { return retired_; }
  const TrackParams& params() const { return params_; }

 private:
  TrackParams params_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
  int born_ = 0, retired_ = 0;
};

}  // namespace tg::geometry
