#pragma once
// Eigen aliases and small pose helpers shared by every layer.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace tg {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;
using Pose = Eigen::Isometry3d;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// URDF convention: fixed-axis roll, pitch, yaw, i.e. R = Rz(yaw) * Ry(pitch) * Rx(roll).
Mat3 rpy_to_matrix(double roll, double pitch, double yaw);
Vec3 matrix_to_rpy(const Mat3& R);

Pose make_pose(const Vec3& p_AB, const Mat3& R_AB);

bool all_finite(const Pose& X);

}  // namespace tg
