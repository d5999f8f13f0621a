#include <gtest/gtest.h>

#include <random>

#include "control/controller.h"
#include "core/error.h"
#include "test_support.h"
#include "world/state.h"

namespace tg::control {
namespace {

struct Rig {
  std::shared_ptr<const world::Model> model = test::dual_arm_model(world::SimMode::Kinematic);
  world::State state{model};
  Controller ctl{model->tree, model->q_lower, model->q_upper, model->qd_max};
  Rig() { state.set_q(test::home_q()); }
  int link(const std::string& n) const { return model->tree.find_link(n); }
  Pose pose(const std::string& n) const { return state.link_pose(link(n)); }
  void run(double seconds, std::span<const AvoidInput> avoid = {}) {
    const int steps = static_cast<int>(std::lround(seconds / model->settings.dt()));
    for (int k = 0; k < steps; ++k) {
      state.command(ctl.update(state.time(), state.q(), state.kinematics(), avoid));
      state.step();
    }
  }
};

Pose shifted(const Pose& X, const Vec3& d) {
  Pose Y = X;
  Y.translation() += d;
  return Y;
}

// Both readings of Eq. 7: one delta for all singular values, or each on its own.
constexpr SolverParams::Damping kDampings[] = {SolverParams::Damping::Smallest, SolverParams::Damping::Each};

// A pose task that holds `link` at its current pose shifted by `offset`.
PoseTaskSpec reach(const Rig& r, const char* name, const char* link, const Vec3& offset) {
  PoseTaskSpec a;
  a.name = name;
  a.link = r.link(link);
  a.reference = FixedPose{shifted(r.pose(link), offset)};
  return a;
}

TEST(Controller, FreeTrackingOfBothArmsConverges) {
  Rig r;
  const Pose goal_l = shifted(r.pose("left_tool"), Vec3(0.1, -0.05, -0.1));
  const Pose goal_r = shifted(r.pose("right_tool"), Vec3(0.05, 0.08, 0.05));
  PoseTaskSpec a;
  a.name = "left";
  a.link = r.link("left_tool");
  a.reference = FixedPose{goal_l};
  a.kp.setConstant(1.5);
  PoseTaskSpec b = a;
  b.name = "right";
  b.link = r.link("right_tool");
  b.reference = FixedPose{goal_r};
  r.ctl.add_pose_task(a);
  r.ctl.add_pose_task(b);
  r.run(8.0);
  EXPECT_LT((r.pose("left_tool").translation() - goal_l.translation()).norm(), 1e-3);
  EXPECT_LT((r.pose("right_tool").translation() - goal_r.translation()).norm(), 1e-3);
  EXPECT_LT(Eigen::AngleAxisd(r.pose("left_tool").linear().transpose() * goal_l.linear()).angle(), 1e-3);
}

TEST(Controller, CircleTrackingErrorStaysBounded) {
  Rig r;
  PoseTaskSpec a;
  a.name = "circle";
  a.link = r.link("left_tool");
  a.reference = circle_from(r.pose("left_tool"), Vec3::UnitX(), 0.1, 8.0);
  a.kp.setConstant(1.5);
  r.ctl.add_pose_task(a);
  double worst = 0.0;
  for (int k = 0; k < 16000; ++k) {
    r.state.command(r.ctl.update(r.state.time(), r.state.q(), r.state.kinematics(), {}));
    r.state.step();
    worst = std::max(worst, r.ctl.report(0).error.head<3>().norm());
  }
  // A pure P controller lags a moving reference by v / kp = (2 pi 0.1 / 8) / 1.5 = 5.2 cm.
  EXPECT_LT(worst, 0.06);
  EXPECT_GT(worst, 0.04);
}

TEST(Controller, OverConstrainedGivesTheWeightedCompromise) {
  Rig r;
  const Pose start = r.pose("left_tool");
  PoseTaskSpec a;
  a.name = "a";
  a.link = r.link("left_tool");
  a.reference = FixedPose{shifted(start, Vec3(0.1, 0, 0))};
  a.w.setConstant(3.0);
  a.kp.setConstant(2.0);
  a.ybar.setConstant(10.0);
  PoseTaskSpec b = a;
  b.name = "b";
  b.reference = FixedPose{shifted(start, Vec3(-0.1, 0, 0))};
  b.w.setConstant(1.0);
  r.ctl.add_pose_task(a);
  r.ctl.add_pose_task(b);
  r.run(10.0);
  // Least squares of w_a^2 (x - 0.1)^2 + w_b^2 (x + 0.1)^2: x = 0.1 (9 - 1) / (9 + 1) = 0.08.
  EXPECT_NEAR(r.pose("left_tool").translation().x() - start.translation().x(), 0.08, 1e-3);
}

TEST(Controller, ResultDoesNotDependOnTaskOrder) {
  Rig r1, r2;
  const Pose g = shifted(r1.pose("left_tool"), Vec3(0.05, 0.05, 0));
  PoseTaskSpec a;
  a.name = "a";
  a.link = r1.link("left_tool");
  a.reference = FixedPose{g};
  KeepParallelSpec k;
  k.name = "k";
  k.link = r1.link("right_tool");
  k.other = r1.link("left_tool");
  AvoidSpec av;
  av.name = "av";
  av.links = {r1.link("left_link_4"), r1.link("left_link_5")};
  av.kp.setConstant(0.3);
  AvoidInput in;
  in.link = r1.link("left_link_4");
  in.distance = 0.2;
  in.link_point = r1.pose("left_link_4").translation();
  in.obstacle_point = in.link_point + Vec3(0, 0, 0.2);
  in.away = Vec3(0, 0, -1);
  r1.ctl.add_pose_task(a);
  r1.ctl.add_keep_parallel(k);
  r1.ctl.add_avoidance(av);
  r2.ctl.add_avoidance(av);
  r2.ctl.add_keep_parallel(k);
  r2.ctl.add_pose_task(a);
  const AvoidInput inputs[] = {in};
  const VecX u1 = r1.ctl.update(0.0, r1.state.q(), r1.state.kinematics(), inputs);
  const VecX u2 = r2.ctl.update(0.0, r2.state.q(), r2.state.kinematics(), inputs);
  EXPECT_LT((u1 - u2).norm(), 1e-10);
  EXPECT_GT(u1.norm(), 1e-3);
}

TEST(Controller, ZeroWeightTaskDoesNotTriggerDamping) {
  Rig r;
  PoseTaskSpec a;
  a.name = "a";
  a.link = r.link("left_tool");
  a.reference = FixedPose{shifted(r.pose("left_tool"), Vec3(0.05, 0, 0))};
  PoseTaskSpec b = a;
  b.name = "b";
  b.link = r.link("right_tool");
  b.w.setZero();  // a task switched off: zero rows
  r.ctl.add_pose_task(a);
  r.ctl.add_pose_task(b);
  r.ctl.update(0.0, r.state.q(), r.state.kinematics(), {});
  EXPECT_EQ(r.ctl.solver_report().rows, 6);
  EXPECT_EQ(r.ctl.solver_report().damping, 0.0);
  EXPECT_GT(r.ctl.solver_report().sigma_min, r.ctl.params().solver.eps);
}

TEST(Controller, SingularitiesGiveBoundedVelocities) {
  for (const auto damping : kDampings) {
    Rig r;
    r.ctl.params().solver.damping = damping;
    // Nearly stretched upwards, asked to reach beyond the workspace: the arm runs into the
    // stretched singularity; then a wrist singularity (joint 6 at 0) with a rotation request.
    VecX q = VecX::Zero(14);
    q[1] = 0.15;
    q[3] = -0.3;
    r.state.set_q(q);
    PoseTaskSpec a;
    a.name = "reach";
    a.link = r.link("left_tool");
    a.reference = FixedPose{shifted(r.pose("left_tool"), Vec3(0.3, 0.0, 0.3))};
    a.kp.setConstant(3.0);
    r.ctl.add_pose_task(a);
    double max_damping = 0.0;
    for (int k = 0; k < 4000; ++k) {
      const VecX& u = r.ctl.update(r.state.time(), r.state.q(), r.state.kinematics(), {});
      ASSERT_TRUE(u.allFinite());
      for (int i = 0; i < 14; ++i) ASSERT_LE(std::abs(u[i]), r.model->qd_max[i] * (1 + 1e-12));
      max_damping = std::max(max_damping, r.ctl.solver_report().damping);
      r.state.command(u);
      r.state.step();
    }
    EXPECT_GT(max_damping, 0.0);
    // Wrist singularity: joints 5 and 7 aligned.
    q = test::home_q();
    q[5] = 0.0;
    r.state.set_q(q);
    Pose g = r.pose("left_tool");
    g.linear() = g.linear() * Eigen::AngleAxisd(0.5, Vec3::UnitX()).toRotationMatrix();
    r.ctl.set_reference(0, FixedPose{g});
    for (int k = 0; k < 2000; ++k) {
      const VecX& u = r.ctl.update(r.state.time(), r.state.q(), r.state.kinematics(), {});
      ASSERT_TRUE(u.allFinite());
      for (int i = 0; i < 14; ++i) ASSERT_LE(std::abs(u[i]), r.model->qd_max[i] * (1 + 1e-12));
      r.state.command(u);
      r.state.step();
    }
  }
}

TEST(Controller, JointLimitsAreNeverExceeded) {
  for (const auto damping : kDampings) {
    Rig r;
    r.ctl.params().solver.damping = damping;
    PoseTaskSpec a = reach(r, "far", "left_tool", Vec3(-1.5, 1.0, -0.8));  // unreachable
    a.kp.setConstant(5.0);
    a.ybar.setConstant(2.0);
    r.ctl.add_pose_task(a);
    for (int k = 0; k < 6000; ++k) {
      const VecX& u = r.ctl.update(r.state.time(), r.state.q(), r.state.kinematics(), {});
      for (int i = 0; i < 14; ++i) ASSERT_LE(std::abs(u[i]), r.model->qd_max[i] * (1 + 1e-12));
      r.state.command(u);
      r.state.step();
      for (int i = 0; i < 14; ++i) {
        ASSERT_LE(r.state.q()[i], r.model->q_upper[i]);
        ASSERT_GE(r.state.q()[i], r.model->q_lower[i]);
      }
    }
    EXPECT_EQ(r.state.warnings().velocity_clamped, 0);  // the controller already respected them
  }
}

TEST(Controller, AvoidanceFollowsEquations3To4And8) {
  EXPECT_NEAR(avoidance_sigmoid(0.0, 0.5, 6.0), 1.0 / (1.0 + std::exp(-6.0)), 1e-15);
  EXPECT_NEAR(avoidance_sigmoid(0.5, 0.5, 6.0), 1.0 / (1.0 + std::exp(6.0)), 1e-15);
  EXPECT_NEAR(avoidance_sigmoid(0.25, 0.5, 6.0), 0.5, 1e-15);
  EXPECT_DOUBLE_EQ(avoidance_weight(0.25, 0.5), 0.5);
  EXPECT_DOUBLE_EQ(avoidance_weight(0.6, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(avoidance_weight(-0.1, 0.5), 1.0);
  Rig r;
  AvoidSpec av;
  av.name = "av";
  av.links = {r.link("left_link_7")};
  av.kp.setConstant(0.3);
  r.ctl.add_avoidance(av);
  AvoidInput in;
  in.link = r.link("left_link_7");
  in.distance = 0.1;
  in.link_point = r.pose("left_link_7").translation();
  in.obstacle_point = in.link_point + Vec3(0.1, 0, 0);
  in.away = Vec3(-1, 0, 0);
  const AvoidInput inputs[] = {in};
  r.ctl.update(0.0, r.state.q(), r.state.kinematics(), inputs);
  const TaskReport& rep = r.ctl.report(0);
  EXPECT_EQ(rep.active, 1);
  EXPECT_NEAR(rep.weight, 0.8, 1e-12);
  EXPECT_NEAR(rep.y.x(), -0.3 * avoidance_sigmoid(0.1, 0.5, 6.0), 1e-12);
  // Penetrating: still a defined push along `away`.
  in.distance = -0.02;
  const AvoidInput pen[] = {in};
  const VecX& u = r.ctl.update(0.0, r.state.q(), r.state.kinematics(), pen);
  EXPECT_TRUE(u.allFinite());
  EXPECT_GT(u.norm(), 0.0);
}

// A link entering d0: the command just inside and just outside the influence distance. With
// damping = Each it is continuous; the paper's Eq. 7 (one delta from the smallest singular
// value) switches the damping of every task on at once.
TEST(Controller, EnteringTheInfluenceDistance) {
  for (const auto damping : kDampings) {
    Rig r;
    r.ctl.params().solver.damping = damping;
    r.ctl.add_pose_task(reach(r, "move", "left_tool", Vec3(0.05, 0.03, 0)));
    AvoidSpec av;
    av.name = "av";
    av.links = {r.link("left_link_4")};
    r.ctl.add_avoidance(av);
    AvoidInput in;
    in.link = r.link("left_link_4");
    in.link_point = r.pose("left_link_4").translation();
    in.away = Vec3(0, 1, 0);
    auto command = [&](double d) {
      in.distance = d;
      in.obstacle_point = in.link_point - d * in.away;
      const AvoidInput inputs[] = {in};
      return VecX(r.ctl.update(0.0, r.state.q(), r.state.kinematics(), inputs));
    };
    const VecX outside = command(av.d0 + 1e-4), inside = command(av.d0 - 1e-4);
    EXPECT_EQ(r.ctl.report(1).active, 1);
    ASSERT_GT(outside.norm(), 1e-3);
    const double jump = (inside - outside).norm() / outside.norm();
    if (damping == SolverParams::Damping::Each) EXPECT_LT(jump, 1e-5);  // measured 4e-8
    else EXPECT_GT(jump, 1e-2);  // measured 2.7 %: a weight of 2e-4 switches on the full damping
  }
}

TEST(Controller, ParametersByNameAndErrors) {
  Rig r;
  PoseTaskSpec a;
  a.name = "track";
  a.link = r.link("left_tool");
  r.ctl.add_pose_task(a);
  AvoidSpec av;
  av.name = "avoid";
  av.links = {r.link("left_link_7")};
  r.ctl.add_avoidance(av);
  r.ctl.set_parameter("track", "kp", 2.5);
  r.ctl.set_parameter("avoid", "d0", 0.65);
  EXPECT_THROW(r.ctl.set_parameter("track", "d0", 1.0), Error);
  EXPECT_THROW(r.ctl.set_parameter("nope", "kp", 1.0), Error);
  EXPECT_THROW(r.ctl.set_parameter("avoid", "d0", -1.0), Error);
  EXPECT_THROW(r.ctl.add_pose_task(a), Error);  // name used twice
  PoseTaskSpec bad = a;
  bad.name = "bad";
  bad.kp[0] = -1;
  EXPECT_THROW(r.ctl.add_pose_task(bad), Error);
  Circle c;
  c.period = 0.0;
  PoseTaskSpec badc = a;
  badc.name = "badc";
  badc.reference = c;
  EXPECT_THROW(r.ctl.add_pose_task(badc), Error);
}

}  // namespace
}  // namespace tg::control

namespace tg::control {
namespace {

// The fast normal-equation path against Eigen's JacobiSVD on random stacks, near-singular ones
// included: the same joint velocities, damping and singular values.
// Velocity dampers: the left flange is sent 0.3 m along x, through an obstacle point 0.2 m
// ahead. The field trades avoidance against tracking and lets the flange come nearer than ds;
// the dampers keep d >= ds and meet every joint bound; obstacles on both sides nearer than ds
// leave no motion that satisfies both, and the controller says so through the slack.
TEST(Controller, DampersKeepTheSafetyDistance) {
  for (const AvoidanceMethod method : {AvoidanceMethod::Field, AvoidanceMethod::Damper}) {
    Rig r;
    ControllerParams p;
    p.avoidance = method;
    Controller ctl{r.model->tree, r.model->q_lower, r.model->q_upper, r.model->qd_max, p};
    PoseTaskSpec go = reach(r, "go", "left_tool", Vec3(0.3, 0, 0));
    go.kp.setConstant(2.0);
    ctl.add_pose_task(go);
    AvoidSpec a;
    a.name = "avoid";
    a.links = {r.link("left_tool")};
    a.d0 = 0.15;
    a.ds = 0.08;
    a.xi = 0.5;
    ctl.add_avoidance(a);
    const Vec3 obstacle = r.pose("left_tool").translation() + Vec3(0.2, 0, 0);
    double d_min = 1e9;
    const VecX qd_max = r.model->qd_max;
    VecX u_prev = VecX::Zero(14);
    for (int k = 0; k < 3000; ++k) {
      const Vec3 p_link = r.pose("left_tool").translation();
      AvoidInput in;
      in.link = r.link("left_tool");
      in.distance = (p_link - obstacle).norm();
      in.link_point = p_link;
      in.away = (p_link - obstacle).normalized();
      d_min = std::min(d_min, in.distance);
      const VecX u = ctl.update(r.state.time(), r.state.q(), r.state.kinematics(), std::span<const AvoidInput>(&in, 1));
      for (int i = 0; i < 14; ++i) EXPECT_LE(std::abs(u[i]), qd_max[i] * (1 + 1e-9));
      if (method == AvoidanceMethod::Damper && k > 0) {
        EXPECT_LE((u - u_prev).cwiseAbs().maxCoeff(), p.damper.acceleration * r.model->settings.dt() + 1e-9) << k;
      }
      u_prev = u;
      r.state.command(u);
      r.state.step();
    }
    if (method == AvoidanceMethod::Field) {
      EXPECT_LT(d_min, 0.06) << "the field alone let the obstacle come near";
    } else {
      EXPECT_GE(d_min, 0.08 - 0.002) << "the dampers keep ds (within one step of motion)";
      EXPECT_FALSE(ctl.damper_report().infeasible);
    }
  }
  // Two obstacles, on either side of the flange, nearer than ds: no motion meets both.
  Rig r;
  ControllerParams p;
  p.avoidance = AvoidanceMethod::Damper;
  Controller ctl{r.model->tree, r.model->q_lower, r.model->q_upper, r.model->qd_max, p};
  AvoidSpec a;
  a.name = "avoid";
  a.links = {r.link("left_tool"), r.link("left_link_7")};
  a.d0 = 0.3;
  a.ds = 0.1;
  ctl.add_avoidance(a);
  AvoidInput in[2];
  const Vec3 p_link = r.pose("left_tool").translation();
  for (int k = 0; k < 2; ++k) {
    in[k].link = k == 0 ? r.link("left_tool") : r.link("left_link_7");
    in[k].distance = 0.05;
    in[k].link_point = p_link;
    in[k].away = Vec3(k == 0 ? 1.0 : -1.0, 0.0, 0.0);
  }
  ctl.update(0.0, r.state.q(), r.state.kinematics(), in);
  EXPECT_TRUE(ctl.damper_report().infeasible);
  EXPECT_GT(ctl.damper_report().slack, 0.0);
  EXPECT_EQ(ctl.damper_report().rows, 2);
  // Both rows gave way, and only their links are flagged for the safety layer.
  EXPECT_EQ(ctl.damper_report().given_way, 2);
  for (int l = 0; l < r.model->tree.link_count(); ++l)
    EXPECT_EQ(ctl.damper_given_way()[static_cast<std::size_t>(l)] != 0, l == in[0].link || l == in[1].link) << l;
  // One obstacle only, beyond ds: the dampers hold again and nothing is flagged.
  in[0].distance = 0.2;
  ctl.update(0.001, r.state.q(), r.state.kinematics(), std::span<const AvoidInput>(in, 1));
  EXPECT_FALSE(ctl.damper_report().infeasible);
  EXPECT_EQ(ctl.damper_report().given_way, 0);
  for (char g : ctl.damper_given_way()) EXPECT_EQ(g, 0);
  // Bad values.
  EXPECT_THROW(parse_avoidance_method("dampers"), Error);
  AvoidSpec bad = a;
  bad.name = "bad";
  bad.ds = 0.3;
  EXPECT_THROW(ctl.add_avoidance(bad), Error);
  EXPECT_THROW(ctl.set_parameter("avoid", "d0", 0.05), Error) << "d0 below ds = 0.1";
  EXPECT_THROW(ctl.set_parameter("avoid", "ds", -0.1), Error);
  // The field ignores ds: any ds >= 0 is accepted there (a sweep of d0 down to ds is no error).
  Controller field{r.model->tree, r.model->q_lower, r.model->q_upper, r.model->qd_max, ControllerParams{}};
  EXPECT_NO_THROW(field.add_avoidance(bad));
  EXPECT_NO_THROW(field.set_parameter("bad", "d0", 0.05));
  bad.name = "negative";
  bad.ds = -0.01;
  EXPECT_THROW(field.add_avoidance(bad), Error);
  // Switched to dampers afterwards: the cycle says what is wrong.
  field.params().avoidance = AvoidanceMethod::Damper;
  AvoidInput near;
  near.link = r.link("left_tool");
  near.distance = 0.01;
  near.link_point = r.pose("left_tool").translation();
  EXPECT_THROW(field.update(0.0, r.state.q(), r.state.kinematics(), std::span<const AvoidInput>(&near, 1)), Error);
  p.damper.acceleration = -1;
  EXPECT_THROW(validate(p), Error);
}

TEST(Solver, NormalEquationsAgreeWithJacobiSvd) {
  std::mt19937 rng(31);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const int dof = 14;
    DampedSolver a(dof), b(dof);
    const int rows = 1 + trial % 30;
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, dof);
    for (int r = 0; r < rows; ++r) {
      // Rows on one arm, the other, or both; some nearly dependent.
      const int lo = (r % 3 == 1) ? 7 : 0, hi = (r % 3 == 0) ? 7 : 14;
      for (int c = lo; c < hi; ++c) J(r, c) = g(rng);
      if (r > 0 && trial % 4 == 0) J.row(r) = J.row(r - 1) + 1e-3 * J.row(r);
    }
    const Eigen::VectorXd y = Eigen::VectorXd::NullaryExpr(rows, [&] { return g(rng); });
    const Eigen::VectorXd w = Eigen::VectorXd::Constant(rows, 0.7);
    a.add_rows(J, y, w);
    b.add_rows(J, y, w);
    SolverParams ps, pn;
    ps.method = SolverParams::Method::Svd;
    ps.zero_tol = 1e-7;
    pn.method = SolverParams::Method::NormalEquations;
    // Alternate pairs of trials damp each singular value on its own (nearly dependent rows come
    // every fourth trial, so both readings meet them).
    ps.damping = pn.damping = (trial / 4) % 2 ? SolverParams::Damping::Each : SolverParams::Damping::Smallest;
    const JointVector ua = a.solve(ps), ub = b.solve(pn);
    ASSERT_LT((ua - ub).norm(), 1e-6 * (1.0 + ua.norm())) << "trial " << trial;
    EXPECT_NEAR(a.report().damping, b.report().damping, 1e-6);
    EXPECT_EQ(a.report().blocks, b.report().blocks);
  }
}

// The damping as a matrix: u = (A^T A + D)^-1 A^T y on the rows the command comes from, for
// both readings of Eq. 7 and both methods, on stacks near a singularity (D not 0) and far from
// one, tall and wide, over one arm or both.
TEST(Solver, DampingMatrixReproducesTheCommand) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  int damped = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int dof = 14;
    const int rows = 2 + trial % 20;
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, dof);
    for (int r = 0; r < rows; ++r) {
      const int lo = (r % 3 == 1) ? 7 : 0, hi = (r % 3 == 0) ? 7 : 14;
      for (int c = lo; c < hi; ++c) J(r, c) = g(rng);
      if (r > 0 && trial % 3 == 0) J.row(r) = J.row(r - 1) + 1e-3 * J.row(r);  // nearly dependent
    }
    const Eigen::VectorXd y = Eigen::VectorXd::NullaryExpr(rows, [&] { return g(rng); });
    const Eigen::VectorXd w = Eigen::VectorXd::Constant(rows, 0.7);
    SolverParams p;
    p.method = trial % 2 ? SolverParams::Method::Svd : SolverParams::Method::NormalEquations;
    p.damping = (trial / 2) % 2 ? SolverParams::Damping::Each : SolverParams::Damping::Smallest;
    p.zero_tol = 1e-7;
    DampedSolver s(dof);
    s.add_rows(J, y, w);
    JointMatrix D;
    const JointVector u = s.solve(p, &D);
    ASSERT_EQ(D.rows(), dof);
    EXPECT_LT((D - D.transpose()).norm(), 1e-12);
    damped += D.norm() > 0.0;
    const Eigen::MatrixXd A = s.stacked();
    // (A^T A + D) u = A^T y wherever the command can move (A^T A + D may be singular on joints
    // no row touches, where u is 0).
    const Eigen::VectorXd lhs = (A.transpose() * A + Eigen::MatrixXd(D)) * u;
    const Eigen::VectorXd rhs = A.transpose() * s.outputs();
    EXPECT_LT((lhs - rhs).norm(), 1e-6 * (1.0 + rhs.norm())) << "trial " << trial;
    // The same command without the matrix.
    DampedSolver t(dof);
    t.add_rows(J, y, w);
    EXPECT_LT((t.solve(p) - u).norm(), 1e-15 * (1.0 + u.norm()));
  }
  EXPECT_GT(damped, 40) << "too few trials near a singularity";
}

// With the obstacle beyond d0 (no damper row) the dampers' QP commands what the field's solve
// does, near a singularity too (the damping of Eq. 7 is the QP's), and with lambda_max = 0 the
// arm still moves (it stood still when the QP's only regularization was lambda_max^2).
TEST(Controller, DampersWithoutAnActiveRowCommandTheFieldsMotion) {
  for (const double lambda_max : {0.1, 0.0})
    for (const SolverParams::Damping damping : kDampings) {
      Rig r;
      // With damping, the left arm stretched towards a singularity (joint 4 nearly straight): D
      // is not 0 there. Without (lambda_max = 0), away from one: near it the undamped command's
      // gain 1 / sigma meets the QP's mu / sigma^2.
      VecX q = test::home_q();
      if (lambda_max > 0.0) q[3] = 0.02;
      r.state.set_q(q);
      ControllerParams pf;
      pf.solver.lambda_max = lambda_max;
      pf.solver.damping = damping;
      ControllerParams pd = pf;
      pd.avoidance = AvoidanceMethod::Damper;
      pd.damper.acceleration = 0.0;  // no bound from the last command
      Controller field{r.model->tree, r.model->q_lower, r.model->q_upper, r.model->qd_max, pf};
      Controller dampers{r.model->tree, r.model->q_lower, r.model->q_upper, r.model->qd_max, pd};
      for (Controller* c : {&field, &dampers}) {
        PoseTaskSpec go = reach(r, "go", "left_tool", Vec3(0.05, 0.02, -0.03));
        go.kp.setConstant(1.0);
        c->add_pose_task(go);
        c->add_pose_task(reach(r, "hold", "right_tool", Vec3(0.0, 0.01, 0.0)));
        AvoidSpec a;
        a.name = "avoid";
        a.links = {r.link("left_tool")};
        a.d0 = 0.15;
        a.ds = 0.05;
        c->add_avoidance(a);
      }
      AvoidInput far;
      far.link = r.link("left_tool");
      far.distance = 0.5;  // beyond d0: no damper row, no field row
      far.link_point = r.pose("left_tool").translation();
      far.away = Vec3::UnitX();
      const std::span<const AvoidInput> in(&far, 1);
      const VecX uf = field.update(0.0, r.state.q(), r.state.kinematics(), in);
      const VecX ud = dampers.update(0.0, r.state.q(), r.state.kinematics(), in);
      EXPECT_EQ(dampers.damper_report().rows, 0);
      EXPECT_EQ(dampers.damper_report().status, QpStatus::Optimal);
      EXPECT_FALSE(dampers.damper_report().failed);
      EXPECT_FALSE(dampers.damper_report().infeasible);
      EXPECT_GT(uf.norm(), 1e-3);
      EXPECT_LT((uf - ud).norm(), 1e-4 * uf.norm()) << "lambda_max " << lambda_max << ", field " << uf.transpose()
                                                     << "\ndampers " << ud.transpose();
      if (lambda_max > 0.0) {
        EXPECT_GT(field.solver_report().damping, 0.0) << "the pose was not near a singularity";
      }
    }
}

TEST(Solver, IndependentArmsAreSolvedAndDampedApart) {
  DampedSolver s(14);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(4, 14);
  J(0, 0) = 1.0;
  J(0, 1) = 0.5;
  J(1, 1) = 1e-3;  // the left arm nearly singular
  J(2, 7) = 1.0;
  J(3, 7) = 1.0;
  J(3, 8) = 2.0;
  s.add_rows(J, Eigen::Vector4d(1, 1, 1, 1), Eigen::Vector4d::Ones());
  const JointVector u = s.solve({});
  EXPECT_EQ(s.report().blocks, 2);
  EXPECT_GT(s.report().damping, 0.0);
  // The right arm's rows are solved exactly: no damping spills over from the left.
  EXPECT_NEAR(u[7], 1.0, 1e-12);
  EXPECT_NEAR(u[8], 0.0, 1e-12);
  EXPECT_LT(std::abs(u[1]), 1.0);  // damped instead of 1000
}

// A row that enters with a tiny weight (an avoidance task at the edge of d0) makes the smallest
// singular value tiny. Eq. 7 as the paper reads (one delta for all) then damps the whole stack
// at once, a jump in the command; damping each singular value on its own leaves the
// well-conditioned directions as they were.
TEST(Solver, EachDampingKeepsTheCommandContinuousWhenATinyRowEnters) {
  Eigen::MatrixXd J(3, 3);
  J << 1.0, 0.2, 0.3,   //
      0.0, 1.0, 0.5,    //
      0.3, 0.1, 1.0;
  const Eigen::Vector3d y(1.0, 1.0, 0.5);
  for (const auto method : {SolverParams::Method::Svd, SolverParams::Method::NormalEquations}) {
    SolverParams each, smallest;
    each.damping = SolverParams::Damping::Each;
    each.method = smallest.method = method;
    DampedSolver without(3), with(3);
    without.add_rows(J.topRows(2), y.head(2), Eigen::Vector2d::Ones());
    with.add_rows(J, y, Eigen::Vector3d(1.0, 1.0, 1e-6));
    const JointVector u0 = without.solve(each);
    const JointVector u_each = with.solve(each);
    EXPECT_EQ(without.report().damping, 0.0);
    EXPECT_GT(with.report().damping, 0.09);  // reported: the tiny direction is damped
    EXPECT_LT((u_each - u0).norm(), 1e-6 * u0.norm());
    const JointVector u_small = with.solve(smallest);
    EXPECT_GT((u_small - u0).norm(), 1e-3 * u0.norm());  // the paper's reading jumps
    // Without the tiny row both readings agree (no singular value below eps).
    EXPECT_LT((without.solve(smallest) - u0).norm(), 1e-12);
  }
}

// Each singular value damped on its own still bounds the command at a singularity.
TEST(Solver, EachDampingBoundsASingularDirection) {
  DampedSolver s(2);
  Eigen::Matrix2d J;
  J << 1.0, 0.0, 0.0, 1e-4;
  s.add_rows(J, Eigen::Vector2d(1.0, 1.0), Eigen::Vector2d::Ones());
  SolverParams p;
  p.damping = SolverParams::Damping::Each;
  const JointVector u = s.solve(p);
  EXPECT_NEAR(u[0], 1.0, 1e-12);          // the well-conditioned direction exactly
  EXPECT_LT(std::abs(u[1]), 0.02);        // instead of 1e4
  EXPECT_NEAR(s.report().damping, 0.1 * std::sqrt(1 - 4e-6), 1e-9);
}

}  // namespace
}  // namespace tg::control
