#include "world/model.h"

#include <algorithm>

#include <cmath>
#include <limits>
#include <set>

#include "core/error.h"
#include "geometry/hull.h"

namespace tg::world {

std::vector<int> moving_links(const Model& m, int robot) {
  std::vector<int> out;
  for (const auto& lv : m.link_volumes)
    if (lv.robot == robot && m.tree.link(lv.link).parent >= 0 && std::find(out.begin(), out.end(), lv.link) == out.end())
      out.push_back(lv.link);
  return out;
}

model::Shape prop_shape(const PropSpec& p) {
  model::Shape s;
  s.kind = p.shape;
  s.box_size = p.size;
  s.radius = p.radius;
  s.length = p.length;
  s.rgba = p.rgba;
  return s;
}


const char* sim_mode_name(SimMode mode) { return mode == SimMode::Dynamic ? "dynamic" : "kinematic"; }

SimMode parse_sim_mode(const std::string& name) {
  if (name == "dynamic") return SimMode::Dynamic;
  if (name == "kinematic") return SimMode::Kinematic;
  throw Error("mode '" + name + "' is not one of dynamic, kinematic");
}

PropKind parse_prop_kind(const std::string& name) {
  if (name == "static") return PropKind::Static;
  if (name == "kinematic") return PropKind::Kinematic;
  if (name == "dynamic") return PropKind::Dynamic;
  throw Error("kind '" + name + "' is not one of static, kinematic, dynamic");
}

model::ShapeKind parse_prop_shape(const std::string& name) {
  if (name == "box") return model::ShapeKind::Box;
  if (name == "cylinder") return model::ShapeKind::Cylinder;
  if (name == "sphere") return model::ShapeKind::Sphere;
  throw Error("shape '" + name + "' is not one of box, cylinder, sphere");
}

int Model::find_robot(const std::string& name) const {
  for (std::size_t i = 0; i < robots.size(); ++i)
    if (robots[i].name == name) return static_cast<int>(i);
  return -1;
}

int Model::find_prop(const std::string& name) const {
  for (std::size_t i = 0; i < props.size(); ++i)
    if (props[i].name == name) return static_cast<int>(i);
  return -1;
}

int Model::find_human(const std::string& name) const {
  for (std::size_t i = 0; i < humans.size(); ++i)
    if (humans[i].name == name) return static_cast<int>(i);
  return -1;
}

int Model::find_q(const std::string& joint_name) const {
  for (std::size_t i = 0; i < q_names.size(); ++i)
    if (q_names[i] == joint_name) return static_cast<int>(i);
  return -1;
}

int Model::link_index(const std::string& name) const {
  const int i = tree.find_link(name);
  if (i >= 0) return i;
  std::string known;
  for (const auto& l : tree.links())
    if (known.size() < 400) known += (known.empty() ? "" : ", ") + l.name;
  throw Error("unknown link '" + name + "'; links are: " + known);
}

void ModelBuilder::require_open(const char* what) const {
  if (frozen_)
    throw Error(std::string("cannot ") + what + ": the model is already compiled (build the scene before compile())");
}

bool Model::self_collision_disabled(int a, int b) const {
  const model::TreeLink& la = tree.link(a);
  const model::TreeLink& lb = tree.link(b);
  if (la.robot != lb.robot) return false;
  return self_collision[static_cast<std::size_t>(la.robot)].is_disabled(la.robot_link, lb.robot_link);
}

namespace {

// The robot link a scene names (URDF name, with or without the prefix), or a tg::Error.
int override_link(const RobotInstance& r, const std::string& name) {
  const model::RobotModel& m = r.robot;
  const std::string from = r.self_collision.source.empty() ? "" : r.self_collision.source + ": ";
  int i = m.find_link(name);
  if (i < 0) i = m.find_link(m.prefix + name);
  if (i < 0) {
    std::string known;
    for (const auto& l : m.links) known += (known.empty() ? "" : ", ") + l.name.substr(m.prefix.size());
    throw Error(from + "robot '" + r.name + "': self-collision pair names link '" + name + "', which it does not have (links: " +
                known + ")");
  }
  if (m.links[static_cast<std::size_t>(i)].collisions.empty())
    throw Error(from + "robot '" + r.name + "': self-collision pair names link '" + name + "', which has no collision geometry");
  return i;
}

SelfCollisionTable self_collision_table(const RobotInstance& r, const PhysicsSettings& settings) {
  SelfCollisionTable t;
  if (!r.self_collision.replace) {
    SelfCollisionParams params;
    params.samples = settings.self_collision_samples;
    t = compute_self_collision(r.robot, params);
  } else {
    // A table given back: nothing is computed, its pairs are the file's (reason "file").
    for (const auto& link : r.robot.links) t.links_with_geometry += link.collisions.empty() ? 0 : 1;
    t.pairs_considered = t.links_with_geometry * (t.links_with_geometry - 1) / 2;
    t.from_file = r.self_collision.source;
  }
  const PairReason added = r.self_collision.replace ? PairReason::File : PairReason::Scene;
  auto key = [&](const std::pair<std::string, std::string>& p) {
    const int a = override_link(r, p.first), b = override_link(r, p.second);
    if (a == b) throw Error(r.self_collision.source + ": robot '" + r.name + "': self-collision pair '" + p.first + "', '" + p.second + "' names one link twice");
    return std::make_pair(std::min(a, b), std::max(a, b));
  };
  for (const auto& p : r.self_collision.disable) {
    const auto [a, b] = key(p);
    if (!t.is_disabled(a, b)) {
      t.disabled.push_back({a, b, added, 0.0});
      std::sort(t.disabled.begin(), t.disabled.end(),
                [](const LinkPair& x, const LinkPair& y) { return std::tie(x.link_a, x.link_b) < std::tie(y.link_a, y.link_b); });
    }
  }
  for (const auto& p : r.self_collision.enable) {
    const auto k = key(p);
    std::erase_if(t.disabled, [&](const LinkPair& x) { return x.link_a == k.first && x.link_b == k.second; });
  }
  return t;
}

}  // namespace

void ModelBuilder::add_robot(const std::string& name, model::RobotModel robot, const Pose& X_WB,
                             SelfCollisionOverride self_collision) {
  require_open("add a robot");
  if (name.empty()) throw Error("a robot needs a non-empty name");
  for (const auto& r : robots_)
    if (r.name == name) throw Error("robot name '" + name + "' is used twice");
  if (!all_finite(X_WB)) throw Error("robot '" + name + "': base pose has a non-finite value");
  // A collision mesh comes with all its vertices: its convex hull's are kept here, exactly (our
  // quickhull, Qhull where it declines), so the link volumes and Bullet's hull shapes cover
  // every vertex. Bullet's btConvexHullComputer, used before, moved hull vertices by up to 10 µm
  // (Drake's iiwa link 7), leaving mesh vertices outside the link volume.
  for (model::Link& link : robot.links)
    for (model::Shape& s : link.collisions) {
      if (s.kind != model::ShapeKind::Mesh || s.points.size() < 4) continue;
      const geometry::Hull h = geometry::convex_hull(s.points);
      if (h.kind != geometry::HullKind::Solid) continue;  // flat: every point is kept
      std::vector<Vec3> kept;
      kept.reserve(h.vertices.size());
      for (int i : h.vertices) kept.push_back(s.points[static_cast<std::size_t>(i)]);
      s.points = std::move(kept);
    }
  // The triangles of collision meshes were only for drawing links whose visual mesh is missing.
  for (model::Link& link : robot.links)
    for (model::Shape& s : link.collisions) s.triangles.clear();
  RobotInstance inst;
  inst.name = name;
  inst.robot = std::move(robot);
  inst.X_WB = X_WB;
  inst.self_collision = std::move(self_collision);
  robots_.push_back(std::move(inst));
}

void ModelBuilder::add_prop(const PropSpec& prop) {
  require_open("add a prop");
  const std::string where = "prop '" + prop.name + "'";
  if (prop.name.empty()) throw Error("a prop needs a non-empty name");
  for (const auto& p : props_)
    if (p.name == prop.name) throw Error("prop name '" + prop.name + "' is used twice");
  if (!all_finite(prop.X_WP)) throw Error(where + ": pose has a non-finite value");
  auto positive = [&](double v, const char* what) {
    if (!(std::isfinite(v) && v > 0.0)) throw Error(where + ": " + what + " must be a positive number");
  };
  switch (prop.shape) {
    case model::ShapeKind::Box:
      positive(prop.size.x(), "size x");
      positive(prop.size.y(), "size y");
      positive(prop.size.z(), "size z");
      break;
    case model::ShapeKind::Cylinder:
      positive(prop.radius, "radius");
      positive(prop.length, "length");
      break;
    case model::ShapeKind::Sphere: positive(prop.radius, "radius"); break;
    case model::ShapeKind::Mesh: throw Error(where + ": mesh props are not supported (use box, cylinder or sphere)");
  }
  if (prop.kind == PropKind::Dynamic && !(std::isfinite(prop.mass) && prop.mass > 0.0 && prop.mass < 1e4))
    throw Error(where + ": a dynamic prop needs a mass in (0, 10000) kg");
  props_.push_back(prop);
}

void ModelBuilder::add_human(const HumanSpec& h) {
  require_open("add a human");
  const std::string where = "human '" + h.name + "'";
  if (h.name.empty()) throw Error("a human needs a non-empty name");
  for (const auto& o : humans_)
    if (o.name == h.name) throw Error("human name '" + h.name + "' is used twice");
  if (!(std::isfinite(h.height) && h.height >= 0.5 && h.height <= 2.5))
    throw Error(where + ": height must be between 0.5 and 2.5 m, got " + std::to_string(h.height));
  if (!h.start.allFinite() || !std::isfinite(h.heading)) throw Error(where + ": start or heading is not finite");
  if (!h.box.isZero()) {
    if (!h.box.allFinite() || h.box.minCoeff() < 0.02 || h.box.maxCoeff() > 2.0)
      throw Error(where + ": box sides must be between 0.02 and 2 m (length along the forearm, width, height), got {" +
                  std::to_string(h.box.x()) + ", " + std::to_string(h.box.y()) + ", " + std::to_string(h.box.z()) + "}");
    if (h.box.x() <= kBoxGrip) throw Error(where + ": the box must be longer than the grip (" + std::to_string(kBoxGrip) + " m)");
  }
  if (h.box_hand != 0 && h.box_hand != 1) throw Error(where + ": box_hand must be 'left' or 'right'");
  humans_.push_back(h);
}

void ModelBuilder::set_settings(const PhysicsSettings& s) {
  require_open("change physics settings");
  if (!(std::isfinite(s.rate_hz) && s.rate_hz >= 10.0 && s.rate_hz <= 100000.0))
    throw Error("physics rate must be between 10 and 100000 Hz, got " + std::to_string(s.rate_hz));
  if (!s.gravity.allFinite()) throw Error("gravity has a non-finite value");
  if (s.self_collision_samples < 0 || s.self_collision_samples > 1000000)
    throw Error("self_collision_samples must be between 0 and 1000000, got " + std::to_string(s.self_collision_samples));
  settings_ = s;
}

std::shared_ptr<const Model> ModelBuilder::compile() {
  require_open("compile");
  auto m = std::make_shared<Model>();
  std::set<std::string> names;
  for (auto& r : robots_) {
    for (const auto& l : r.robot.links)
      if (!names.insert(l.name).second)
        throw Error("robot '" + r.name + "': link name '" + l.name + "' is used by another robot (load it with a prefix)");
    for (const auto& j : r.robot.joints)
      if (!names.insert(j.name).second)
        throw Error("robot '" + r.name + "': joint name '" + j.name + "' is used by another robot (load it with a prefix)");
  }
  const double inf = std::numeric_limits<double>::infinity();
  for (auto& r : robots_) {
    r.tree_root = m->tree.link_count();
    r.q_offset = m->tree.add_robot(r.robot, r.X_WB);
  }
  const int n = m->tree.dof();
  m->q_lower = VecX::Constant(n, -inf);
  m->q_upper = VecX::Constant(n, inf);
  m->qd_max = VecX::Constant(n, inf);
  m->effort_max = VecX::Constant(n, inf);
  for (const auto& r : robots_)
    for (int jn : r.robot.dof_joints) {
      const model::Joint& j = r.robot.joints[static_cast<std::size_t>(jn)];
      const int qi = r.q_offset + j.q_index;
      m->q_names.push_back(j.name);
      if (j.has_limits) {
        m->q_lower[qi] = j.lower;
        m->q_upper[qi] = j.upper;
      }
      if (j.velocity > 0.0) m->qd_max[qi] = j.velocity;
      if (j.effort > 0.0) m->effort_max[qi] = j.effort;
    }
  for (int li = 0; li < m->tree.link_count(); ++li) {
    const model::TreeLink& tl = m->tree.link(li);
    const RobotInstance& r = robots_[static_cast<std::size_t>(tl.robot)];
    for (const model::Shape& s : r.robot.links[static_cast<std::size_t>(tl.robot_link)].collisions)
      m->link_volumes.push_back({li, tl.robot, shape_volume(s, geometry::FitParams{})});
  }
  for (const auto& r : robots_) m->self_collision.push_back(self_collision_table(r, settings_));
  m->robots = robots_;
  m->props = props_;
  m->humans = humans_;
  m->settings = settings_;
  frozen_ = true;
  return m;
}

}  // namespace tg::world
