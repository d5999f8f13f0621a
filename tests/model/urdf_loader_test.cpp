#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <algorithm>
#include <cctype>
#include <sstream>

#include "core/error.h"
#include "model/urdf_loader.h"
#include "test_support.h"
#include "world/model.h"

namespace tg::model {
namespace {

using test::TempDir;

// Expects load to fail with a message that contains every fragment.
void expect_error(const std::string& path, std::initializer_list<std::string> fragments) {
  try {
    load_urdf_file(path);
    FAIL() << "loading " << path << " should have failed";
  } catch (const Error& e) {
    const std::string msg = e.what();
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "message: " << msg << "\nmissing: " << f;
  }
}

const char* kTwoLinks = R"(<?xml version="1.0"?>
<robot name="two">
  <link name="a"/>
  <link name="b"/>
  <joint name="j" type="%TYPE%">
    <parent link="a"/>
    <child link="b"/>
    <origin xyz="%XYZ%" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    %LIMIT%
  </joint>
</robot>
)";

std::string two_links(const std::string& type, const std::string& xyz = "0 0 1",
                      const std::string& limit = R"(<limit lower="-1" upper="1" velocity="1" effort="1"/>)") {
  std::string s = kTwoLinks;
  s.replace(s.find("%TYPE%"), 6, type);
  s.replace(s.find("%XYZ%"), 5, xyz);
  s.replace(s.find("%LIMIT%"), 7, limit);
  return s;
}

TEST(UrdfLoader, LoadsOurIiwa14) {
  const RobotModel r = test::iiwa();
  EXPECT_EQ(r.name, "iiwa14");
  EXPECT_EQ(r.links.size(), 9u);  // link_0..link_7 and tool
  EXPECT_EQ(r.joints.size(), 8u);
  ASSERT_EQ(r.dof(), 7);
  const double deg = M_PI / 180.0;
  const double lim[] = {170, 120, 170, 120, 170, 120, 175};
  const double vel[] = {85, 85, 100, 75, 130, 135, 135};
  const double eff[] = {320, 320, 176, 176, 110, 40, 40};
  for (int i = 0; i < 7; ++i) {
    const Joint& j = r.joints[static_cast<std::size_t>(r.dof_joints[static_cast<std::size_t>(i)])];
    EXPECT_EQ(j.name, "joint_" + std::to_string(i + 1));
    EXPECT_EQ(j.q_index, i);
    EXPECT_NEAR(j.upper, lim[i] * deg, 1e-5);
    EXPECT_NEAR(j.lower, -lim[i] * deg, 1e-5);
    EXPECT_NEAR(j.velocity, vel[i] * deg, 1e-5);
    EXPECT_NEAR(j.effort, eff[i], 1e-9);
  }
  EXPECT_EQ(r.links[static_cast<std::size_t>(r.root_link)].name, "link_0");
  for (const Link& l : r.links) {
    if (l.name == "tool") continue;
    EXPECT_TRUE(l.has_inertial) << l.name;
    EXPECT_GT(l.inertial.mass, 0.0) << l.name;
    ASSERT_EQ(l.collisions.size(), 1u) << l.name;
    EXPECT_EQ(l.collisions[0].kind, ShapeKind::Cylinder);
    EXPECT_FALSE(l.visuals.empty());
  }
}

TEST(UrdfLoader, PrefixMakesNamesUnique) {
  const RobotModel r = test::iiwa("left_");
  EXPECT_GE(r.find_link("left_link_7"), 0);
  EXPECT_GE(r.find_joint("left_joint_2"), 0);
  EXPECT_EQ(r.find_link("link_7"), -1);
}

TEST(UrdfLoader, AllJointTypes) {
  TempDir dir;
  for (const char* type : {"revolute", "prismatic", "continuous", "fixed"}) {
    const RobotModel r = load_urdf_file(dir.file("r.urdf", two_links(type)));
    EXPECT_EQ(joint_type_name(r.joints[0].type), std::string(type));
    EXPECT_EQ(r.dof(), std::string(type) == "fixed" ? 0 : 1);
  }
}

TEST(UrdfLoader, MissingFile) { expect_error("/nonexistent/robot.urdf", {"/nonexistent/robot.urdf", "not found"}); }

TEST(UrdfLoader, MalformedXmlNamesFileAndLine) {
  TempDir dir;
  const std::string p = dir.file("bad.urdf", "<?xml version=\"1.0\"?>\n<robot name=\"x\">\n  <link name=\"a\">\n</robot>\n");
  expect_error(p, {p + ":", "malformed XML"});
}

// TinyXML reads past the end of a text that ends inside a UTF-8 character (a fuzzing finding,
// tests/fuzz/corpus/urdf/utf8_cut.urdf): such text is refused before it is parsed.
TEST(UrdfLoader, TextThatIsNotUtf8IsAnError) {
  TempDir dir;
  const std::string head = "<?xml version=\"1.0\"?>\n<robot name=\"x\">\n  <link name=\"a";
  std::string p = dir.file("cut.urdf", head + "\xdb\xdb\xdb");
  expect_error(p, {p + ":3:", "not valid UTF-8 (byte 0xDB)"});
  p = dir.file("end.urdf", head + "\xdb");
  expect_error(p, {p + ":3:", "the file ends inside a UTF-8 character"});
  p = dir.file("nul.urdf", head + std::string(1, '\0') + "\"/>\n</robot>\n");
  expect_error(p, {p + ":3:", "a NUL byte"});
  // Valid UTF-8 beyond ASCII is text like any other.
  p = dir.file("ok.urdf", "<?xml version=\"1.0\"?>\n<!-- Gelenk \xc3\xbc -->\n<robot name=\"x\">\n  <link name=\"a\"/>\n</robot>\n");
  EXPECT_EQ(load_urdf_file(p).links.size(), 1u);
}

TEST(UrdfLoader, NotAUrdf) {
  TempDir dir;
  const std::string p = dir.file("bad.urdf", "<?xml version=\"1.0\"?>\n<robots/>\n");
  expect_error(p, {p, "no <robot> element"});
}

TEST(UrdfLoader, UnknownJointTypeNamesTheJointLine) {
  TempDir dir;
  const std::string p = dir.file("bad.urdf", two_links("ball"));
  expect_error(p, {p + ":5:", "[j]", "ball"});
}

TEST(UrdfLoader, FloatingJointIsRejected) {
  TempDir dir;
  const std::string p = dir.file("bad.urdf", two_links("floating", "0 0 1", ""));
  expect_error(p, {p + ":5:", "joint 'j'", "floating", "not supported"});
}

TEST(UrdfLoader, NanOriginNamesTheJoint) {
  TempDir dir;
  const std::string p = dir.file("bad.urdf", two_links("revolute", "0 nan 1"));
  expect_error(p, {p + ":8:", "joint 'j'", "<origin> attribute 'xyz' = \"0 nan 1\": expected 3 finite numbers"});
}

TEST(UrdfLoader, RevoluteWithoutLimit) {
  TempDir dir;
  const std::string p = dir.file("bad.urdf", two_links("revolute", "0 0 1", ""));
  expect_error(p, {p, "j"});
}

TEST(UrdfLoader, LoopIsRejected) {
  TempDir dir;
  const std::string p = dir.file("loop.urdf", R"(<?xml version="1.0"?>
<robot name="loop">
  <link name="a"/>
  <link name="b"/>
  <link name="c"/>
  <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
  <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
  <joint name="ca" type="fixed"><parent link="c"/><child link="a"/></joint>
</robot>
)");
  expect_error(p, {p + ":8:", "joint 'ca'", "is its own ancestor"});
}

TEST(UrdfLoader, TwoParentsIsRejected) {
  TempDir dir;
  const std::string p = dir.file("two.urdf", R"(<?xml version="1.0"?>
<robot name="two">
  <link name="a"/>
  <link name="b"/>
  <link name="c"/>
  <joint name="ab" type="fixed"><parent link="a"/><child link="c"/></joint>
  <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
</robot>
)");
  expect_error(p, {p + ":7:", "joint 'bc'", "link 'c' already has parent joint 'ab'"});
}

TEST(UrdfLoader, NegativeCylinderRadius) {
  TempDir dir;
  const std::string p = dir.file("neg.urdf", R"(<?xml version="1.0"?>
<robot name="neg">
  <link name="a">
    <collision><geometry><cylinder radius="-0.1" length="0.2"/></geometry></collision>
  </link>
</robot>
)");
  expect_error(p, {p});
}

const char* kCubeObj =
    "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\nv 0 0 0\n"
    "f 1 2 3\nf 1 3 4\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\nf 9 1 2\n";

std::string mesh_robot(const std::string& file) {
  return R"(<?xml version="1.0"?>
<robot name="m">
  <link name="a">
    <visual><geometry><mesh filename=")" + file + R"(" scale="0.5 0.5 0.5"/></geometry></visual>
    <collision><geometry><mesh filename=")" + file + R"(" scale="0.5 0.5 0.5"/></geometry></collision>
  </link>
</robot>
)";
}

TEST(UrdfLoader, ObjMeshBecomesConvexHullForCollision) {
  TempDir dir;
  dir.file("cube.obj", kCubeObj);
  const RobotModel r = load_urdf_file(dir.file("m.urdf", mesh_robot("cube.obj")));
  const Shape& c = r.links[0].collisions[0];
  EXPECT_EQ(c.kind, ShapeKind::Mesh);
  EXPECT_EQ(c.points.size(), 9u);  // every vertex, scaled; the world model keeps the hull's
  // In the world model the inner vertex is gone: the exact hull's 8 corners, exactly scaled.
  world::ModelBuilder b;
  b.add_robot("m", r, Pose::Identity());
  const auto m = b.compile();
  const Shape& h = m->robots[0].robot.links[0].collisions[0];
  EXPECT_EQ(h.points.size(), 8u);
  for (const Vec3& p : h.points) EXPECT_EQ(p.cwiseAbs().maxCoeff(), 0.5);
  const Shape& v = r.links[0].visuals[0];
  EXPECT_EQ(v.points.size(), 9u);
  EXPECT_EQ(v.triangles.size(), 13u);
}

TEST(UrdfLoader, StlMeshLoads) {
  TempDir dir;
  // ASCII STL tetrahedron.
  const std::string stl = R"(solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 1 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 1 0 0
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
endsolid t
)";
  dir.file("t.stl", stl);
  const RobotModel r = load_urdf_file(dir.file("m.urdf", mesh_robot("t.stl")));
  EXPECT_GE(r.links[0].collisions[0].points.size(), 4u);  // per facet, as the STL lists them
  world::ModelBuilder b;
  b.add_robot("m", r, Pose::Identity());
  EXPECT_EQ(b.compile()->robots[0].robot.links[0].collisions[0].points.size(), 4u);  // the hull's
}

TEST(UrdfLoader, MissingMeshNamesLinkAndFile) {
  TempDir dir;
  const std::string p = dir.file("m.urdf", mesh_robot("nothere.obj"));
  expect_error(p, {p + ":3:", "link 'a'", "nothere.obj", "not found"});
}

TEST(UrdfLoader, CorruptMeshNamesFile) {
  TempDir dir;
  dir.file("junk.stl", "this is not a mesh at all");
  const std::string p = dir.file("m.urdf", mesh_robot("junk.stl"));
  expect_error(p, {p + ":3:", "link 'a'", "junk.stl"});
}

TEST(UrdfLoader, LoadsDrakePolytopeModelWithMeshes) {
  TG_REQUIRE_SHARED(path, "drake-iiwa14/iiwa14_polytope_collision.relpath.urdf");
  const RobotModel r = load_urdf_file(path);
  EXPECT_EQ(r.dof(), 7);
  int mesh_collisions = 0;
  for (const Link& l : r.links)
    for (const Shape& s : l.collisions)
      if (s.kind == ShapeKind::Mesh) {
        ++mesh_collisions;
        EXPECT_GE(s.points.size(), 4u);
      }
  EXPECT_GT(mesh_collisions, 0);
}


// Every numeric attribute of the shipped iiwa URDF, set in turn to "abc", "nan", "" and "-1":
// the file is either rejected with a message that names its line, or loads with every link's
// collision volumes intact. Never a silently missing volume (urdfdom alone drops a geometry it
// cannot parse with a console warning).
TEST(UrdfLoader, NoCorruptedNumberDropsACollisionVolume) {
  std::ifstream in(test::root_path("robots/iiwa14.urdf"));
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string xml = buf.str();
  const RobotModel good = load_urdf_string(xml, "iiwa14.urdf", test::root_path("robots"));
  // Every numeric attribute: name="value" with one of these names.
  const std::vector<std::string> names = {"xyz", "rpy", "size", "radius", "length", "scale", "value",
                                          "ixx", "ixy", "ixz", "iyy", "iyz", "izz", "lower", "upper",
                                          "effort", "velocity", "damping", "friction"};
  struct Attr {
    std::string name;
    std::size_t value_at, value_length;
  };
  std::vector<Attr> attrs;
  for (std::size_t eq = xml.find("=\""); eq != std::string::npos; eq = xml.find("=\"", eq + 2)) {
    std::size_t start = eq;
    while (start > 0 && (std::isalnum(static_cast<unsigned char>(xml[start - 1])) || xml[start - 1] == '_')) --start;
    const std::string name = xml.substr(start, eq - start);
    const std::size_t end = xml.find('"', eq + 2);
    if (std::find(names.begin(), names.end(), name) != names.end() && end != std::string::npos)
      attrs.push_back({name, eq + 2, end - eq - 2});
  }
  int cases = 0, rejected = 0;
  for (const Attr& a : attrs) {
    const std::size_t value_at = a.value_at;
    for (const char* bad : {"abc", "nan", "", "-1"}) {
      std::string x = xml;
      x.replace(value_at, a.value_length, bad);
      ++cases;
      try {
        const RobotModel r = load_urdf_string(x, "iiwa14.urdf", test::root_path("robots"));
        ASSERT_EQ(r.links.size(), good.links.size());
        for (std::size_t l = 0; l < r.links.size(); ++l)
          ASSERT_EQ(r.links[l].collisions.size(), good.links[l].collisions.size())
              << a.name << "=\"" << bad << "\" at offset " << value_at << " lost a collision volume of " << r.links[l].name;
      } catch (const Error& e) {
        ++rejected;
        EXPECT_NE(std::string(e.what()).find("iiwa14.urdf:"), std::string::npos) << e.what();
      }
    }
  }
  EXPECT_GT(cases, 400);
  EXPECT_GT(rejected, cases / 2);
}

// Values no robot has (a wrong unit or exponent) are errors naming the attribute: an origin of
// 1e300 m, a sphere of 1e12 m.
TEST(UrdfLoader, ValuesBeyondARobotsSizeAreErrors) {
  TempDir dir;
  const std::string p = dir.file("far.urdf", R"(<?xml version="1.0"?>
<robot name="one">
  <link name="a">
    <collision><origin xyz="0 0 1e300"/><geometry><box size="1 1 1"/></geometry></collision>
  </link>
</robot>
)");
  expect_error(p, {p + ":4:", "<origin> attribute 'xyz' = \"0 0 1e300\": beyond +-1000 m"});
  const std::string q = dir.file("big.urdf", R"(<?xml version="1.0"?>
<robot name="one">
  <link name="a">
    <collision><geometry><sphere radius="1e12"/></geometry></collision>
  </link>
</robot>
)");
  expect_error(q, {q + ":4:", "<sphere> attribute 'radius' = \"1e12\": beyond +-1000 m"});
}

// A shape urdfdom does not know, an empty or missing <geometry>, a mesh without a file: urdfdom
// drops the element with a console warning and the link loses that volume (for a collision
// element: invisible to the distances and the physics). Each is an error naming the line.
TEST(UrdfLoader, AGeometryUrdfdomWouldDropIsAnError) {
  TempDir dir;
  struct Case {
    const char* element;
    const char* fragment;
  };
  const Case cases[] = {
      {R"(<collision><geometry><capsule radius="0.02" length="0.3"/></geometry></collision>)",
       "<capsule> is not a URDF shape (a <geometry> holds one box, cylinder, sphere or mesh)"},
      {R"(<collision><geometry><cylindre radius="0.02" length="0.3"/></geometry></collision>)", "<cylindre> is not a URDF shape"},
      {R"(<collision><geometry></geometry></collision>)", "<geometry> of a <collision> is empty"},
      {R"(<collision><origin xyz="0 0 0"/></collision>)", "<collision> has no <geometry>"},
      {R"(<collision><geometry><mesh/></geometry></collision>)", "<mesh> has no filename"},
      {R"(<collision><geometry><box size="1 1 1"/><sphere radius="1"/></geometry></collision>)",
       "<geometry> holds <box> and <sphere>: one shape per <geometry>"},
      {R"(<visual><geometry><capsule radius="0.02" length="0.3"/></geometry></visual>)", "<capsule> is not a URDF shape"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const std::string p = dir.file("shape" + std::to_string(k++) + ".urdf", std::string(R"(<?xml version="1.0"?>
<robot name="one">
  <link name="a">
    )") + c.element + R"(
  </link>
</robot>
)");
    expect_error(p, {p + ":4: link 'a': ", c.fragment});
  }
}

// Names urdfdom reports without a place: a second link or joint of one name, an element without
// a name, a <limit> without its effort or velocity.
TEST(UrdfLoader, NamesAndLimitsUrdfdomReportsWithoutAPlace) {
  TempDir dir;
  const std::string twice = dir.file("twice.urdf", R"(<?xml version="1.0"?>
<robot name="one">
  <link name="a"/>
  <link name="a"/>
</robot>
)");
  expect_error(twice, {twice + ":4: a second link named 'a' (the first is at line 3)"});
  const std::string unnamed = dir.file("unnamed.urdf", R"(<?xml version="1.0"?>
<robot name="one">
  <link name="a"/>
  <link/>
</robot>
)");
  expect_error(unnamed, {unnamed + ":4: a <link> without a name"});
  for (const char* limit : {R"(<limit lower="-1" upper="1" velocity="1"/>)", R"(<limit lower="-1" upper="1" effort="1"/>)"}) {
    const std::string p = dir.file("limit.urdf", two_links("revolute", "0 0 1", limit));
    expect_error(p, {p + ":10: joint 'j': <limit> attribute '", "' is missing"});
  }
}

TEST(UrdfLoader, InertiaMustBePositiveDefinite) {
  TempDir dir;
  const std::string p = dir.file("bad.urdf", R"(<?xml version="1.0"?>
<robot name="one">
  <link name="a">
    <inertial>
      <mass value="1"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="-1" iyz="0" izz="1"/>
    </inertial>
  </link>
</robot>
)");
  expect_error(p, {p + ":6:", "link 'a'", "<inertia> is not positive definite"});
  // A massless frame with an all-zero inertia is a link too (Franka's panda_link8).
  const std::string frame = dir.file("frame.urdf", R"(<?xml version="1.0"?>
<robot name="one">
  <link name="a">
    <inertial>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
)");
  EXPECT_NO_THROW(load_urdf_file(frame));
}

}  // namespace
}  // namespace tg::model
