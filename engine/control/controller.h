#pragma once
// The constraint-based controller of the paper's section 3.3: each task is a motion generator,
// a controller (Eq. 1 pose P-control or Eq. 2-4 potential-field avoidance) and a constraint
// (its weighted Jacobian rows). All tasks of both arms are stacked and solved together
// (Eq. 5-7); joint position and velocity limits shape the result. Nothing is allocated per cycle.
#include <array>
#include <span>
#include <string>
#include <vector>

#include "control/motion.h"
#include "control/qp.h"
#include "control/solver.h"
#include "model/kinematic_tree.h"

namespace tg::control {

using Vec6 = Eigen::Matrix<double, 6, 1>;

// Eq. 1 on one link frame (e.g. a flange), per-axis gains, saturation and weights (linear x, y,
// z then angular x, y, z; a weight of 0 frees that axis).
struct PoseTaskSpec {
  std::string name;
  int link = -1;
  MotionGenerator reference = FixedPose{Pose::Identity()};
  Vec6 kp = Vec6::Constant(1.0), ybar = Vec6::Constant(0.5), w = Vec6::Constant(1.0);
};

// Keeps the pose of `link` relative to `other` that it had when the task started (both arms
// moving together as when carrying an object; paper section 4.4). Its reference follows
// `other`'s pose; its rows are `link`'s own Jacobian, so only `link`'s chain moves for it (the
// other arm is followed, not driven).
struct KeepParallelSpec {
  std::string name;
  int link = -1, other = -1;
  Vec6 kp = Vec6::Constant(1.0), ybar = Vec6::Constant(0.5), w = Vec6::Constant(1.0);
};

// Eq. 2-4 and 8 for every listed link: a 3-row constraint on the control point of the link
// that is nearest an obstacle, active within d0, weighted (d0 - d) / d0.
struct AvoidSpec {
  std::string name;
  std::vector<int> links;
  Eigen::Vector3d kp = Eigen::Vector3d::Constant(0.05), ybar = Eigen::Vector3d::Constant(0.5);
  double d0 = 0.5;
  double alpha = 6.0;  // sigmoid steepness of Eq. 4
  // Velocity dampers (ControllerParams::avoidance = Damper): within d_i = d0, the link point
  // may approach the obstacle no faster than xi (d - ds) / (d0 - ds), and must move away when
  // nearer than ds.
  double ds = 0.05;  // m, the distance the damper keeps
  double xi = 0.5;   // m/s, the approach speed allowed at d0
};

// The nearest obstacle of one link, from the distance queries (world frame).
struct AvoidInput {
  int link = -1;
  double distance = 0.0;            // signed, < 0 when penetrating
  Vec3 link_point = Vec3::Zero();   // x_a: closest point on the link volume
  Vec3 obstacle_point = Vec3::Zero();  // x_0: closest point on the obstacle volume
  Vec3 away = Vec3::UnitX();        // unit, from the obstacle towards the link (valid for d <= 0)
  int obstacle = -1;                // index of the obstacle in the distance stage's list (-1: unknown)
};

struct LimitParams {
  double position_margin = 0.1;  // rad (or m): joints slow down linearly within it of a limit
  double velocity_scale = 1.0;   // fraction of the joint speed limits usable
};

// How avoidance tasks act. Field: the paper's, rows of the stack (Eq. 2-4, 8), an equality
// the damped least squares trades against the other tasks. Damper: Faverjon and Tournassoud's
// velocity dampers, one hard inequality per active link, d_dot = n^T J_p qd >= -xi (d - ds) /
// (d0 - ds), in a QP whose objective is the other tasks' stack (|A qd - y|^2 + lambda_max^2
// |qd|^2) and whose other constraints are the joint limits: position (through the speed
// allowed within position_margin of a limit), speed, and acceleration (|qd - qd_prev| <=
// acceleration * dt). One slack s >= 0, shared by every damper row and weighted by rho in the
// objective, keeps the QP feasible when no motion satisfies all dampers (a person too near on
// every side): s > 0 is reported as infeasible.
enum class AvoidanceMethod { Field, Damper };
const char* avoidance_method_name(AvoidanceMethod m);
AvoidanceMethod parse_avoidance_method(const std::string& name);  // "field" | "damper"

struct DamperParams {
  double acceleration = 20.0;  // rad/s^2 (m/s^2 prismatic), every joint; 0: no acceleration bound
  double rho = 1e6;            // weight of the slack's square
};

struct ControllerParams {
  SolverParams solver;
  LimitParams limits;
  AvoidanceMethod avoidance = AvoidanceMethod::Field;
  DamperParams damper;
};

// The damper QP's last cycle.
struct DamperReport {
  int rows = 0;             // active damper rows
  QpStatus status = QpStatus::Optimal;
  int active = 0;           // constraints active at the solution
  double slack = 0.0;       // m/s: how far the dampers had to give
  bool infeasible = false;  // slack > 0: no motion met every damper
  int given_way = 0;        // links whose damper row binds with the slack (gave way) when infeasible
  // The QP returned no command (status not Optimal: an iteration limit, bounds that exclude
  // each other): the arm was commanded to stop, and every damper row counts as given way.
  bool failed = false;
};
void validate(const ControllerParams& p);

// Per-cycle diagnostics of a task.
struct TaskReport {
  Vec6 y = Vec6::Zero();          // controller output (before weighting)
  Vec6 error = Vec6::Zero();      // reference - actual (position; rotation vector)
  double weight = 0.0;            // avoidance: the largest link weight; pose tasks: max w
  double distance = 0.0;          // avoidance: the smallest link distance
  int active = 0;                 // avoidance: links within d0
};

// Eq. 4 sigmoid and Eq. 8 weight, exposed for tests and plots.
double avoidance_sigmoid(double d, double d0, double alpha);
double avoidance_weight(double d, double d0);

class Controller {
 public:
  Controller(const model::KinematicTree& tree, const VecX& q_lower, const VecX& q_upper, const VecX& qd_max,
             const ControllerParams& params = {});

  // Tasks; names are unique. Returns the task index. tg::Error for bad specs.
  int add_pose_task(const PoseTaskSpec& spec);
  int add_keep_parallel(const KeepParallelSpec& spec);
  int add_avoidance(const AvoidSpec& spec);
  int find_task(const std::string& name) const;  // -1 when absent
  int task_count() const { return static_cast<int>(kinds_.size()); }
  const std::string& task_name(int task) const { return names_[static_cast<std::size_t>(task)]; }
  bool is_avoidance(int task) const { return kinds_[static_cast<std::size_t>(task)] == Kind::Avoid; }

  // Parameters by name ("kp", "ybar", "w" for pose/keep tasks; "kp", "ybar", "d0", "alpha" for
  // avoidance); a scalar sets every axis. tg::Error for unknown names or bad values.
  void set_parameter(const std::string& task, const std::string& name, double value);
  // The value of such a parameter now (a gain's first axis); tg::Error as set_parameter.
  double parameter(const std::string& task, const std::string& name) const;
  void set_reference(int task, const MotionGenerator& reference);
  ControllerParams& params() { return params_; }

  // One cycle at time t: joint velocities for the current state. `avoid` holds the nearest
  // obstacle of each link (any order, links without an obstacle may be absent).
  const VecX& update(double t, const VecX& q, const model::KinematicsData& kin, std::span<const AvoidInput> avoid);

  const TaskReport& report(int task) const { return reports_[static_cast<std::size_t>(task)]; }
  const SolverReport& solver_report() const { return solver_.report(); }
  const DamperReport& damper_report() const { return damper_; }
  // Per tree link, after an infeasible damper cycle: 1 when that link's damper row binds with
  // the slack, i.e. it is one of the dampers that gave way (all 0 after a feasible cycle, and
  // with the field). The safety layer stops the robots these links belong to.
  std::span<const char> damper_given_way() const { return given_way_; }
  // Whether the last cycle's command was scaled by the velocity limits or clipped by a position limit.
  bool velocity_scaled() const { return velocity_scaled_; }
  bool position_clipped() const { return position_clipped_; }
  void reset_keep_parallel();  // the next cycle captures the offsets anew

 private:
  enum class Kind { Pose, Keep, Avoid };
  void apply_limits(const VecX& q);
  void solve_dampers(double t, const VecX& q);
  // The speed joint i may have towards a position limit `room` away: its speed limit, falling
  // linearly to 0 over the last `margin` (apply_limits and the dampers' bounds alike).
  double speed_toward_limit(int i, double room, double margin) const;

  const model::KinematicTree& tree_;
  VecX q_lower_, q_upper_, qd_max_;
  ControllerParams params_;
  std::vector<Kind> kinds_;
  std::vector<std::string> names_;
  std::vector<int> slot_;  // index into the per-kind vectors
  std::vector<PoseTaskSpec> pose_;
  std::vector<KeepParallelSpec> keep_;
  std::vector<Pose> keep_offset_;
  std::vector<bool> keep_captured_;
  std::vector<AvoidSpec> avoid_;
  std::vector<TaskReport> reports_;
  DampedSolver solver_;
  Mat6X J_, J2_;
  VecX u_;
  std::vector<int> link_input_;  // per tree link: index into this cycle's avoid inputs
  bool velocity_scaled_ = false, position_clipped_ = false;
  // The damper QP (dof + 1 variables: the joint speeds and the slack), its rows and last command.
  QpSolver qp_;
  Eigen::MatrixXd qp_G_, qp_C_;
  JointMatrix qp_D_;  // Eq. 7's damping of this cycle's stack (DampedSolver::solve)
  Eigen::VectorXd qp_a_, qp_b_, u_prev_;
  int damper_rows_ = 0;
  std::vector<int> damper_link_;   // per damper row: its link (capacity kMaxQpRows)
  std::vector<char> given_way_;    // per tree link, see damper_given_way()
  double t_prev_ = -1.0;
  DamperReport damper_;
};

}  // namespace tg::control
