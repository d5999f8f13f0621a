#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "core/error.h"
#include "geometry/distance.h"
#include "model/mesh_loader.h"
#include "model/urdf_loader.h"
#include "test_support.h"
#include "world/model.h"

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

// Every vertex of every collision mesh lies inside its link's volume (in the link frame), for
// the robot at `urdf`; returns how many vertices were checked.
long long check_mesh_volumes_cover_vertices(const std::string& urdf) {
  model::UrdfOptions o;
  o.load_visual_meshes = false;
  ModelBuilder b;
  b.add_robot("r", model::load_urdf_file(urdf, o), Pose::Identity());
  const auto m = b.compile();
  const RobotInstance& r = m->robots[0];
  long long checked = 0;
  std::size_t next = 0;  // link_volumes are in tree-link order, one per collision shape
  for (int li = 0; li < m->tree.link_count(); ++li) {
    const model::TreeLink& tl = m->tree.link(li);
    for (const model::Shape& s : r.robot.links[static_cast<std::size_t>(tl.robot_link)].collisions) {
      const LinkVolume& lv = m->link_volumes[next++];
      EXPECT_EQ(lv.link, li);
      if (s.kind != model::ShapeKind::Mesh) continue;
      const model::TriangleMesh mesh = model::load_mesh(s.mesh_path, s.mesh_scale);
      double worst = -HUGE_VAL;
      for (const Vec3& v : mesh.vertices) {
        const Vec3 p = s.X_LS * v;
        geometry::DistanceInput in;
        in.a = lv.volume.points;
        in.radius_a = lv.volume.radius;
        in.b = std::span<const Vec3>(&p, 1);
        worst = std::max(worst, geometry::distance(in).distance);
        ++checked;
      }
      EXPECT_LE(worst, 1e-9) << urdf << ": link " << tl.name << ", mesh " << s.mesh_path << ": a vertex " << worst * 1e6
                             << " um outside its volume";
    }
  }
  return checked;
}

// A dense, bumpy sphere mesh (many near-coplanar hull vertices) on a two-link robot.
TEST(WorldModel, MeshLinkVolumesCoverEveryVertex) {
  test::TempDir dir;
  std::ostringstream obj;
  const int nu = 48, nv = 24;
  for (int i = 0; i <= nv; ++i)
    for (int j = 0; j < nu; ++j) {
      const double th = M_PI * i / nv, ph = 2 * M_PI * j / nu;
      const double r = 0.1 * (1.0 + 0.002 * std::sin(7 * ph) * std::sin(5 * th));
      obj << "v " << r * std::sin(th) * std::cos(ph) << " " << r * std::sin(th) * std::sin(ph) << " " << 0.05 + r * std::cos(th) << "\n";
    }
  for (int i = 0; i < nv; ++i)
    for (int j = 0; j < nu; ++j) {
      const int a = i * nu + j + 1, b = i * nu + (j + 1) % nu + 1, c = a + nu, d = b + nu;
      obj << "f " << a << " " << c << " " << b << "\nf " << b << " " << c << " " << d << "\n";
    }
  dir.file("bump.obj", obj.str());
  const std::string link = R"(<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><geometry><mesh filename="bump.obj"/></geometry></collision>)";
  const std::string urdf = dir.file("bump.urdf", "<?xml version=\"1.0\"?>\n<robot name=\"bump\">\n<link name=\"a\">" + link +
                                                     "</link>\n<link name=\"b\">" + link +
                                                     "</link>\n<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child "
                                                     "link=\"b\"/><origin xyz=\"0 0 0.3\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" "
                                                     "upper=\"1\" effort=\"10\" velocity=\"1\"/></joint>\n</robot>\n");
  EXPECT_GT(check_mesh_volumes_cover_vertices(urdf), 2000);
}

// The same on every robot of ../shared/data that loads as it is (Drake's iiwa with its mesh
// collision links; before the exact hull, link 7's volume missed a vertex by 10 um).
TEST(WorldModel, SharedRobotsMeshVolumesCoverEveryVertex) {
  TG_REQUIRE_SHARED(dir, "drake-iiwa14");
  long long checked = 0;
  for (const char* f : {"iiwa14_primitive_collision.relpath.urdf", "iiwa14_polytope_collision.relpath.urdf"})
    checked += check_mesh_volumes_cover_vertices(dir + "/" + f);
  EXPECT_GT(checked, 1000);
  // The published arms (package:// meshes, STL in either case).
  const std::string root = test::shared_data("");
  for (const auto& r : test::kSharedRobots) {
    const long long n = check_mesh_volumes_cover_vertices(root + r.urdf);
    EXPECT_GT(n, 1000) << r.name;
    checked += n;
  }
}

}  // namespace
}  // namespace tg::world
