#include <gtest/gtest.h>

#include <random>

#include "model/kinematic_tree.h"
#include "test_support.h"

namespace tg::model {
namespace {

VecX random_q(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> d(-1.5, 1.5);
  VecX q(n);
  for (int i = 0; i < n; ++i) q[i] = d(rng);
  return q;
}

KinematicTree dual_tree() {
  KinematicTree t;
  t.add_robot(test::iiwa("left_"), make_pose(Vec3(0, 0.3, 0.9), rpy_to_matrix(0.2, 0, 0.1)));
  t.add_robot(test::iiwa("right_"), make_pose(Vec3(0, -0.3, 0.9), Mat3::Identity()));
  return t;
}

// Rotation vector taking R0 to R1, in world: log(R1 R0^T).
Vec3 rotation_delta(const Mat3& R0, const Mat3& R1) {
  const Eigen::AngleAxisd aa(R1 * R0.transpose());
  return aa.axis() * aa.angle();
}

TEST(Kinematics, PublishedIiwaPositions) {
  KinematicTree t;
  t.add_robot(test::iiwa(), Pose::Identity());
  KinematicsData d;
  d.resize(t);
  VecX q = VecX::Zero(7);
  forward_kinematics(t, q, d);
  const int l7 = t.find_link("link_7");
  EXPECT_NEAR((d.X_WL[l7].translation() - Vec3(0, 0, 1.261)).norm(), 0.0, 1e-3);
  EXPECT_NEAR((d.X_WL[t.find_link("tool")].translation() - Vec3(0, 0, 1.306)).norm(), 0.0, 1e-9);
  q[1] = M_PI / 2;
  forward_kinematics(t, q, d);
  EXPECT_NEAR((d.X_WL[l7].translation() - Vec3(0.901, 0, 0.360)).norm(), 0.0, 1e-3);
}

TEST(Kinematics, BasePoseMovesEverything) {
  KinematicTree a, b;
  a.add_robot(test::iiwa(), Pose::Identity());
  const Pose X_WB = make_pose(Vec3(1, 2, 3), rpy_to_matrix(0.3, -0.2, 1.0));
  b.add_robot(test::iiwa(), X_WB);
  KinematicsData da, db;
  da.resize(a);
  db.resize(b);
  std::mt19937 rng(3);
  const VecX q = random_q(rng, 7);
  forward_kinematics(a, q, da);
  forward_kinematics(b, q, db);
  for (int i = 0; i < a.link_count(); ++i)
    EXPECT_TRUE((X_WB * da.X_WL[i]).isApprox(db.X_WL[i], 1e-12)) << a.link(i).name;
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  const KinematicTree t = dual_tree();
  ASSERT_EQ(t.dof(), 14);
  KinematicsData d, dp;
  d.resize(t);
  dp.resize(t);
  std::mt19937 rng(7);
  Mat6X J(6, t.dof());
  const double h = 1e-6;
  for (int trial = 0; trial < 5; ++trial) {
    const VecX q = random_q(rng, t.dof());
    forward_kinematics(t, q, d);
    for (int link = 0; link < t.link_count(); ++link) {
      // A point off the link origin, fixed in the link.
      const Vec3 p_L(0.03, -0.02, 0.05);
      const Vec3 p_W = d.X_WL[link] * p_L;
      point_jacobian(t, d, link, p_W, J);
      for (int k = 0; k < t.dof(); ++k) {
        VecX qp = q;
        qp[k] += h;
        forward_kinematics(t, qp, dp);
        const Vec3 v = (dp.X_WL[link] * p_L - p_W) / h;
        const Vec3 w = rotation_delta(d.X_WL[link].linear(), dp.X_WL[link].linear()) / h;
        EXPECT_NEAR((J.col(k).head<3>() - v).norm(), 0.0, 1e-5) << t.link(link).name << " q" << k;
        EXPECT_NEAR((J.col(k).tail<3>() - w).norm(), 0.0, 1e-5) << t.link(link).name << " q" << k;
      }
    }
  }
}

TEST(Kinematics, JacobianTimesQdotIsTheVelocityOfFk) {
  const KinematicTree t = dual_tree();
  KinematicsData d0, d1;
  d0.resize(t);
  d1.resize(t);
  std::mt19937 rng(11);
  Mat6X J(6, t.dof());
  const VecX q = random_q(rng, t.dof());
  const VecX qd = random_q(rng, t.dof());
  const double dt = 1e-7;
  forward_kinematics(t, q, d0);
  forward_kinematics(t, q + qd * dt, d1);
  const int link = t.find_link("right_tool");
  const Vec3 p = d0.X_WL[link].translation();
  point_jacobian(t, d0, link, p, J);
  const Eigen::Matrix<double, 6, 1> twist = J * qd;
  const Vec3 v = (d1.X_WL[link].translation() - p) / dt;
  const Vec3 w = rotation_delta(d0.X_WL[link].linear(), d1.X_WL[link].linear()) / dt;
  EXPECT_NEAR((twist.head<3>() - v).norm(), 0.0, 1e-5);
  EXPECT_NEAR((twist.tail<3>() - w).norm(), 0.0, 1e-5);
}

TEST(Kinematics, TaskOnOneArmHasZeroColumnsForTheOther) {
  const KinematicTree t = dual_tree();
  KinematicsData d;
  d.resize(t);
  std::mt19937 rng(5);
  forward_kinematics(t, random_q(rng, t.dof()), d);
  Mat6X J(6, t.dof());
  const int left7 = t.find_link("left_link_7");
  point_jacobian(t, d, left7, d.X_WL[left7].translation(), J);
  EXPECT_EQ(J.rightCols(7).norm(), 0.0);
  EXPECT_GT(J.leftCols(7).norm(), 0.1);
  const int right3 = t.find_link("right_link_3");
  point_jacobian(t, d, right3, d.X_WL[right3].translation(), J);
  EXPECT_EQ(J.leftCols(7).norm(), 0.0);
  EXPECT_EQ(J.rightCols(4).norm(), 0.0);  // joints 4..7 of the right arm do not move link 3
}

TEST(Kinematics, PrismaticJoint) {
  test::TempDir dir;
  const std::string p = dir.file("p.urdf", R"(<?xml version="1.0"?>
<robot name="p">
  <link name="a"/>
  <link name="b"/>
  <joint name="s" type="prismatic">
    <parent link="a"/><child link="b"/>
    <origin xyz="0 0 1" rpy="0 0 1.5707963267948966"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/>
  </joint>
</robot>
)");
  KinematicTree t;
  t.add_robot(load_urdf_file(p), Pose::Identity());
  KinematicsData d;
  d.resize(t);
  VecX q(1);
  q << 0.25;
  forward_kinematics(t, q, d);
  EXPECT_TRUE(d.X_WL[1].translation().isApprox(Vec3(0, 0.25, 1), 1e-12));
  Mat6X J(6, 1);
  point_jacobian(t, d, 1, d.X_WL[1].translation(), J);
  EXPECT_TRUE(J.col(0).head<3>().isApprox(Vec3(0, 1, 0), 1e-12));
  EXPECT_EQ(J.col(0).tail<3>().norm(), 0.0);
}

}  // namespace
}  // namespace tg::model
