#include <gtest/gtest.h>

#include "core/error.h"
#include "test_support.h"

namespace tg::world {
namespace {

using test::error_of;

TEST(WorldModel, DualArmHasFourteenNamedJoints) {
  const auto m = test::dual_arm_model();
  ASSERT_EQ(m->dof(), 14);
  EXPECT_EQ(m->q_names.front(), "left_joint_1");
  EXPECT_EQ(m->q_names.back(), "right_joint_7");
  EXPECT_EQ(m->robots[1].q_offset, 7);
  EXPECT_GE(m->tree.find_link("right_tool"), 0);
  EXPECT_NEAR(m->qd_max[3], 75.0 * M_PI / 180.0, 1e-5);
}

TEST(WorldModel, SameUrdfTwiceWithoutPrefixIsAnError) {
  ModelBuilder b;
  b.add_robot("a", test::iiwa(), Pose::Identity());
  b.add_robot("b", test::iiwa(), Pose::Identity());
  EXPECT_NE(error_of([&] { b.compile(); }).find("load it with a prefix"), std::string::npos);
}

TEST(WorldModel, DuplicateNamesAndBadProps) {
  ModelBuilder b;
  b.add_robot("a", test::iiwa("a_"), Pose::Identity());
  EXPECT_NE(error_of([&] { b.add_robot("a", test::iiwa("b_"), Pose::Identity()); }).find("used twice"), std::string::npos);
  PropSpec p;
  p.name = "box";
  p.size = Vec3(1, 1, -1);
  EXPECT_NE(error_of([&] { b.add_prop(p); }).find("prop 'box': size z must be a positive number"), std::string::npos);
  p.size = Vec3(1, 1, 1);
  p.X_WP.translation().x() = std::nan("");
  EXPECT_NE(error_of([&] { b.add_prop(p); }).find("non-finite"), std::string::npos);
}

TEST(WorldModel, RateOutOfRange) {
  ModelBuilder b;
  PhysicsSettings s;
  s.rate_hz = 0.5;
  EXPECT_NE(error_of([&] { b.set_settings(s); }).find("between 10 and 100000 Hz"), std::string::npos);
}

TEST(WorldModel, CompiledModelIsFrozen) {
  ModelBuilder b;
  b.add_robot("a", test::iiwa("a_"), Pose::Identity());
  b.compile();
  EXPECT_TRUE(b.frozen());
  EXPECT_NE(error_of([&] { b.add_robot("b", test::iiwa("b_"), Pose::Identity()); }).find("already compiled"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.compile(); }).find("already compiled"), std::string::npos);
}

TEST(WorldModel, UnknownLinkListsLinks) {
  const auto m = test::dual_arm_model();
  const std::string msg = error_of([&] { m->link_index("left_link_9"); });
  EXPECT_NE(msg.find("unknown link 'left_link_9'"), std::string::npos);
  EXPECT_NE(msg.find("left_link_7"), std::string::npos);
}

}  // namespace
}  // namespace tg::world
