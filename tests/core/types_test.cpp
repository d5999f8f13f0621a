#include <gtest/gtest.h>

#include <cmath>

#include "core/types.h"

namespace tg {
namespace {

TEST(Types, RpyFollowsUrdfConvention) {
  // URDF: R = Rz(yaw) Ry(pitch) Rx(roll); yaw = 90 deg maps x to y.
  const Mat3 R = rpy_to_matrix(0, 0, M_PI / 2);
  EXPECT_TRUE((R * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-12));
  const Mat3 P = rpy_to_matrix(0, M_PI / 2, 0);
  EXPECT_TRUE((P * Vec3::UnitZ()).isApprox(Vec3::UnitX(), 1e-12));
}

TEST(Types, RpyRoundTrip) {
  for (const Vec3& rpy : {Vec3(0.1, -0.4, 2.0), Vec3(-2.5, 1.2, -0.3), Vec3(0, 0, 0)}) {
    const Vec3 back = matrix_to_rpy(rpy_to_matrix(rpy.x(), rpy.y(), rpy.z()));
    EXPECT_TRUE(back.isApprox(rpy, 1e-12) || (back - rpy).norm() < 1e-12) << back.transpose();
  }
}

TEST(Types, FinitenessOfPoses) {
  Pose X = make_pose(Vec3(1, 2, 3), Mat3::Identity());
  EXPECT_TRUE(all_finite(X));
  X.translation().x() = std::nan("");
  EXPECT_FALSE(all_finite(X));
}

}  // namespace
}  // namespace tg
