#pragma once
// The immutable Model (DESIGN.md): robots with their base poses, props and physics settings,
// built once through ModelBuilder::compile() and shared read-only by any number of States.
#include <memory>
#include <string>
#include <vector>

#include "core/types.h"
#include "model/kinematic_tree.h"
#include "model/robot_model.h"
#include "world/human.h"
#include "world/link_volumes.h"
#include "world/self_collision.h"

namespace tg::world {

enum class SimMode { Dynamic, Kinematic };
// Static props never move; kinematic ones move where a script puts them; dynamic ones have mass
// and are pushed by arms and humans (in dynamic mode, where the physics is stepped).
enum class PropKind { Static, Kinematic, Dynamic };

const char* sim_mode_name(SimMode mode);
// The names scenes and the command line use ("dynamic", "box", ...); tg::Error naming the valid ones.
SimMode parse_sim_mode(const std::string& name);
PropKind parse_prop_kind(const std::string& name);
model::ShapeKind parse_prop_shape(const std::string& name);

struct PropSpec {
  std::string name;
  model::ShapeKind shape = model::ShapeKind::Box;
  Vec3 size = Vec3::Zero();  // box: full edge lengths
  double radius = 0.0;       // cylinder, sphere
  double length = 0.0;       // cylinder along its z axis
  Pose X_WP = Pose::Identity();
  PropKind kind = PropKind::Static;
  double mass = 0.0;  // kg, dynamic props only
  Eigen::Vector4d rgba{0.6, 0.6, 0.6, 1.0};
};

// A prop's geometry as a shape in its own frame (what physics, rendering and volumes are made of).
model::Shape prop_shape(const PropSpec& prop);

struct PhysicsSettings {
  double rate_hz = 1000.0;
  SimMode mode = SimMode::Dynamic;
  Vec3 gravity{0.0, 0.0, -9.81};
  bool floor = true;           // a static plane at z = 0
  bool self_collision = true;  // between the checked link pairs of one arm (self_collision.h) and between arms
  int self_collision_samples = 10000;  // random poses for the pair table (self_collision.h)
  double dt() const { return 1.0 / rate_hz; }
};

// A scene's changes to a robot's self-collision table. Links by URDF name, with or without the
// robot's prefix.
struct SelfCollisionOverride {
  bool replace = false;  // the table is `disable` alone (e.g. a self_collision.json read back)
  std::string source;    // where the pairs come from, for messages (a file, "tg.add_robot")
  std::vector<std::pair<std::string, std::string>> disable, enable;
};

struct RobotInstance {
  std::string name;  // e.g. "left"
  model::RobotModel robot;
  SelfCollisionOverride self_collision;
  Pose X_WB = Pose::Identity();
  int q_offset = 0;   // first generalized coordinate of this robot
  int tree_root = 0;  // tree link index of its root link
};

struct Model {
  std::vector<RobotInstance> robots;
  model::KinematicTree tree;
  std::vector<PropSpec> props;
  std::vector<HumanSpec> humans;
  PhysicsSettings settings;
  // Per generalized coordinate, from the URDF joints.
  std::vector<std::string> q_names;
  VecX q_lower, q_upper;  // -inf/+inf where unlimited
  VecX qd_max;            // +inf where unlimited
  VecX effort_max;        // +inf where unlimited
  // Collision geometry of every link as KCCD volumes in link frames (see link_volumes.h).
  std::vector<LinkVolume> link_volumes;
  // Per robot: its link pairs left out of self-collision (robot link indices), with reasons.
  std::vector<SelfCollisionTable> self_collision;

  int dof() const { return tree.dof(); }
  int find_robot(const std::string& name) const;
  int find_prop(const std::string& name) const;
  int find_human(const std::string& name) const;
  int find_q(const std::string& joint_name) const;
  // Tree link index of a link by its full name, or a tg::Error listing close names.
  int link_index(const std::string& name) const;
  // Whether tree links a and b are a pair the self-collision table leaves out (false across robots).
  bool self_collision_disabled(int tree_link_a, int tree_link_b) const;
};

// The links of robot `robot` that move (a joint above them) and have collision geometry: what
// an avoidance task of that arm watches, in link-volume order.
std::vector<int> moving_links(const Model& model, int robot);

// The mutable spec a scene assembles. compile() validates it and freezes it.
class ModelBuilder {
 public:
  void add_robot(const std::string& name, model::RobotModel robot, const Pose& X_WB,
                 SelfCollisionOverride self_collision = {});
  void add_prop(const PropSpec& prop);
  void add_human(const HumanSpec& human);
  void set_settings(const PhysicsSettings& settings);
  const PhysicsSettings& settings() const { return settings_; }
  bool frozen() const { return frozen_; }
  // tg::Error "cannot WHAT: the model is already compiled ..." once compile() has run.
  void require_open(const char* what) const;
  std::shared_ptr<const Model> compile();

 private:
  std::vector<RobotInstance> robots_;
  std::vector<PropSpec> props_;
  std::vector<HumanSpec> humans_;
  PhysicsSettings settings_;
  bool frozen_ = false;
};

}  // namespace tg::world
