#pragma once
// One kinematic tree over several robots, each fixed to the world at a base pose. Generalized
// coordinates are the robots' q concatenated in the order they were added (14 for two iiwa).
#include <string>
#include <vector>

#include "core/types.h"
#include "model/robot_model.h"

namespace tg::model {

struct TreeLink {
  std::string name;
  int robot = -1;       // index of the robot it belongs to
  int robot_link = -1;  // index of the link in that robot's model
  int parent = -1;      // tree link index, -1 = world
  Pose X_PJ = Pose::Identity();  // joint frame in the parent (the base pose for a root)
  JointType type = JointType::Fixed;
  Vec3 axis = Vec3::UnitZ();  // in the joint frame
  int q_index = -1;           // generalized coordinate, -1 for fixed
  // Joint position = q_scale * q[q_index] + q_bias: 1 and 0, except for a mimic joint, whose
  // q_index is the joint it follows (its Jacobian column is folded into that one, scaled).
  double q_scale = 1.0, q_bias = 0.0;
  bool mimic = false;
  double joint_position(const VecX& q) const { return q_scale * q[q_index] + q_bias; }
};

class KinematicTree {
 public:
  // Appends `robot` with its root at X_WB; returns the index of its first q.
  int add_robot(const RobotModel& robot, const Pose& X_WB);

  int dof() const { return dof_; }
  int link_count() const { return static_cast<int>(links_.size()); }
  const TreeLink& link(int i) const { return links_[static_cast<std::size_t>(i)]; }
  const std::vector<TreeLink>& links() const { return links_; }
  int find_link(const std::string& name) const;  // -1 when absent
  // Tree link index of each q (the driving joint's link: mimic links are not listed).
  const std::vector<int>& q_links() const { return q_links_; }

 private:
  std::vector<TreeLink> links_;  // parents before children
  std::vector<int> q_links_;
  int dof_ = 0;
  int robots_ = 0;
};

// Poses of every link and joint frame for one q; preallocated by resize().
struct KinematicsData {
  std::vector<Pose> X_WL;  // link frames in world
  void resize(const KinematicTree& tree) { X_WL.assign(static_cast<std::size_t>(tree.link_count()), Pose::Identity()); }
};

void forward_kinematics(const KinematicTree& tree, const VecX& q, KinematicsData& data);

// Geometric Jacobian (world frame) of the point p_W rigidly attached to `link`:
// rows 0-2 linear velocity of the point, rows 3-5 angular velocity of the link.
// J_W must be 6 x dof; columns of joints that do not move the link are zero.
void point_jacobian(const KinematicTree& tree, const KinematicsData& data, int link, const Vec3& p_W,
                    Mat6X& J_W);

}  // namespace tg::model
