// URDFs as ROS and PyBullet users write them: package:// paths, missing visual meshes, mimic
// joints, mesh extensions in any case; and the published arms of ../shared/data.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <random>

#include "core/error.h"
#include "model/kinematic_tree.h"
#include "model/urdf_loader.h"
#include "test_support.h"

namespace tg::model {
namespace {

namespace fs = std::filesystem;

const char* kCubeObj =
    "v -0.05 -0.05 0\nv 0.05 -0.05 0\nv 0.05 0.05 0\nv -0.05 0.05 0\n"
    "v -0.05 -0.05 0.1\nv 0.05 -0.05 0.1\nv 0.05 0.05 0.1\nv -0.05 0.05 0.1\n"
    "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";

const char* kInertial = R"(<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>)";

// A two-link robot whose links use `collision` and `visual` mesh file names.
std::string two_links(const std::string& collision, const std::string& visual = "") {
  auto link = [&](const char* name) {
    std::string l = std::string("<link name=\"") + name + "\">" + kInertial;
    if (!visual.empty()) l += "<visual><geometry><mesh filename=\"" + visual + "\"/></geometry></visual>";
    return l + "<collision><geometry><mesh filename=\"" + collision + "\"/></geometry></collision></link>\n";
  };
  return "<?xml version=\"1.0\"?>\n<robot name=\"two\">\n" + link("a") + link("b") +
         "<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/><origin xyz=\"0 0 0.3\"/>"
         "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/></joint>\n"
         "<gazebo reference=\"a\"><material>Gazebo/Grey</material></gazebo>\n"
         "<transmission name=\"t\"><type>transmission_interface/SimpleTransmission</type></transmission>\n</robot>\n";
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// A package folder `name` (package.xml naming it) with meshes/cube.obj, under `root`.
fs::path make_package(const fs::path& root, const std::string& name) {
  const fs::path pkg = root / name;
  fs::create_directories(pkg / "meshes");
  std::ofstream(pkg / "package.xml") << "<?xml version=\"1.0\"?>\n<package format=\"2\">\n  <name>" << name
                                     << "</name>\n  <version>1.0.0</version>\n</package>\n";
  std::ofstream(pkg / "meshes" / "cube.obj") << kCubeObj;
  return pkg;
}

TEST(RosUrdf, PackageFoundAboveTheUrdf) {
  test::TempDir dir;
  const fs::path pkg = make_package(dir.path(), "my_arm_description");
  fs::create_directories(pkg / "urdf" / "deep");
  const std::string urdf = (pkg / "urdf" / "deep" / "arm.urdf").string();
  std::ofstream(urdf) << two_links("package://my_arm_description/meshes/cube.obj");
  const RobotModel r = load_urdf_file(urdf);
  EXPECT_EQ(r.links[0].collisions[0].mesh_path, (pkg / "meshes" / "cube.obj").string());
  EXPECT_EQ(r.links[0].collisions[0].points.size(), 8u);
}

TEST(RosUrdf, PackageFoundAlongRosPackagePath) {
  test::TempDir dir;
  const fs::path ws = fs::path(dir.path()) / "ws" / "src";
  const fs::path pkg = make_package(ws / "group", "other_description");
  fs::create_directories(fs::path(dir.path()) / "elsewhere");
  const std::string urdf = dir.file("elsewhere/arm.urdf", two_links("package://other_description/meshes/cube.obj"));
  const std::string missing = error_of([&] { load_urdf_file(urdf); });
  EXPECT_NE(missing.find("no package 'other_description'"), std::string::npos) << missing;
  EXPECT_NE(missing.find("ROS_PACKAGE_PATH (not set)"), std::string::npos) << missing;
  EXPECT_NE(missing.find("elsewhere/arm.urdf:3: link 'a'"), std::string::npos) << missing;
  ::setenv("ROS_PACKAGE_PATH", (dir.path() + "/nothing:" + ws.string()).c_str(), 1);
  const RobotModel r = load_urdf_file(urdf);
  ::unsetenv("ROS_PACKAGE_PATH");
  EXPECT_EQ(r.links[1].collisions[0].mesh_path, (pkg / "meshes" / "cube.obj").string());
}

// PyBullet's Panda writes package://meshes/collision/link0.obj for <urdf dir>/meshes/collision.
TEST(RosUrdf, PackagePathRelativeToTheUrdfAsPyBulletWritesIt) {
  test::TempDir dir;
  fs::create_directories(dir.path("meshes/collision"));
  dir.file("meshes/collision/cube.obj", kCubeObj);
  const RobotModel r = load_urdf_file(dir.file("panda.urdf", two_links("package://meshes/collision/cube.obj")));
  EXPECT_EQ(r.links[0].collisions[0].mesh_path, dir.path("meshes/collision/cube.obj"));
}

TEST(RosUrdf, PackageWithoutTheFileSaysWhere) {
  test::TempDir dir;
  const fs::path pkg = make_package(dir.path(), "p");
  const std::string e = error_of([&] { load_urdf_file(dir.file("p/a.urdf", two_links("package://p/meshes/nope.stl"))); });
  EXPECT_NE(e.find("package 'p' is " + pkg.string() + ", which has no meshes/nope.stl"), std::string::npos) << e;
}

TEST(RosUrdf, MeshExtensionInAnyCase) {
  test::TempDir dir;
  dir.file("cube.OBJ", kCubeObj);
  const RobotModel r = load_urdf_file(dir.file("a.urdf", two_links("cube.obj")));
  EXPECT_EQ(r.links[0].collisions[0].mesh_path, dir.path("cube.OBJ"));
  // The stem must match exactly: only the extension's case is free.
  EXPECT_NE(error_of([&] { load_urdf_file(dir.file("b.urdf", two_links("CUBE.obj"))); }).find("not found"), std::string::npos);
}

TEST(RosUrdf, MissingVisualMeshIsAWarningAndTheCollisionIsDrawn) {
  test::TempDir dir;
  dir.file("cube.obj", kCubeObj);
  const std::string urdf = dir.file("a.urdf", two_links("cube.obj", "package://gone/visual/cube.dae"));
  const RobotModel r = load_urdf_file(urdf);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("2 link(s) drawn as their collision geometry"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("no package 'gone'"), std::string::npos) << r.warnings[0];
  for (const Link& l : r.links) {
    EXPECT_TRUE(l.visuals_from_collision);
    ASSERT_EQ(l.visuals.size(), 1u);
    EXPECT_EQ(l.visuals[0].triangles.size(), 12u);
  }
  // Not loading visual meshes: the path is not even needed.
  UrdfOptions o;
  o.load_visual_meshes = false;
  const RobotModel q = load_urdf_file(urdf, o);
  EXPECT_TRUE(q.warnings.empty());
  EXPECT_FALSE(q.links[0].visuals_from_collision);
  // A missing collision mesh is still an error.
  EXPECT_NE(error_of([&] { load_urdf_file(dir.file("c.urdf", two_links("gone.obj", "cube.obj"))); }).find("mesh file 'gone.obj' not found"),
            std::string::npos);
}

TEST(RosUrdf, DegenerateCollisionMeshIsAnErrorWithTheLine) {
  test::TempDir dir;
  dir.file("point.obj", "v 0.1 0.1 0.1\nv 0.1 0.1 0.1\nv 0.1 0.1 0.1\nf 1 2 3\n");
  dir.file("line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  dir.file("flat.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const std::string point = error_of([&] { load_urdf_file(dir.file("p.urdf", two_links("point.obj"))); });
  EXPECT_NE(point.find("p.urdf:3: link 'a': collision mesh 'point.obj' is degenerate: its vertices are all one point"),
            std::string::npos)
      << point;
  const std::string line = error_of([&] { load_urdf_file(dir.file("l.urdf", two_links("line.obj"))); });
  EXPECT_NE(line.find("l.urdf:3: link 'a': collision mesh 'line.obj' is degenerate: its 3 vertices lie on one line, 2.0"),
            std::string::npos)
      << line;
  // A plate is a surface: kept.
  EXPECT_EQ(load_urdf_file(dir.file("f.urdf", two_links("flat.obj"))).links[0].collisions[0].points.size(), 3u);
}

// A gripper: finger2 mimics finger1 (x 2 + 0.01), finger3 mimics finger2 (a chain).
std::string gripper(const std::string& mimic2, const std::string& mimic3 = "<mimic joint=\"f2\" multiplier=\"-1\"/>",
                    const char* type3 = "prismatic") {
  std::string s = "<?xml version=\"1.0\"?>\n<robot name=\"g\">\n";
  for (const char* l : {"palm", "l1", "l2", "l3"}) s += std::string("<link name=\"") + l + "\">" + kInertial + "</link>\n";
  s += "<joint name=\"f1\" type=\"revolute\"><parent link=\"palm\"/><child link=\"l1\"/><origin xyz=\"0 0 0.1\"/>"
       "<axis xyz=\"1 0 0\"/><limit lower=\"-2\" upper=\"2\" effort=\"1\" velocity=\"1\"/></joint>\n";
  s += "<joint name=\"f2\" type=\"prismatic\"><parent link=\"l1\"/><child link=\"l2\"/><origin xyz=\"0 0.05 0\"/>"
       "<axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>" + mimic2 + "</joint>\n";
  s += std::string("<joint name=\"f3\" type=\"") + type3 + "\"><parent link=\"l2\"/><child link=\"l3\"/><origin xyz=\"0 0 0.05\"/>"
       "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>" + mimic3 + "</joint>\n</robot>\n";
  return s;
}

TEST(RosUrdf, MimicJointsFollowInKinematicsAndJacobians) {
  const RobotModel r = load_urdf_string(gripper("<mimic joint=\"f1\" multiplier=\"2\" offset=\"0.01\"/>"), "g.urdf", ".");
  ASSERT_EQ(r.dof(), 1);
  const Joint& f2 = r.joints[static_cast<std::size_t>(r.find_joint("f2"))];
  const Joint& f3 = r.joints[static_cast<std::size_t>(r.find_joint("f3"))];
  EXPECT_TRUE(f2.is_mimic());
  EXPECT_EQ(f2.q_index, 0);
  EXPECT_DOUBLE_EQ(f2.mimic_multiplier, 2.0);
  EXPECT_DOUBLE_EQ(f3.mimic_multiplier, -2.0);  // chain: -1 * (2 q + 0.01)
  EXPECT_DOUBLE_EQ(f3.mimic_offset, -0.01);
  KinematicTree t;
  t.add_robot(r, Pose::Identity());
  EXPECT_EQ(t.q_links().size(), 1u);
  KinematicsData d, d2;
  d.resize(t);
  d2.resize(t);
  const int l3 = t.find_link("l3");
  VecX q(1);
  q << 0.3;
  forward_kinematics(t, q, d);
  // f1 turns 0.3 rad about x; f2 slides 2 * 0.3 + 0.01 along the turned y; f3 slides -0.61 along z.
  const Mat3 R = Eigen::AngleAxisd(0.3, Vec3::UnitX()).toRotationMatrix();
  const Vec3 expected = Vec3(0, 0, 0.1) + R * (Vec3(0, 0.05, 0) + Vec3(0, 0.61, 0) + Vec3(0, 0, 0.05) + Vec3(0, 0, -0.61));
  EXPECT_NEAR((d.X_WL[static_cast<std::size_t>(l3)].translation() - expected).norm(), 0.0, 1e-12);
  // The Jacobian column is the derivative through both mimic joints.
  const Vec3 p = d.X_WL[static_cast<std::size_t>(l3)] * Vec3(0.01, 0.02, 0.03);
  Mat6X J(6, 1);
  point_jacobian(t, d, l3, p, J);
  const double h = 1e-6;
  VecX qh = q;
  qh[0] += h;
  forward_kinematics(t, qh, d2);
  const Vec3 ph = d2.X_WL[static_cast<std::size_t>(l3)] * Vec3(0.01, 0.02, 0.03);
  EXPECT_NEAR(((ph - p) / h - J.col(0).head<3>()).norm(), 0.0, 1e-5);
}

TEST(RosUrdf, BadMimicsAreErrorsWithTheLine) {
  const std::string missing = error_of([] { load_urdf_string(gripper("<mimic joint=\"nope\"/>"), "g.urdf", "."); });
  EXPECT_NE(missing.find("g.urdf:8: joint 'f2': <mimic joint='nope'> names a joint that does not exist (joints are: 'f1', 'f2', 'f3')"),
            std::string::npos)
      << missing;
  const std::string loop =
      error_of([] { load_urdf_string(gripper("<mimic joint=\"f3\"/>", "<mimic joint=\"f2\"/>"), "g.urdf", "."); });
  EXPECT_NE(loop.find("mimic joints form a loop: f2 -> f3 -> f2"), std::string::npos) << loop;
  const std::string self = error_of([] { load_urdf_string(gripper("<mimic joint=\"f2\"/>", ""), "g.urdf", "."); });
  EXPECT_NE(self.find("mimic joints form a loop: f2 -> f2"), std::string::npos) << self;
  const std::string fixed = error_of([] { load_urdf_string(gripper("", "<mimic joint=\"f1\"/>", "fixed"), "g.urdf", "."); });
  EXPECT_NE(fixed.find("joint 'f3': a fixed joint cannot mimic another"), std::string::npos) << fixed;
  const std::string bad = error_of([] { load_urdf_string(gripper("<mimic joint=\"f1\" multiplier=\"x\"/>"), "g.urdf", "."); });
  EXPECT_NE(bad.find("g.urdf:8: joint 'f2': <mimic> attribute 'multiplier' = \"x\": expected a finite number"), std::string::npos)
      << bad;
}

// FK of the published arms against the positions their SOURCE.txt gives (q in the file's order).
struct FkCheck {
  const char* robot;
  std::vector<std::pair<int, double>> q;  // joint index, value; the others 0
  const char* link;
  Vec3 p;
};

TEST(SharedRobots, ForwardKinematicsMatchesTheirSources) {
  TG_REQUIRE_SHARED(root, "");
  const std::vector<FkCheck> checks = {
      {"panda", {}, "panda_link8", {0.088, 0, 0.926}},
      {"panda", {}, "panda_hand_tcp", {0.088, 0, 0.8226}},
      {"panda", {{7, 0.04}}, "panda_leftfinger", {0.1163, -0.0283, 0.8676}},
      {"panda", {{7, 0.04}}, "panda_rightfinger", {0.0597, 0.0283, 0.8676}},
      {"ur10", {}, "tool0", {1.1843, 0.2561, 0.0116}},
      {"ur10", {{1, -M_PI / 2}}, "tool0", {0.1157, 0.2561, 1.3116}},
      {"kinova", {}, "end_effector_link", {0, -0.0249, 1.1874}},
      {"kinova", {{1, M_PI / 2}}, "end_effector_link", {0.9026, -0.0248, 0.2848}},
  };
  for (const FkCheck& c : checks) {
    const char* urdf = nullptr;
    for (const auto& r : test::kSharedRobots)
      if (std::string(r.name) == c.robot) urdf = r.urdf;
    ASSERT_TRUE(urdf);
    UrdfOptions o;
    o.load_visual_meshes = false;
    const RobotModel r = load_urdf_file(root + urdf, o);
    KinematicTree t;
    t.add_robot(r, Pose::Identity());
    KinematicsData d;
    d.resize(t);
    VecX q = VecX::Zero(t.dof());
    for (const auto& [i, v] : c.q) q[i] = v;
    forward_kinematics(t, q, d);
    const int l = t.find_link(c.link);
    ASSERT_GE(l, 0) << c.link;
    EXPECT_NEAR((d.X_WL[static_cast<std::size_t>(l)].translation() - c.p).norm(), 0.0, 2e-4) << c.robot << " " << c.link;
  }
}

// Our robots/ur10.urdf (primitive geometry, written from the published data) has the same
// kinematics as ROS-Industrial's UR10: its "tool" is their tool0 at every q.
TEST(SharedRobots, ShippedUr10MatchesRosIndustrials) {
  TG_REQUIRE_SHARED(root, "ur10");
  UrdfOptions o;
  o.load_visual_meshes = false;
  KinematicTree ours, theirs;
  ours.add_robot(load_urdf_file(test::root_path("robots/ur10.urdf")), Pose::Identity());
  theirs.add_robot(load_urdf_file(root + "/ur_description/urdf/ur10_robot.urdf", o), Pose::Identity());
  ASSERT_EQ(ours.dof(), 6);
  ASSERT_EQ(theirs.dof(), 6);
  KinematicsData a, b;
  a.resize(ours);
  b.resize(theirs);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(-M_PI, M_PI);
  for (int k = 0; k < 100; ++k) {
    VecX q(6);
    for (int i = 0; i < 6; ++i) q[i] = d(rng);
    forward_kinematics(ours, q, a);
    forward_kinematics(theirs, q, b);
    const Pose& X = a.X_WL[static_cast<std::size_t>(ours.find_link("tool"))];
    const Pose& Y = b.X_WL[static_cast<std::size_t>(theirs.find_link("tool0"))];
    EXPECT_NEAR((X.translation() - Y.translation()).norm(), 0.0, 1e-6) << k;
    EXPECT_NEAR((X.linear() - Y.linear()).norm(), 0.0, 1e-6) << k;
  }
}

TEST(SharedRobots, LoadAsPublished) {
  TG_REQUIRE_SHARED(root, "");
  struct Expect {
    int dof, links, warnings;
  };
  const std::map<std::string, Expect> expect = {{"panda", {8, 13, 1}}, {"ur10", {6, 11, 1}}, {"kinova", {7, 9, 0}}};
  for (const auto& sr : test::kSharedRobots) {
    const RobotModel r = load_urdf_file(root + sr.urdf);
    const Expect& e = expect.at(sr.name);
    EXPECT_EQ(r.dof(), e.dof) << sr.name;
    EXPECT_EQ(static_cast<int>(r.links.size()), e.links) << sr.name;
    // Panda and UR10 ship without their COLLADA visual meshes: drawn as collision geometry.
    EXPECT_EQ(static_cast<int>(r.warnings.size()), e.warnings) << sr.name;
  }
}

}  // namespace
}  // namespace tg::model
