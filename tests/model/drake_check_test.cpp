// Our robots/iiwa14.urdf against Drake's independent model of the same robot.
#include <gtest/gtest.h>

#include <random>

#include "model/kinematic_tree.h"
#include "test_support.h"

namespace tg::model {
namespace {

struct Pair {
  KinematicTree ours, drake;
  KinematicsData d_ours, d_drake;
  int ours7 = -1, drake7 = -1;
};

TEST(DrakeCheck, PublishedPositionsAgree) {
  TG_REQUIRE_SHARED(path, "drake-iiwa14/iiwa14_primitive_collision.relpath.urdf");
  Pair p;
  p.ours.add_robot(test::iiwa(), Pose::Identity());
  p.drake.add_robot(load_urdf_file(path), Pose::Identity());
  p.d_ours.resize(p.ours);
  p.d_drake.resize(p.drake);
  p.ours7 = p.ours.find_link("link_7");
  p.drake7 = p.drake.find_link("iiwa_link_7");
  ASSERT_GE(p.drake7, 0);
  for (double q2 : {0.0, M_PI / 2}) {
    VecX q = VecX::Zero(7);
    q[1] = q2;
    forward_kinematics(p.ours, q, p.d_ours);
    forward_kinematics(p.drake, q, p.d_drake);
    const Vec3 expected = q2 == 0.0 ? Vec3(0, 0, 1.261) : Vec3(0.901, 0, 0.360);
    EXPECT_LT((p.d_drake.X_WL[p.drake7].translation() - expected).norm(), 1e-3);
    EXPECT_LT((p.d_ours.X_WL[p.ours7].translation() - expected).norm(), 1e-3);
  }
}

TEST(DrakeCheck, AgreesOverRandomConfigurations) {
  TG_REQUIRE_SHARED(path, "drake-iiwa14/iiwa14_primitive_collision.relpath.urdf");
  Pair p;
  p.ours.add_robot(test::iiwa(), Pose::Identity());
  p.drake.add_robot(load_urdf_file(path), Pose::Identity());
  p.d_ours.resize(p.ours);
  p.d_drake.resize(p.drake);
  p.ours7 = p.ours.find_link("link_7");
  p.drake7 = p.drake.find_link("iiwa_link_7");
  // Link frames are oriented differently in the two files; the offset between them is
  // constant when every joint turns the same way, which checks all seven axis signs.
  forward_kinematics(p.ours, VecX::Zero(7), p.d_ours);
  forward_kinematics(p.drake, VecX::Zero(7), p.d_drake);
  const Mat3 R_offset = p.d_drake.X_WL[p.drake7].linear().transpose() * p.d_ours.X_WL[p.ours7].linear();
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 200; ++trial) {
    VecX q(7);
    for (int i = 0; i < 7; ++i) q[i] = u(rng);
    forward_kinematics(p.ours, q, p.d_ours);
    forward_kinematics(p.drake, q, p.d_drake);
    EXPECT_LT((p.d_ours.X_WL[p.ours7].translation() - p.d_drake.X_WL[p.drake7].translation()).norm(), 1e-3);
    const Mat3 R = p.d_drake.X_WL[p.drake7].linear() * R_offset;
    EXPECT_LT((R - p.d_ours.X_WL[p.ours7].linear()).norm(), 1e-6) << "trial " << trial;
  }
}

}  // namespace
}  // namespace tg::model
