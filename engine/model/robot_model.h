#pragma once
// An immutable robot description loaded from URDF: links, joints, limits, inertials and
// geometry. Names carry the load prefix ("left_joint_1"). Nothing here changes after loading.
#include <array>
#include <string>
#include <vector>

#include "core/types.h"

namespace tg::model {

enum class JointType { Fixed, Revolute, Continuous, Prismatic };
enum class ShapeKind { Box, Cylinder, Sphere, Mesh };

const char* joint_type_name(JointType type);
const char* shape_kind_name(ShapeKind kind);

struct Shape {
  ShapeKind kind = ShapeKind::Box;
  Pose X_LS = Pose::Identity();  // shape frame in the link frame
  Vec3 box_size = Vec3::Zero();   // full edge lengths
  double radius = 0.0;            // cylinder, sphere
  double length = 0.0;            // cylinder, along the shape's z axis
  std::string mesh_path;          // resolved file path (mesh only)
  Vec3 mesh_scale = Vec3::Ones();
  // Mesh vertices in the shape frame, scaled. Collision meshes hold all their vertices as
  // loaded (world::ModelBuilder::add_robot keeps only the exact convex hull's); visual meshes
  // hold all vertices with the triangles below.
  std::vector<Vec3> points;
  std::vector<std::array<int, 3>> triangles;
  Eigen::Vector4d rgba{0.7, 0.7, 0.7, 1.0};
};

struct Inertial {
  double mass = 0.0;
  Pose X_LI = Pose::Identity();  // centre of mass frame in the link frame
  Mat3 I_I = Mat3::Zero();       // rotational inertia about the COM, in the inertial frame
};

struct Link {
  std::string name;
  int parent_joint = -1;  // -1 for the root link
  std::vector<int> child_joints;
  bool has_inertial = false;
  Inertial inertial;
  std::vector<Shape> collisions;
  std::vector<Shape> visuals;
  // The visuals are copies of the collision shapes (a visual mesh file was not found).
  bool visuals_from_collision = false;
};

struct Joint {
  std::string name;
  JointType type = JointType::Fixed;
  int parent_link = -1;
  int child_link = -1;
  Pose X_PJ = Pose::Identity();  // joint frame (= child link frame at q = 0) in the parent link
  Vec3 axis = Vec3::UnitZ();     // unit axis in the joint frame
  bool has_limits = false;       // position limits (revolute, prismatic)
  double lower = 0.0, upper = 0.0;
  double velocity = 0.0;  // max |qdot|, 0 = unlimited
  double effort = 0.0;    // max |tau|, 0 = unlimited
  // Index into this robot's q, -1 for fixed joints. A mimic joint has the q of the joint it
  // follows (its own position is mimic_multiplier * q + mimic_offset) and no q of its own.
  int q_index = -1;
  int mimic = -1;  // the joint whose q drives this one (after following mimic chains), -1 if none
  double mimic_multiplier = 1.0, mimic_offset = 0.0;

  bool moves() const { return type != JointType::Fixed; }
  bool is_mimic() const { return mimic >= 0; }
};

struct RobotModel {
  std::string name;    // URDF robot name
  std::string prefix;  // prepended to every link and joint name
  std::string source;  // file it came from
  std::vector<Link> links;
  std::vector<Joint> joints;
  int root_link = -1;
  std::vector<int> joint_order;  // joints, parents before children
  std::vector<int> dof_joints;   // moving joints with a q of their own, in q order (no mimic joints)
  // What loading noticed but did not refuse (a visual mesh that was not found, ...), one line each.
  std::vector<std::string> warnings;
  int dof() const { return static_cast<int>(dof_joints.size()); }

  int find_link(const std::string& name) const;   // -1 when absent
  // The link a task moves when a scene names none: the end of the longest chain of moving
  // joints from the root, followed through fixed joints to its last link (the flange or tool
  // frame; ties go to the first in the file).
  int default_tool_link() const;
  int find_joint(const std::string& name) const;  // -1 when absent
};

}  // namespace tg::model
