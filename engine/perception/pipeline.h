#pragma once
// The perception chain of the paper's section 3.1, per camera frame set: background
// subtraction -> depth to world points (with voxel downsampling, all cameras merged) -> robot
// self-filter -> Euclidean clustering -> tracked KCCD volumes (Algorithm 1). Only what the
// depth images show reaches the obstacles; every sub-stage is timed (the rows of Table 1).
// Buffers live here and are reused frame after frame.
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "core/clock.h"
#include "core/cpu.h"
#include "core/types.h"
#include "geometry/tracker.h"
#include "geometry/volume.h"
#include "perception/clustering.h"
#include "perception/voxel_grid.h"

namespace tg::perception {

// A pinhole depth camera as perception sees it: intrinsics and pose (x right, y down, z forward).
struct DepthCamera {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Pose X_WC = Pose::Identity();
};

// One depth image (metres along the optical axis; 0 or NaN = no measurement) and the time it
// was captured (NaN: unknown; the chain then takes params.frame_period between frame sets).
struct DepthView {
  DepthCamera camera;
  const float* depth = nullptr;
  double stamp = std::numeric_limits<double>::quiet_NaN();
};

struct PerceptionParams {
  // Foreground: closer than the background by more than a + b z^2 (z the background depth), so
  // that the sensor's noise, which grows with z^2, is not taken for an object.
  double bg_threshold = 0.03, bg_threshold_z2 = 0.012;
  double min_depth = 0.3, max_depth = 6.0;  // m: depths outside are ignored
  double voxel = 0.02;                       // m: downsampling cell (0 = keep every point)
  // Self-filter: points within margin + margin_z2 z^2 of a robot link volume are the robot.
  double self_margin = 0.03, self_margin_z2 = 0.008;
  ClusterParams cluster{0.15, 20, 1000000};  // wide: sensor shadows cut limbs off the body by a few cm
  geometry::TrackParams track;
  double inflate = 0.02;  // m added to every obstacle volume's radius (conservative margin)
  // Self-filter accounting: a point the self-filter removes within near_person of a track's
  // last volume (from the frame set before) is counted as removed near a person.
  double near_person = 0.3;  // m
  // A track whose cluster vanishes within the self-filter's margin plus coast_reach of a link
  // volume is hidden by the filter: it coasts (track.max_coast frames) instead of retiring.
  double coast_reach = 0.1;  // m
  double frame_period = 1.0 / 30.0;  // s between frame sets whose views carry no stamps
};

void validate(const PerceptionParams& p);

// The parameters by name, as Lua options and `--set` name them: bg_threshold, bg_threshold_z2,
// min_depth, max_depth, voxel, self_margin, self_margin_z2, tolerance, min_points, max_points,
// r_init, r_step, n_max, match_distance, drop_distance, max_missed, max_coast, velocity_smoothing,
// inflate, near_person, coast_reach, frame_period. tg::Error for an
// unknown name (listing the known ones) or a count that is not a whole number.
void set_param(PerceptionParams& p, const std::string& name, double value);
const std::vector<std::string>& param_names();

// Sub-stage timings of the chain, the rows of the paper's Table 1.
struct PerceptionTimings {
  StageStats background, self_filter, cloud, clustering, volumes, total;
};

class Perception {
 public:
  explicit Perception(const PerceptionParams& params = {});

  // Background model: per camera, per pixel the nearest depth seen over the learning frames
  // (frames of the scene without people, the robot masked out). Call begin, then learn with
  // each camera's frames (any number), then the model is used by every later update.
  void begin_background(int cameras);
  void learn_background(int camera, const DepthView& view);
  // Or no background for a camera: every valid depth of its frames is foreground (recorded
  // frames of a scene that was never seen empty).
  void no_background(int camera, int width, int height);
  bool has_background() const { return !background_.empty(); }

  // One frame set: the views in camera order, the robot's link volumes in the world frame.
  // tg::Error when a view does not match its background (size) or the model is missing.
  void update(std::span<const DepthView> views, std::span<const geometry::Volume> robot);
  // The same in two halves, so that a step can time them as its own stages: background
  // subtraction, cloud, self-filter and clustering; then the tracked volumes of those clusters.
  void update_clusters(std::span<const DepthView> views, std::span<const geometry::Volume> robot);
  void update_volumes();

  // A point cloud that is already in the world frame (a PCD file, say): voxel downsampling,
  // self-filter, clustering and volumes, the background stage skipped. `depth` stands for the
  // camera depth in the self-filter's depth-dependent margin. tg::Error on a non-finite point.
  void update_points(std::span<const Vec3> points, std::span<const geometry::Volume> robot, double depth = 0.0);

  // Forget the tracks (frames that follow are unrelated to those before).
  void reset_tracks();

  // Stages of recorded data's own (`twinguard perceive`: crop box, plane removal), none by
  // default. `keep` is asked about every point deprojected from a depth view (the camera's index
  // in the set, the point in the world frame) before downsampling, inside the cloud stage;
  // `select` gets the downsampled cloud of update or update_points (world frame) and clears the
  // entries of the points to leave out, before the self-filter.
  struct CloudStages {
    std::function<bool(int camera, const Vec3& p_W)> keep;
    std::function<void(std::span<const Vec3> cloud, std::vector<std::uint8_t>& keep)> select;
  };
  void set_cloud_stages(CloudStages stages) { stages_ = std::move(stages); }

  const std::vector<Vec3>& cloud() const { return cloud_; }  // after the self-filter
  const EuclideanClustering& clusters() const { return clustering_; }
  // Obstacle volumes of this frame (tracked; inflated), and the tracks behind them.
  std::span<const geometry::Volume> obstacles() const { return {obstacles_.data(), obstacle_count_}; }
  const std::vector<geometry::Track>& tracks() const { return tracker_.tracks(); }
  int tracks_born() const { return tracker_.born(); }  // since the last reset_tracks()
  const PerceptionTimings& timings() const { return timings_; }
  const PerceptionParams& params() const { return params_; }
  // Counts of this frame: foreground pixels, cloud points before / after the self-filter.
  long long foreground_pixels() const { return foreground_; }
  long long points_before_filter() const { return points_before_; }
  // Pixels with a depth (> 0, finite) in a camera's background model (0 without one).
  long long background_pixels(int camera) const;

  // Self-filter accounting. Points of this frame set that the self-filter removed within
  // params.near_person of a track's last volume (a person beside or behind a link), and their
  // sum over every frame set so far.
  long long removed_near_person() const { return removed_near_; }
  long long removed_near_person_total() const { return removed_near_total_; }
  // Clusters left out for being larger than max_points, over every frame set: objects the
  // volumes did not see.
  long long large_clusters_dropped_total() const { return large_clusters_total_; }
  // Tracks coasting in this frame set: their clusters vanished beside a link's filter volume.
  int coasting_tracks() const { return coasting_; }
  bool coasting() const { return coasting_ > 0; }
  // Time (s of frame sets) during which at least one track was coasting.
  double hidden_s() const { return hidden_s_; }
  // Speed (m/s) of each obstacle, in obstacles() order; NaN for a track born this frame set.
  std::span<const double> obstacle_speeds() const { return speeds_; }
  // Time between this frame set and the one before (stamps, or params.frame_period).
  double frame_dt() const { return frame_dt_; }

 private:
  void add_point(const Vec3& p);                 // with the range check
  void check_voxel_range(const Vec3& p) const;  // tg::Error for a point beyond the grid's cells
  // One image row's foreground points into the voxels (see the definition); the baseline and
  // the AVX2 build of one body (core/cpu.h).
  void add_row_points(const float* depth, const std::uint8_t* fg, std::size_t W, const Vec3& o, const Vec3& ray0,
                      const Vec3& step, double inv);
  void add_row_points_baseline(const float* depth, const std::uint8_t* fg, std::size_t W, const Vec3& o,
                               const Vec3& ray0, const Vec3& step, double inv);
  TG_AVX2_TARGET void add_row_points_avx2(const float* depth, const std::uint8_t* fg, std::size_t W, const Vec3& o,
                                          const Vec3& ray0, const Vec3& step, double inv);
  void add_row_points_body(const float* depth, const std::uint8_t* fg, std::size_t W, const Vec3& o, const Vec3& ray0,
                           const Vec3& step, double inv);
  // One image row's foreground points by coordinate (columns, world x, y, z, depth, voxel cells).
  struct RowPoints {
    std::vector<std::uint32_t> u;
    std::vector<double> x, y, z, depth;
    std::vector<std::uint32_t> cx, cy, cz;  // biased
    void resize(std::size_t n) {
      if (u.size() >= n) return;
      u.resize(n);
      x.resize(n);
      y.resize(n);
      z.resize(n);
      depth.resize(n);
      cx.resize(n);
      cy.resize(n);
      cz.resize(n);
    }
  };
  RowPoints row_points_;
  void begin_cloud();  // empties the cloud and the voxel grid
  void end_cloud();    // voxel centroids into the cloud
  void select_cloud(); // stages_.select on the downsampled cloud
  CloudStages stages_;
  std::vector<std::uint8_t> selected_;
  void filter_and_cluster(std::span<const geometry::Volume> robot, double t_start);  // self-filter, clustering
  double clusters_start_ = -1.0;  // when the clusters of the pending update_volumes began
  PerceptionParams params_;
  std::vector<std::vector<float>> background_;
  std::vector<int> bg_size_;  // width, height per camera (pairs)
  std::vector<std::vector<std::uint8_t>> foreground_mask_;
  std::vector<std::vector<float>> bg_limit_;  // per camera and pixel: foreground below this depth
  // Voxel grid of the merged cloud: per voxel the sum and count of its points.
  VoxelGrid voxels_;
  std::vector<Vec3> raw_, cloud_;
  std::vector<double> raw_depth_;  // camera depth of each raw point (for the margins), without voxels
  double cloud_zmax_ = 0.0;        // the largest depth of the frame's points, with voxels
  std::vector<geometry::BoundingSphere> robot_spheres_;
  std::vector<geometry::BoundingSphere> group_spheres_;  // around groups of robot_spheres_ (the self-filter)
  std::vector<double> link_blocks_, group_blocks_;       // the links and groups, four a block (pipeline.cpp)
  std::vector<double> self_margin_;                      // per raw point its margin (no voxels)
  std::vector<std::uint8_t> self_state_;                 // per raw point: on, off or to be asked exactly
  void frame_time(std::span<const DepthView> views);  // frame_dt_ of a new frame set
  std::vector<geometry::Volume> robot_;                 // the link volumes of the pending update_volumes
  double robot_margin_ = 0.0;                           // the self-filter's largest margin of that frame set
  std::vector<geometry::BoundingSphere> track_spheres_;  // last tracks, grown by near_person
  std::vector<long long> bg_valid_;                      // per camera: background pixels with a depth
  long long removed_near_ = 0, removed_near_total_ = 0;
  long long large_clusters_total_ = 0;
  int coasting_ = 0;
  double hidden_s_ = 0.0;
  std::vector<double> speeds_;
  double frame_dt_ = 0.0;
  double last_stamp_ = std::numeric_limits<double>::quiet_NaN();
  EuclideanClustering clustering_;
  std::vector<std::vector<Vec3>> cluster_points_;
  std::vector<std::span<const Vec3>> cluster_spans_;
  geometry::VolumeTracker tracker_;
  std::vector<geometry::Volume> obstacles_;  // the first obstacle_count_ are this frame set's
  std::size_t obstacle_count_ = 0;
  PerceptionTimings timings_;
  long long foreground_ = 0, points_before_ = 0;
};

}  // namespace tg::perception
