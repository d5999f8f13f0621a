#include "world/self_collision.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <numbers>

#include "core/error.h"
#include "core/json.h"
#include "core/hash.h"
#include "geometry/distance.h"
#include "geometry/volume.h"
#include "model/kinematic_tree.h"
#include "world/link_volumes.h"
#include "world/model.h"

namespace tg::world {
namespace {

// Uniform doubles in [0, 1) from splitmix64: the same stream on every platform.
class Stream {
 public:
  explicit Stream(std::uint64_t seed) : s_(seed) {}
  double next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }

 private:
  std::uint64_t s_;
};

std::uint64_t geometry_key(const model::RobotModel& robot, const SelfCollisionParams& p) {
  Hasher h;
  auto add_pose = [&](const Pose& X) { h.add_bytes(X.matrix().data(), sizeof(double) * 16); };
  for (const model::Link& l : robot.links) {
    h.add(static_cast<double>(l.collisions.size()));
    for (const model::Shape& s : l.collisions) {
      h.add(static_cast<double>(s.kind));
      add_pose(s.X_LS);
      h.add_bytes(s.box_size.data(), sizeof(double) * 3);
      h.add(s.radius);
      h.add(s.length);
      for (const Vec3& v : s.points) h.add_bytes(v.data(), sizeof(double) * 3);
    }
  }
  for (const model::Joint& j : robot.joints) {
    h.add(static_cast<double>(j.type));
    h.add(static_cast<double>(j.parent_link));
    h.add(static_cast<double>(j.child_link));
    add_pose(j.X_PJ);
    h.add_bytes(j.axis.data(), sizeof(double) * 3);
    h.add(j.lower);
    h.add(j.upper);
    h.add(static_cast<double>(j.mimic));
    h.add(j.mimic_multiplier);
    h.add(j.mimic_offset);
  }
  h.add(static_cast<double>(p.samples));
  h.add(p.always_fraction);
  h.add(static_cast<double>(p.seed));
  return h.value();
}

struct LinkGeometry {
  int robot_link = -1, tree_link = -1;
  std::vector<geometry::Volume> local, world;  // in the link frame, and posed
  geometry::BoundingSphere sphere;             // around all of the posed ones
};

bool overlap(const LinkGeometry& a, const LinkGeometry& b) {
  if ((a.sphere.center - b.sphere.center).norm() > a.sphere.radius + b.sphere.radius) return false;
  for (const geometry::Volume& va : a.world)
    for (const geometry::Volume& vb : b.world)
      if (geometry::distance(va, vb).distance <= 0.0) return true;
  return false;
}

void pose(const model::KinematicsData& kin, std::vector<LinkGeometry>& links) {
  std::vector<Vec3> all;
  for (LinkGeometry& g : links) {
    const Pose& X = kin.X_WL[static_cast<std::size_t>(g.tree_link)];
    all.clear();
    double r = 0.0;
    for (std::size_t k = 0; k < g.local.size(); ++k) {
      geometry::transform_points(X, g.local[k].points, g.world[k].points);
      g.world[k].radius = g.local[k].radius;
      r = std::max(r, g.local[k].radius);
      all.insert(all.end(), g.world[k].points.begin(), g.world[k].points.end());
    }
    g.sphere = geometry::bounding_sphere(all, r);
  }
}

SelfCollisionTable compute(const model::RobotModel& robot, const SelfCollisionParams& params) {
  const auto start = std::chrono::steady_clock::now();
  model::KinematicTree tree;
  tree.add_robot(robot, Pose::Identity());
  std::vector<int> tree_of(robot.links.size(), -1);
  for (int i = 0; i < tree.link_count(); ++i) tree_of[static_cast<std::size_t>(tree.link(i).robot_link)] = i;

  std::vector<LinkGeometry> links;
  for (std::size_t l = 0; l < robot.links.size(); ++l) {
    if (robot.links[l].collisions.empty()) continue;
    LinkGeometry g;
    g.robot_link = static_cast<int>(l);
    g.tree_link = tree_of[l];
    for (const model::Shape& s : robot.links[l].collisions) g.local.push_back(shape_volume(s, geometry::FitParams{}));
    g.world = g.local;
    links.push_back(std::move(g));
  }
  // Nearest ancestor with geometry, per robot link.
  auto geometric_parent = [&](int link) {
    for (int j = robot.links[static_cast<std::size_t>(link)].parent_joint; j >= 0;) {
      const int p = robot.joints[static_cast<std::size_t>(j)].parent_link;
      if (!robot.links[static_cast<std::size_t>(p)].collisions.empty()) return p;
      j = robot.links[static_cast<std::size_t>(p)].parent_joint;
    }
    return -1;
  };

  SelfCollisionTable table;
  table.links_with_geometry = static_cast<int>(links.size());
  struct Candidate {
    int a, b;  // indices into links
    int hits = 0;
  };
  std::vector<Candidate> open;
  model::KinematicsData kin;
  kin.resize(tree);
  const int n = tree.dof();
  VecX lo(n), hi(n);
  for (int jn : robot.dof_joints) {
    const model::Joint& j = robot.joints[static_cast<std::size_t>(jn)];
    lo[j.q_index] = j.has_limits ? j.lower : -std::numbers::pi;
    hi[j.q_index] = j.has_limits ? j.upper : std::numbers::pi;
  }
  forward_kinematics(tree, VecX::Zero(n).cwiseMax(lo).cwiseMin(hi), kin);
  pose(kin, links);
  for (std::size_t i = 0; i < links.size(); ++i)
    for (std::size_t k = i + 1; k < links.size(); ++k) {
      ++table.pairs_considered;
      const int a = std::min(links[i].robot_link, links[k].robot_link), b = std::max(links[i].robot_link, links[k].robot_link);
      if (geometric_parent(a) == b || geometric_parent(b) == a) table.disabled.push_back({a, b, PairReason::Adjacent, 0.0});
      else if (overlap(links[i], links[k])) table.disabled.push_back({a, b, PairReason::Default, 0.0});
      else open.push_back({static_cast<int>(i), static_cast<int>(k)});
    }
  Stream rng(params.seed);
  VecX q(n);
  for (int s = 0; s < params.samples && !open.empty(); ++s) {
    for (int i = 0; i < n; ++i) q[i] = lo[i] + (hi[i] - lo[i]) * rng.next();
    forward_kinematics(tree, q, kin);
    pose(kin, links);
    for (Candidate& c : open)
      if (overlap(links[static_cast<std::size_t>(c.a)], links[static_cast<std::size_t>(c.b)])) ++c.hits;
  }
  table.samples = params.samples;
  for (const Candidate& c : open) {
    const int a = std::min(links[static_cast<std::size_t>(c.a)].robot_link, links[static_cast<std::size_t>(c.b)].robot_link);
    const int b = std::max(links[static_cast<std::size_t>(c.a)].robot_link, links[static_cast<std::size_t>(c.b)].robot_link);
    const double fraction = params.samples > 0 ? static_cast<double>(c.hits) / params.samples : 0.0;
    if (params.samples > 0 && c.hits == 0) table.disabled.push_back({a, b, PairReason::Never, 0.0});
    else if (params.samples > 0 && fraction >= params.always_fraction) table.disabled.push_back({a, b, PairReason::Always, fraction});
  }
  std::sort(table.disabled.begin(), table.disabled.end(),
            [](const LinkPair& x, const LinkPair& y) { return std::tie(x.link_a, x.link_b) < std::tie(y.link_a, y.link_b); });
  table.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return table;
}

}  // namespace

const char* pair_reason_name(PairReason reason) {
  switch (reason) {
    case PairReason::Adjacent: return "adjacent";
    case PairReason::Default: return "default";
    case PairReason::Always: return "always";
    case PairReason::Never: return "never";
    case PairReason::Scene: return "scene";
    case PairReason::File: return "file";
  }
  return "?";
}

bool SelfCollisionTable::is_disabled(int link_a, int link_b) const {
  const int a = std::min(link_a, link_b), b = std::max(link_a, link_b);
  const auto it = std::lower_bound(disabled.begin(), disabled.end(), std::make_pair(a, b),
                                   [](const LinkPair& p, const std::pair<int, int>& k) {
                                     return std::tie(p.link_a, p.link_b) < std::tie(k.first, k.second);
                                   });
  return it != disabled.end() && it->link_a == a && it->link_b == b;
}

SelfCollisionTable compute_self_collision(const model::RobotModel& robot, const SelfCollisionParams& params) {
  if (params.samples < 0 || params.samples > 10000000)
    throw Error("self-collision samples must be between 0 and 10000000, got " + std::to_string(params.samples));
  if (!(params.always_fraction > 0.0 && params.always_fraction <= 1.0))
    throw Error("self-collision always_fraction must be in (0, 1], got " + std::to_string(params.always_fraction));
  static std::mutex mutex;
  static std::map<std::uint64_t, SelfCollisionTable> cache;
  const std::uint64_t key = geometry_key(robot, params);
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (auto it = cache.find(key); it != cache.end()) {
      SelfCollisionTable t = it->second;
      t.from_cache = true;
      t.seconds = 0.0;
      return t;
    }
  }
  SelfCollisionTable t = compute(robot, params);
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace(key, t);
  return t;
}

}  // namespace tg::world

namespace tg::world {

std::string self_collision_json(const Model& model) {
  JsonWriter w;
  w.begin_object();
  w.key("about").value(
      "Link pairs of each arm left out of self-collision (Bullet contacts and sim:link_pair_distances): adjacent = "
      "joined by a joint (through links without geometry), default = in collision at q = 0 clamped into the limits, "
      "always / never = in collision in at least 95 % / none of `samples` random poses (MoveIt's setup assistant's "
      "rules). In collision = KCCD link volumes at signed distance <= 0. scene = disabled by the scene. file = taken "
      "from the table file named in from_file (nothing computed: samples 0; that file holds the pairs' own reasons). "
      "Pairs between arms are all checked. Give this file back with tg.add_robot{self_collision = FILE} to use it as is.");
  w.key("robots").begin_array();
  for (std::size_t r = 0; r < model.robots.size(); ++r) {
    const RobotInstance& inst = model.robots[r];
    const SelfCollisionTable& t = model.self_collision[r];
    const std::string& px = inst.robot.prefix;
    auto name = [&](int link) { return inst.robot.links[static_cast<std::size_t>(link)].name.substr(px.size()); };
    w.begin_object();
    w.key("robot").value(inst.name);
    w.key("urdf").value(inst.robot.source);
    w.key("links_with_geometry").value(static_cast<long long>(t.links_with_geometry));
    w.key("pairs_considered").value(static_cast<long long>(t.pairs_considered));
    w.key("samples").value(static_cast<long long>(t.samples));
    w.key("seconds").value(t.seconds);
    w.key("from_cache").value(t.from_cache);
    w.key("from_file").value(t.from_file);
    w.key("disabled").begin_array();
    for (const LinkPair& p : t.disabled) {
      w.begin_object();
      w.key("a").value(name(p.link_a));
      w.key("b").value(name(p.link_b));
      w.key("reason").value(pair_reason_name(p.reason));
      if (p.reason == PairReason::Always) w.key("fraction").value(p.fraction);
      w.end_object();
    }
    w.end_array();
    w.key("checked").begin_array();
    std::vector<int> geo;
    for (std::size_t l = 0; l < inst.robot.links.size(); ++l)
      if (!inst.robot.links[l].collisions.empty()) geo.push_back(static_cast<int>(l));
    for (std::size_t i = 0; i < geo.size(); ++i)
      for (std::size_t k = i + 1; k < geo.size(); ++k)
        if (!t.is_disabled(geo[i], geo[k])) w.begin_array().value(name(geo[i])).value(name(geo[k])).end_array();
    w.end_array();
    w.end_object();
  }
  w.end_array();
  w.end_object();
  return w.str();
}

SelfCollisionOverride read_self_collision_json(const std::string& path, const std::string& robot) {
  const JsonValue doc = parse_json(read_text_file(path, "a self-collision table", 64u << 20), path);
  const JsonValue* robots = doc.is_object() ? doc.find("robots") : nullptr;
  if (!robots || !robots->is_array() || robots->array().empty())
    throw Error(path + ": not a self-collision table: expected an object with a non-empty \"robots\" array");
  const JsonValue* entry = nullptr;
  std::string names;
  for (const JsonValue& e : robots->array()) {
    const JsonValue* n = e.is_object() ? e.find("robot") : nullptr;
    if (!n || n->type() != JsonValue::Type::String) throw Error(path + ": every entry of \"robots\" needs a \"robot\" name");
    names += (names.empty() ? "'" : ", '") + n->string() + "'";
    if (n->string() == robot) entry = &e;
  }
  if (!entry && robots->array().size() == 1) entry = &robots->array().front();
  if (!entry) throw Error(path + ": no entry for robot '" + robot + "' (it has " + names + ")");
  const JsonValue* disabled = entry->find("disabled");
  if (!disabled || !disabled->is_array()) throw Error(path + ": robot entry has no \"disabled\" array");
  SelfCollisionOverride o;
  o.replace = true;
  o.source = path;
  for (std::size_t k = 0; k < disabled->array().size(); ++k) {
    const JsonValue& p = disabled->array()[k];
    const JsonValue* a = p.is_object() ? p.find("a") : nullptr;
    const JsonValue* b = p.is_object() ? p.find("b") : nullptr;
    if (!a || !b || a->type() != JsonValue::Type::String || b->type() != JsonValue::Type::String)
      throw Error(path + ": \"disabled\" entry " + std::to_string(k + 1) + " needs link names \"a\" and \"b\"");
    o.disable.emplace_back(a->string(), b->string());
  }
  return o;
}

}  // namespace tg::world
