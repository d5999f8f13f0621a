#include "core/types.h"

#include <cmath>

namespace tg {

Mat3 rpy_to_matrix(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3::UnitX()))
      .toRotationMatrix();
}

Vec3 matrix_to_rpy(const Mat3& R) {
  // Inverse of Rz(y) Ry(p) Rx(r); pitch in [-pi/2, pi/2].
  const double pitch = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return {roll, pitch, yaw};
}

Pose make_pose(const Vec3& p_AB, const Mat3& R_AB) {
  Pose X = Pose::Identity();
  X.linear() = R_AB;
  X.translation() = p_AB;
  return X;
}

bool all_finite(const Pose& X) { return X.matrix().allFinite(); }

}  // namespace tg
