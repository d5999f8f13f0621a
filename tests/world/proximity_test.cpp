#include <gtest/gtest.h>

#include <random>

#include "test_support.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg::world {
namespace {

TEST(Proximity, LinkVolumesFollowTheUrdf) {
  const auto m = test::dual_arm_model();
  // One capsule per link with collision geometry: 8 per arm (link_0 .. link_7).
  ASSERT_EQ(m->link_volumes.size(), 16u);
  const auto& v = m->link_volumes[4];  // left link_4: cylinder r 0.07 from 0 to 0.1845
  EXPECT_EQ(m->tree.link(v.link).name, "left_link_4");
  EXPECT_EQ(v.volume.points.size(), 2u);
  EXPECT_DOUBLE_EQ(v.volume.radius, 0.07);
  EXPECT_NEAR(v.volume.points[0].z(), 0.0, 1e-12);
  EXPECT_NEAR(v.volume.points[1].z(), 0.1845, 1e-12);
}

TEST(Proximity, NearestObstacleAgainstBruteForce) {
  const auto m = test::dual_arm_model();
  State s(m);
  Proximity prox(m);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<ObstacleDistance> out;
  for (int trial = 0; trial < 20; ++trial) {
    VecX q(14);
    for (int i = 0; i < 14; ++i) q[i] = u(rng);
    s.set_q(q);
    std::vector<geometry::Volume> obstacles;
    for (int o = 0; o < 5; ++o)
      obstacles.push_back(geometry::Volume::box(make_pose(Vec3(0.6 + 0.5 * u(rng), 0.8 * u(rng), 1.2 + 0.4 * u(rng)),
                                                          rpy_to_matrix(u(rng), u(rng), u(rng))),
                                                Vec3(0.2, 0.3, 0.4), 0.01));
    prox.update_links(s.kinematics());
    prox.nearest_obstacles(obstacles, std::numeric_limits<double>::infinity(), out);
    ASSERT_EQ(out.size(), 16u);
    for (const auto& r : out) {
      double best = std::numeric_limits<double>::infinity();
      for (const auto& ob : obstacles) {
        geometry::DistanceInput in;
        in.a = prox.world_volumes()[static_cast<std::size_t>(r.volume)].points;
        in.radius_a = prox.world_volumes()[static_cast<std::size_t>(r.volume)].radius;
        in.b = ob.points;
        in.radius_b = ob.radius;
        best = std::min(best, geometry::distance(in).distance);
      }
      ASSERT_GE(r.obstacle, 0);
      EXPECT_NEAR(r.result.distance, best, 1e-9);
    }
  }
  EXPECT_GT(prox.stats().culled, 0);
}

TEST(Proximity, CutoffReportsNothingFarAway) {
  const auto m = test::dual_arm_model();
  State s(m);
  Proximity prox(m);
  prox.update_links(s.kinematics());
  std::vector<geometry::Volume> far = {geometry::Volume::sphere(Vec3(10, 10, 10), 0.1)};
  std::vector<ObstacleDistance> out;
  prox.nearest_obstacles(far, 0.5, out);
  for (const auto& r : out) EXPECT_EQ(r.obstacle, -1);
}

TEST(Proximity, ArmPairsExcludeAdjacentAndRestingOverlaps) {
  const auto m = test::dual_arm_model();
  State s(m);
  Proximity prox(m);
  for (const auto& [a, b] : prox.pair_list()) {
    const auto& la = m->link_volumes[static_cast<std::size_t>(a)];
    const auto& lb = m->link_volumes[static_cast<std::size_t>(b)];
    if (la.robot == lb.robot) {
      EXPECT_NE(m->tree.link(lb.link).parent, la.link);  // never adjacent
    }
  }
  std::vector<LinkPairDistance> out;
  s.set_q(test::home_q());
  prox.update_links(s.kinematics());
  prox.link_pairs(std::numeric_limits<double>::infinity(), out);
  ASSERT_FALSE(out.empty());
  for (const auto& r : out) EXPECT_GT(r.result.distance, 0.0) << m->tree.link(r.link_a).name << " " << m->tree.link(r.link_b).name;
  // Turn the left arm towards the right one until their tools meet: the pair distance drops.
  double before = 1e9, after = 1e9;
  for (const auto& r : out)
    if (m->tree.link(r.link_a).name == "left_link_7" && m->tree.link(r.link_b).name == "right_link_7") before = r.result.distance;
  VecX q = test::home_q();
  q[0] = -1.2;  // left joint 1 towards -y
  q[7] = 1.2;   // right joint 1 towards +y
  s.set_q(q);
  prox.update_links(s.kinematics());
  prox.link_pairs(std::numeric_limits<double>::infinity(), out);
  for (const auto& r : out)
    if (m->tree.link(r.link_a).name == "left_link_7" && m->tree.link(r.link_b).name == "right_link_7") after = r.result.distance;
  EXPECT_LT(after, before);
}

}  // namespace
}  // namespace tg::world
