#pragma once
// Robot-obstacle and arm-arm distance queries over a Model's link volumes: the input of the
// controller's avoidance tasks. Buffers and warm-start caches live here, one per simulation;
// bounding spheres cull pairs that cannot be nearest (or are beyond a cutoff).
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "geometry/distance.h"
#include "geometry/volume.h"
#include "model/kinematic_tree.h"
#include "world/model.h"

namespace tg::world {

struct ObstacleDistance {
  int volume = -1;    // index into Model::link_volumes
  int link = -1;      // tree link
  int obstacle = -1;  // nearest obstacle, -1 when none within the cutoff
  geometry::DistanceOutput result;  // a = link volume, b = obstacle
};

struct LinkPairDistance {
  int volume_a = -1, volume_b = -1;
  int link_a = -1, link_b = -1;
  geometry::DistanceOutput result;  // +inf distance when culled beyond the cutoff
};

struct ProximityStats {
  long long queries = 0;  // GJK calls
  long long culled = 0;   // pairs skipped by bounding spheres
};

// The true smallest distance between the robot's link volumes and any present human capsule.
struct HumanDistance {
  double distance = std::numeric_limits<double>::infinity();  // +inf when nobody is there
  int link = -1, human = -1, segment = -1;
  Vec3 link_point = Vec3::Zero(), human_point = Vec3::Zero();
};
class State;
class Proximity;
// `prox` must be a Proximity of s's model; its links are updated to s here. Its buffers hold the
// humans' volumes between calls: no allocation while the humans' volumes stay as many.
HumanDistance nearest_human(Proximity& prox, const State& s);

class Proximity {
 public:
  explicit Proximity(std::shared_ptr<const Model> model);

  // World-frame link volumes for the current link poses.
  void update_links(const model::KinematicsData& kin);
  const std::vector<geometry::Volume>& world_volumes() const { return world_; }

  // Per link volume, the nearest obstacle (volumes in world). Obstacles farther than `cutoff`
  // are not reported. `out` keeps its capacity across calls.
  void nearest_obstacles(std::span<const geometry::Volume> obstacles, double cutoff, std::vector<ObstacleDistance>& out);

  // Pairs between the arms and within an arm (leaving out the pairs the model's self-collision
  // table disables, as MoveIt's SRDF would: self_collision.h). Pairs beyond `cutoff` report +inf.
  void link_pairs(double cutoff, std::vector<LinkPairDistance>& out);
  const std::vector<std::pair<int, int>>& pair_list() const { return pairs_; }

  const ProximityStats& stats() const { return stats_; }

 private:
  std::shared_ptr<const Model> model_;
  std::vector<geometry::Volume> world_;
  std::vector<geometry::BoundingSphere> spheres_;
  std::vector<geometry::DistanceCache> obstacle_cache_;  // volume-major, grows with the obstacles
  std::size_t cache_obstacles_ = 0;
  std::vector<std::pair<int, int>> pairs_;
  std::vector<geometry::DistanceCache> pair_cache_;
  ProximityStats stats_;
  // nearest_human's volumes, their human and segment, and its distances.
  std::vector<geometry::Volume> human_volumes_;
  std::vector<std::pair<int, int>> human_ids_;
  std::vector<ObstacleDistance> human_nearest_;
  friend HumanDistance nearest_human(Proximity& prox, const State& s);
};

// The capsules (and carried boxes) of every present human as volumes, and (when ids is given)
// the human and segment of each: out's contents are replaced, its volumes' storage reused.
void human_volumes(const State& s, std::vector<geometry::Volume>& out, std::vector<std::pair<int, int>>* ids = nullptr);

// A prop as an obstacle volume at its pose (cylinders become capsules).
geometry::Volume prop_volume(const PropSpec& prop, const Pose& X_WP);

}  // namespace tg::world
