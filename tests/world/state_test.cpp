#include <gtest/gtest.h>

#include <random>
#include <thread>

#include "core/error.h"
#include "test_support.h"
#include "world/state.h"

namespace tg::world {
namespace {

VecX random_q(std::mt19937& rng, const Model& m, double fraction = 0.8) {
  VecX q(m.dof());
  for (int i = 0; i < m.dof(); ++i) {
    std::uniform_real_distribution<double> d(m.q_lower[i] * fraction, m.q_upper[i] * fraction);
    q[i] = d(rng);
  }
  return q;
}

TEST(State, PhysicsLinkFramesEqualKinematics) {
  const auto m = test::dual_arm_model();
  State s(m);
  std::mt19937 rng(1);
  for (int trial = 0; trial < 5; ++trial) {
    s.set_q(random_q(rng, *m));
    for (int i = 0; i < m->tree.link_count(); ++i) {
      const Pose a = s.physics_link_pose(i), b = s.link_pose(i);
      EXPECT_LT((a.translation() - b.translation()).norm(), 1e-9) << m->tree.link(i).name;
      EXPECT_LT((a.linear() - b.linear()).norm(), 1e-9) << m->tree.link(i).name;
    }
  }
}

TEST(State, PhysicsFramesFollowDynamicSteps) {
  const auto m = test::dual_arm_model();
  State s(m);
  s.set_q(test::home_q());
  VecX u = VecX::Constant(14, 0.2);
  s.command(u);
  for (int k = 0; k < 200; ++k) s.step();
  for (int i = 0; i < m->tree.link_count(); ++i)
    EXPECT_LT((s.physics_link_pose(i).translation() - s.link_pose(i).translation()).norm(), 1e-6);
}

TEST(State, KinematicModeIntegratesExactly) {
  const auto m = test::dual_arm_model(SimMode::Kinematic);
  State s(m);
  const VecX q0 = test::home_q();
  s.set_q(q0);
  VecX u = VecX::Zero(14);
  u[0] = 0.3;
  u[8] = -0.2;
  s.command(u);
  for (int k = 0; k < 1000; ++k) s.step();
  EXPECT_NEAR(s.time(), 1.0, 1e-9);
  EXPECT_NEAR(s.q()[0], q0[0] + 0.3, 1e-12);
  EXPECT_NEAR(s.q()[8], q0[8] - 0.2, 1e-12);
  EXPECT_NEAR(s.qd()[0], 0.3, 1e-9);
}

TEST(State, KinematicModeStopsAtJointLimits) {
  const auto m = test::dual_arm_model(SimMode::Kinematic);
  State s(m);
  VecX u = VecX::Zero(14);
  u[1] = 1.0;  // left joint 2, limit 120 deg
  s.command(u);
  for (int k = 0; k < 3000; ++k) {
    s.step();
    ASSERT_LE(s.q()[1], m->q_upper[1]);
  }
  EXPECT_DOUBLE_EQ(s.q()[1], m->q_upper[1]);
  EXPECT_EQ(s.qd()[1], 0.0);
}

TEST(State, DynamicModeTracksVelocityAndRespectsLimits) {
  const auto m = test::dual_arm_model(SimMode::Dynamic);
  State s(m);
  s.set_q(test::home_q());
  VecX u = VecX::Zero(14);
  u[0] = 0.5;
  u[10] = -0.4;
  s.command(u);
  for (int k = 0; k < 500; ++k) s.step();
  EXPECT_NEAR(s.qd()[0], 0.5, 0.01);
  EXPECT_NEAR(s.qd()[10], -0.4, 0.01);
  // Other joints hold their position against gravity.
  EXPECT_NEAR(s.q()[3], test::home_q()[3], 2e-3);
  // Drive joint 4 of the left arm into its limit.
  u.setZero();
  u[3] = -1.2;
  s.command(u);
  for (int k = 0; k < 3000; ++k) {
    s.step();
    ASSERT_GE(s.q()[3], m->q_lower[3] - 0.01) << "step " << k;
  }
}

TEST(State, CommandIsScaledToVelocityLimitsKeepingDirection) {
  const auto m = test::dual_arm_model(SimMode::Kinematic);
  State s(m);
  VecX u = VecX::Zero(14);
  u[0] = 10.0;  // far beyond 85 deg/s
  u[1] = 5.0;
  s.command(u);
  EXPECT_NEAR(s.u()[0], m->qd_max[0], 1e-12);
  EXPECT_NEAR(s.u()[1] / s.u()[0], 0.5, 1e-12);
  EXPECT_EQ(s.warnings().velocity_clamped, 1);
}

TEST(State, NonFiniteCommandIsCountedNotApplied) {
  const auto m = test::dual_arm_model(SimMode::Dynamic);
  State s(m);
  VecX u = VecX::Zero(14);
  u[2] = std::nan("");
  u[3] = 0.1;
  s.command(u);
  EXPECT_EQ(s.u()[2], 0.0);
  EXPECT_EQ(s.u()[3], 0.1);
  EXPECT_EQ(s.warnings().non_finite_command, 1);
  s.step();
  EXPECT_TRUE(s.q().allFinite());
}

uint64_t run_hash(const std::shared_ptr<const Model>& m, double amplitude) {
  State s(m);
  s.set_q(test::home_q());
  for (int k = 0; k < 500; ++k) {
    VecX u(14);
    for (int i = 0; i < 14; ++i) u[i] = amplitude * std::sin(0.01 * k + i);
    s.command(u);
    s.step();
  }
  return s.hash();
}

TEST(State, SameInputsSameFinalStateBitForBit) {
  for (SimMode mode : {SimMode::Dynamic, SimMode::Kinematic}) {
    const auto m = test::dual_arm_model(mode);
    const uint64_t a = run_hash(m, 0.5);
    EXPECT_EQ(a, run_hash(m, 0.5));
    EXPECT_NE(a, run_hash(m, 0.5000001));
    // States over one shared Model on other threads give the same answer.
    uint64_t b = 0, c = 0;
    std::thread t1([&] { b = run_hash(m, 0.5); });
    std::thread t2([&] { c = run_hash(m, 0.5); });
    t1.join();
    t2.join();
    EXPECT_EQ(a, b);
    EXPECT_EQ(a, c);
  }
}

TEST(State, NoContactsAtRestOrHome) {
  const auto m = test::dual_arm_model();
  State s(m);
  EXPECT_TRUE(s.contacts().empty());
  s.set_q(test::home_q());
  EXPECT_TRUE(s.contacts().empty());
}

TEST(State, KinematicPropTouchingALinkIsAContact) {
  ModelBuilder b;
  b.add_robot("left", test::iiwa("left_"), Pose::Identity());
  PropSpec box;
  box.name = "box";
  box.size = Vec3(0.1, 0.1, 0.1);
  box.kind = PropKind::Kinematic;
  box.X_WP.translation() = Vec3(1.0, 0, 0.5);
  b.add_prop(box);
  PhysicsSettings st;
  st.mode = SimMode::Kinematic;
  b.set_settings(st);
  State s(b.compile());
  EXPECT_TRUE(s.contacts().empty());
  // Into link 4 (spans z 0.78 .. 0.9645, radius 0.07).
  s.set_prop_pose(0, make_pose(Vec3(0.1, 0, 0.85), Mat3::Identity()));
  const auto c = s.contacts();
  ASSERT_FALSE(c.empty());
  const bool touches = (c[0].body_a == "box" && c[0].body_b == "left_link_4") ||
                       (c[0].body_b == "box" && c[0].body_a == "left_link_4");
  EXPECT_TRUE(touches) << c[0].body_a << " / " << c[0].body_b;
  EXPECT_LT(c[0].distance, 0.0);
}

TEST(State, RemovedPropsAndStaticPropsGiveErrors) {
  const auto m = test::dual_arm_model();
  State s(m);
  const int table = m->find_prop("table");
  EXPECT_THROW(s.set_prop_pose(table, Pose::Identity()), Error);  // static
  s.remove_prop(table);
  EXPECT_TRUE(s.prop_removed(table));
  try {
    s.prop_pose(table);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("prop 'table' was removed"), std::string::npos);
  }
  EXPECT_THROW(s.remove_prop(table), Error);
}

}  // namespace
}  // namespace tg::world
