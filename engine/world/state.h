#pragma once
// One simulation's mutable state (DESIGN.md Model/State split): its own Bullet world, joint
// positions and velocities, commands, time, per-stage timings and numeric warnings.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/clock.h"
#include "core/types.h"
#include "model/kinematic_tree.h"
#include "world/model.h"

namespace tg::world {

struct Contact {
  std::string body_a, body_b;  // link or prop names
  Vec3 p_W_a = Vec3::Zero(), p_W_b = Vec3::Zero();
  Vec3 n_W = Vec3::Zero();     // from b to a
  double distance = 0.0;       // negative when penetrating
};

// Numeric trouble, counted instead of thrown (a tuning run then scores 0 instead of crashing).
struct Warnings {
  std::int64_t non_finite_command = 0;  // a NaN/inf joint velocity command was replaced by 0
  std::int64_t non_finite_state = 0;    // the physics produced NaN/inf; the state was reset
  std::int64_t velocity_clamped = 0;    // commands scaled down to the joint velocity limits
  // Physics faults, measured on the joints after each step: a joint faster than
  // kOverspeedFactor times its limit (interpenetration, a violent push), and a joint moving
  // more than kPushedFraction of its limit away from its command (a contact pushing it).
  std::int64_t joint_overspeed = 0;     // steps
  double overspeed_max_ratio = 0.0;     // the largest |qd| / qd_max seen in any step
  std::int64_t joint_pushed = 0;        // steps
  static constexpr double kOverspeedFactor = 1.1, kPushedFraction = 0.5;
  std::int64_t total() const { return non_finite_command + non_finite_state; }
};

class State {
 public:
  explicit State(std::shared_ptr<const Model> model);
  ~State();
  State(const State&) = delete;
  State& operator=(const State&) = delete;

  const Model& model() const { return *model_; }
  const std::shared_ptr<const Model>& model_ptr() const { return model_; }

  // Teleports the joints (velocities become 0); each q is clamped into its limits.
  void set_q(const VecX& q);
  // Joint velocity command held until the next call. Scaled down (keeping its direction)
  // so that no joint exceeds its velocity limit; NaN entries become 0 and are counted.
  void command(const VecX& u);
  void step();

  const VecX& q() const { return q_; }
  const VecX& qd() const { return qd_; }
  const VecX& u() const { return u_; }
  double time() const { return time_; }
  std::int64_t steps() const { return steps_; }

  const model::KinematicsData& kinematics() const { return kin_; }
  const Pose& link_pose(int tree_link) const { return kin_.X_WL[static_cast<std::size_t>(tree_link)]; }
  // 6 x dof world-frame Jacobian of p_W on the link (J_W is resized once if needed).
  void jacobian(int tree_link, const Vec3& p_W, Mat6X& J_W) const;
  // The link frame as the physics engine holds it (for checks against kinematics).
  Pose physics_link_pose(int tree_link);

  // Props: kinematic ones can be moved; any prop can be removed. Accessing a removed prop
  // is a tg::Error.
  bool prop_removed(int prop) const;
  Pose prop_pose(int prop) const;
  void set_prop_pose(int prop, const Pose& X_WP);
  void remove_prop(int prop);

  // Humans: each has a motion timeline (edited from scripts) and the keypoints it gives at the
  // current time; their capsules are kinematic bodies in the physics (they push dynamic props
  // and arms, nothing pushes them). Call refresh_humans() after editing a timeline.
  int human_count() const { return static_cast<int>(humans_.size()); }
  HumanMotion& human_motion(int h);
  const HumanPose& human_pose(int h) const;
  // Capsule `segment` of human h (world frame): axis end points and radius.
  void human_capsule(int h, int segment, Vec3& a, Vec3& b, double& radius) const;
  // The box human h carries now (world frame: its centre frame and half sides); false when it
  // carries none (or is not there).
  bool human_box(int h, Pose& X_WB, Vec3& half) const;
  void refresh_humans();

  // Current contacts between robot links, props, humans and the floor (collision detection runs
  // here in kinematic mode, where the physics is not stepped).
  std::vector<Contact> contacts();

  std::uint64_t hash() const;
  // A number that changes whenever anything visible changes (joints, props, humans); unique
  // across States, so a cache keyed on it never confuses two simulations.
  std::uint64_t revision() const { return revision_; }
  const StageTimings& timings() const { return timings_; }
  StageTimings& timings() { return timings_; }
  const Warnings& warnings() const { return warnings_; }

 private:
  struct Physics;
  void check_prop(int prop, const char* what) const;
  void read_back();
  void sync_physics();  // kinematic mode: copy q into the physics engine when it is read
  void check_human(int h, const char* what) const;

  std::shared_ptr<const Model> model_;
  std::unique_ptr<Physics> physics_;
  VecX q_, qd_, u_;
  VecX q_ref_;  // dynamic mode: the servo's position reference
  bool physics_stale_ = false;  // kinematic mode: Bullet's joints lag q_
  void touch();
  double time_ = 0.0;
  std::int64_t steps_ = 0;
  std::uint64_t revision_ = 0;
  model::KinematicsData kin_;
  std::vector<HumanMotion> humans_;
  std::vector<HumanPose> human_poses_;
  StageTimings timings_{};
  Warnings warnings_;
};

}  // namespace tg::world
