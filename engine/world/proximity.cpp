#include "world/proximity.h"

#include "world/state.h"

#include <limits>

#include "core/error.h"

namespace tg::world {

geometry::Volume prop_volume(const PropSpec& p, const Pose& X) {
  if (p.shape == model::ShapeKind::Mesh) throw Error("prop '" + p.name + "': no volume for this shape");
  model::Shape s = prop_shape(p);
  s.X_LS = X;
  return shape_volume(s, {});
}

Proximity::Proximity(std::shared_ptr<const Model> model) : model_(std::move(model)) {
  const auto& lv = model_->link_volumes;
  world_.resize(lv.size());
  spheres_.resize(lv.size());
  for (std::size_t i = 0; i < lv.size(); ++i) world_[i] = lv[i].volume;
  model::KinematicsData kin;
  kin.resize(model_->tree);
  forward_kinematics(model_->tree, VecX::Zero(model_->dof()), kin);
  update_links(kin);
  // The pairs: between arms (not base to base), and within an arm those its self-collision
  // table checks.
  for (std::size_t i = 0; i < lv.size(); ++i)
    for (std::size_t j = i + 1; j < lv.size(); ++j) {
      const int li = lv[i].link, lj = lv[j].link;
      if (li == lj) continue;
      if (lv[i].robot != lv[j].robot) {
        // Two fixed bases never move relative to each other.
        if (model_->tree.link(li).parent < 0 && model_->tree.link(lj).parent < 0) continue;
      } else if (model_->self_collision_disabled(li, lj)) {
        continue;  // adjacent, or in collision at the default pose, always or never (self_collision.h)
      }
      pairs_.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  pair_cache_.assign(pairs_.size(), {});
}

void Proximity::update_links(const model::KinematicsData& kin) {
  const auto& lv = model_->link_volumes;
  for (std::size_t i = 0; i < lv.size(); ++i) {
    geometry::transform_points(kin.X_WL[static_cast<std::size_t>(lv[i].link)], lv[i].volume.points, world_[i].points);
    world_[i].radius = lv[i].volume.radius;
    spheres_[i] = geometry::bounding_sphere(world_[i].points, world_[i].radius);
  }
}

void Proximity::nearest_obstacles(std::span<const geometry::Volume> obstacles, double cutoff,
                                  std::vector<ObstacleDistance>& out) {
  const std::size_t nv = world_.size();
  if (obstacles.size() > cache_obstacles_) {
    // Grow the warm-start table (rare: when more obstacles appear than ever before).
    std::vector<geometry::DistanceCache> grown(nv * obstacles.size());
    for (std::size_t v = 0; v < nv; ++v)
      for (std::size_t o = 0; o < cache_obstacles_; ++o) grown[v * obstacles.size() + o] = obstacle_cache_[v * cache_obstacles_ + o];
    obstacle_cache_ = std::move(grown);
    cache_obstacles_ = obstacles.size();
  }
  // Obstacle bounding spheres, on the stack for the usual handful.
  constexpr std::size_t kLocal = 32;
  geometry::BoundingSphere local[kLocal];
  std::vector<geometry::BoundingSphere> heap;
  geometry::BoundingSphere* osph = local;
  if (obstacles.size() > kLocal) {
    heap.resize(obstacles.size());
    osph = heap.data();
  }
  for (std::size_t o = 0; o < obstacles.size(); ++o) osph[o] = geometry::bounding_sphere(obstacles[o].points, obstacles[o].radius);
  out.resize(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    ObstacleDistance& r = out[v];
    r.volume = static_cast<int>(v);
    r.link = model_->link_volumes[v].link;
    r.obstacle = -1;
    r.result = {};
    r.result.distance = std::numeric_limits<double>::infinity();
    double best = cutoff;
    for (std::size_t o = 0; o < obstacles.size(); ++o) {
      const double lower = (spheres_[v].center - osph[o].center).norm() - spheres_[v].radius - osph[o].radius;
      if (lower >= best) {
        ++stats_.culled;
        continue;
      }
      ++stats_.queries;
      const auto d = geometry::distance(world_[v], obstacles[o], &obstacle_cache_[v * cache_obstacles_ + o]);
      if (d.distance < best) {
        best = d.distance;
        r.obstacle = static_cast<int>(o);
        r.result = d;
      }
    }
  }
}

void Proximity::link_pairs(double cutoff, std::vector<LinkPairDistance>& out) {
  out.resize(pairs_.size());
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    const auto [a, b] = pairs_[k];
    LinkPairDistance& r = out[k];
    r.volume_a = a;
    r.volume_b = b;
    r.link_a = model_->link_volumes[static_cast<std::size_t>(a)].link;
    r.link_b = model_->link_volumes[static_cast<std::size_t>(b)].link;
    const auto& sa = spheres_[static_cast<std::size_t>(a)];
    const auto& sb = spheres_[static_cast<std::size_t>(b)];
    if ((sa.center - sb.center).norm() - sa.radius - sb.radius >= cutoff) {
      ++stats_.culled;
      r.result = {};
      r.result.distance = std::numeric_limits<double>::infinity();
      continue;
    }
    ++stats_.queries;
    r.result = geometry::distance(world_[static_cast<std::size_t>(a)], world_[static_cast<std::size_t>(b)], &pair_cache_[k]);
  }
}

void human_volumes(const State& s, std::vector<geometry::Volume>& out, std::vector<std::pair<int, int>>* ids) {
  std::size_t n = 0;
  auto next = [&]() -> geometry::Volume& {
    if (n == out.size()) out.emplace_back();
    return out[n++];
  };
  if (ids) ids->clear();
  for (int h = 0; h < s.human_count(); ++h) {
    if (!s.human_pose(h).present) continue;
    for (int seg = 0; seg < kHumanSegments; ++seg) {
      Vec3 a, b;
      double r;
      s.human_capsule(h, seg, a, b, r);
      geometry::set_capsule(next(), a, b, r);
      if (ids) ids->emplace_back(h, seg);
    }
    Pose X_WB;
    Vec3 half;
    if (s.human_box(h, X_WB, half)) {
      geometry::set_box(next(), X_WB, 2.0 * half);
      if (ids) ids->emplace_back(h, kHumanBoxSegment);
    }
  }
  out.resize(n);
}

HumanDistance nearest_human(Proximity& prox, const State& s) {
  std::vector<geometry::Volume>& vols = prox.human_volumes_;
  std::vector<std::pair<int, int>>& ids = prox.human_ids_;
  human_volumes(s, vols, &ids);
  HumanDistance best;
  if (vols.empty()) return best;
  prox.update_links(s.kinematics());
  std::vector<ObstacleDistance>& out = prox.human_nearest_;
  prox.nearest_obstacles(vols, std::numeric_limits<double>::infinity(), out);
  for (const auto& o : out) {
    if (o.obstacle < 0 || o.result.distance >= best.distance) continue;
    best.distance = o.result.distance;
    best.link = o.link;
    best.human = ids[static_cast<std::size_t>(o.obstacle)].first;
    best.segment = ids[static_cast<std::size_t>(o.obstacle)].second;
    best.link_point = o.result.point_a;
    best.human_point = o.result.point_b;
  }
  return best;
}

}  // namespace tg::world
