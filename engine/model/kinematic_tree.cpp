#include "model/kinematic_tree.h"

#include "core/error.h"

namespace tg::model {

int KinematicTree::add_robot(const RobotModel& robot, const Pose& X_WB) {
  const int q_offset = dof_;
  const int robot_index = robots_++;
  std::vector<int> tree_index(robot.links.size(), -1);
  TreeLink root;
  root.name = robot.links[static_cast<std::size_t>(robot.root_link)].name;
  root.robot = robot_index;
  root.robot_link = robot.root_link;
  root.X_PJ = X_WB;
  tree_index[static_cast<std::size_t>(robot.root_link)] = link_count();
  links_.push_back(root);
  for (int jn : robot.joint_order) {
    const Joint& j = robot.joints[static_cast<std::size_t>(jn)];
    TreeLink l;
    l.name = robot.links[static_cast<std::size_t>(j.child_link)].name;
    l.robot = robot_index;
    l.robot_link = j.child_link;
    l.parent = tree_index[static_cast<std::size_t>(j.parent_link)];
    TG_ASSERT(l.parent >= 0, "joint order must visit parents first");
    l.X_PJ = j.X_PJ;
    l.type = j.type;
    l.axis = j.axis;
    if (j.moves()) {
      l.q_index = q_offset + j.q_index;
      if (j.is_mimic()) {
        l.mimic = true;
        l.q_scale = j.mimic_multiplier;
        l.q_bias = j.mimic_offset;
      } else {
        q_links_.push_back(link_count());
      }
    }
    tree_index[static_cast<std::size_t>(j.child_link)] = link_count();
    links_.push_back(l);
  }
  dof_ += robot.dof();
  return q_offset;
}

int KinematicTree::find_link(const std::string& name) const {
  for (std::size_t i = 0; i < links_.size(); ++i)
    if (links_[i].name == name) return static_cast<int>(i);
  return -1;
}

void forward_kinematics(const KinematicTree& tree, const VecX& q, KinematicsData& data) {
  TG_ASSERT(q.size() == tree.dof(), "q size must match the tree");
  TG_ASSERT(static_cast<int>(data.X_WL.size()) == tree.link_count(), "KinematicsData not sized");
  for (int i = 0; i < tree.link_count(); ++i) {
    const TreeLink& l = tree.link(i);
    Pose X = l.parent < 0 ? l.X_PJ : data.X_WL[static_cast<std::size_t>(l.parent)] * l.X_PJ;
    if (l.q_index >= 0) {
      const double qi = l.joint_position(q);
      if (l.type == JointType::Prismatic)
        X.translation() += X.linear() * (l.axis * qi);
      else
        X.linear() = X.linear() * Eigen::AngleAxisd(qi, l.axis).toRotationMatrix();
    }
    data.X_WL[static_cast<std::size_t>(i)] = X;
  }
}

void point_jacobian(const KinematicTree& tree, const KinematicsData& data, int link, const Vec3& p_W,
                    Mat6X& J_W) {
  TG_ASSERT(J_W.cols() == tree.dof(), "Jacobian must have one column per q");
  TG_ASSERT(link >= 0 && link < tree.link_count(), "link index out of range");
  J_W.setZero();
  // The child link frame sits on the joint axis, so its origin and rotation give the axis.
  for (int i = link; i >= 0; i = tree.link(i).parent) {
    const TreeLink& l = tree.link(i);
    if (l.q_index < 0) continue;
    const Pose& X_WJ = data.X_WL[static_cast<std::size_t>(i)];
    const Vec3 a_W = X_WJ.linear() * l.axis;
    // += and q_scale: a mimic joint adds its motion, scaled, to the column of the q it follows.
    if (l.type == JointType::Prismatic) {
      J_W.col(l.q_index).head<3>() += l.q_scale * a_W;
    } else {
      J_W.col(l.q_index).head<3>() += l.q_scale * a_W.cross(p_W - X_WJ.translation());
      J_W.col(l.q_index).tail<3>() += l.q_scale * a_W;
    }
  }
}

}  // namespace tg::model
