#pragma once
// Tracking obstacle volumes over sensor frames (paper, end of section 3.2): each cluster is
// matched to last frame's volume; the match starts from the previous volume, adds the points
// it does not cover, drops its support points that are too far from the current data, and
// runs Algorithm 1 again. Unmatched clusters start tracks; tracks unseen for too long retire.
// A track whose cluster vanishes beside a hiding volume (the robot's links, whose self-filter
// removes whatever comes close to them: a person reaching past an arm) is kept as it was,
// coasting, for longer than an unexplained miss. Each track carries a velocity estimate.
#include <cmath>
#include <limits>
#include <span>
#include <vector>

#include "geometry/fit_volume.h"
#include "geometry/volume.h"

namespace tg::geometry {

struct TrackParams {
  FitParams fit;
  double match_distance = 0.3;  // m, largest centroid jump between frames for a match
  double drop_distance = 0.05;  // m, previous support points farther from the data are dropped
  int max_missed = 3;           // frames a track survives without a cluster
  // Frames a track survives without a cluster while it is hidden (within the frame's reach of
  // a hiding volume, see TrackFrame): 30 = 1.0 s at 30 Hz.
  int max_coast = 30;
  // Weight of a new centroid displacement in the smoothed velocity, (0, 1] (1: no smoothing).
  double velocity_smoothing = 0.5;
};

void validate(const TrackParams& p);

struct Track {
  int id = 0;
  Volume volume;
  Vec3 centroid = Vec3::Zero();
  int age = 0;     // frames since birth
  int missed = 0;  // consecutive frames without a cluster
  int cluster = -1;  // index of this frame's cluster, -1 when missed
  // Missed this frame while hidden by a hiding volume: kept with its last volume.
  bool coasting = false;
  double hidden_s = 0.0;  // time it spent coasting, over its life
  // Centroid velocity (m/s), exponentially smoothed over the frames it was seen in; NaN until
  // it was seen twice (a newborn track), held while it is missed.
  Vec3 velocity = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  double since_seen_s = 0.0;  // time since its last cluster
  double speed() const { return velocity.norm(); }  // NaN for a newborn track
};

// What the tracker knows of a frame besides its clusters.
struct TrackFrame {
  double dt = 1.0 / 30.0;           // s since the previous frame (0: the same data again)
  std::span<const Volume> hiders;   // volumes that hide what comes close to them
  double reach = 0.0;               // m: a track this close to a hider (volume to volume) is hidden
};

class VolumeTracker {
 public:
  explicit VolumeTracker(const TrackParams& params = {});
  VolumeTracker(const VolumeTracker&) = delete;
  VolumeTracker& operator=(const VolumeTracker&) = delete;
  VolumeTracker(VolumeTracker&&) = default;
  VolumeTracker& operator=(VolumeTracker&&) = default;
  // One sensor frame: every cluster is a span of world points. tg::Error for bad points or a
  // negative or non-finite dt (before any track changes), or from a fit (then the tracks are
  // left part-updated: reset the tracker before its next frame). A missed track retires after max_missed frames, or max_coast
  // frames while it is hidden; velocities are updated only where dt > 0.
  void update(const std::vector<std::span<const Vec3>>& clusters, const TrackFrame& frame = {});
  const std::vector<Track>& tracks() const { return tracks_; }
  int born() const { return born_; }
  int retired() const { return retired_; }
  const TrackParams& params() const { return params_; }

 private:
  TrackParams params_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
  int born_ = 0, retired_ = 0;
  // Frame to frame (no allocation once they have grown): the clusters' centroids, the candidate
  // pairs, each track's cluster, the clusters taken, the retired tracks whose volumes' storage
  // the next births reuse, and the fits' buffers.
  struct Pair {
    double d;
    std::size_t track, cluster;
  };
  std::vector<Vec3> centroids_;
  std::vector<Pair> pairs_;
  std::vector<int> track_cluster_;
  std::vector<char> used_;
  std::vector<Track> spare_;
  FitScratch fit_;
  std::vector<Vec3> seed_;
};

}  // namespace tg::geometry
