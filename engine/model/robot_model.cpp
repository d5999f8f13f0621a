#include "model/robot_model.h"

#include <utility>

namespace tg::model {

const char* joint_type_name(JointType type) {
  switch (type) {
    case JointType::Fixed: return "fixed";
    case JointType::Revolute: return "revolute";
    case JointType::Continuous: return "continuous";
    case JointType::Prismatic: return "prismatic";
  }
  return "?";
}

const char* shape_kind_name(ShapeKind kind) {
  switch (kind) {
    case ShapeKind::Box: return "box";
    case ShapeKind::Cylinder: return "cylinder";
    case ShapeKind::Sphere: return "sphere";
    case ShapeKind::Mesh: return "mesh";
  }
  return "?";
}

int RobotModel::find_link(const std::string& n) const {
  for (std::size_t i = 0; i < links.size(); ++i)
    if (links[i].name == n) return static_cast<int>(i);
  return -1;
}

int RobotModel::default_tool_link() const {
  // Depth of each link: (moving joints, all joints) from the root; joint_order has parents first.
  std::vector<std::pair<int, int>> depth(links.size(), {0, 0});
  int best = root_link;
  for (int jn : joint_order) {
    const Joint& j = joints[static_cast<std::size_t>(jn)];
    const auto& p = depth[static_cast<std::size_t>(j.parent_link)];
    auto& c = depth[static_cast<std::size_t>(j.child_link)];
    c = {p.first + (j.moves() ? 1 : 0), p.second + 1};
    if (c > depth[static_cast<std::size_t>(best)]) best = j.child_link;
  }
  return best;
}

int RobotModel::find_joint(const std::string& n) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == n) return static_cast<int>(i);
  return -1;
}

}  // namespace tg::model
