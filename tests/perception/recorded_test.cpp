// Recorded data in: the JSON reader, 16-bit depth PNGs with intrinsics, trajectories, PCD
// clouds through PCL's IO, the perceive run on a synthetic recording, every bad-input path,
// and the real recordings of ../shared/data (Open3D's RGB-D frames, PCL's bunny).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/json.h"
#include "geometry/distance.h"
#include "recorded/perceive.h"
#include "recorded/recorded.h"
#include "report/png.h"
#include "recorded_support.h"
#include "test_support.h"

namespace tg {
namespace {

using test::error_of;
using test::kInfo320;
using test::synthetic_depth;
namespace fs = std::filesystem;

TEST(Json, ParsesDocuments) {
  const JsonValue v = parse_json(R"({"a": [1, -2.5e1, true, null], "b": {"c": "x\"y\u0041"}, "e": []})", "t");
  ASSERT_TRUE(v.is_object());
  ASSERT_EQ(v.find("a")->array().size(), 4u);
  EXPECT_EQ(v.find("a")->array()[1].number(), -25.0);
  EXPECT_TRUE(v.find("a")->array()[2].boolean());
  EXPECT_EQ(v.find("a")->array()[3].type(), JsonValue::Type::Null);
  EXPECT_EQ(v.find("b")->find("c")->string(), "x\"yA");
  EXPECT_TRUE(v.find("e")->array().empty());
  EXPECT_EQ(v.find("zz"), nullptr);
}

TEST(Json, MalformedTextNamesLineAndColumn) {
  // Devices and folders are not read at all (a read of /dev/zero would never end).
  EXPECT_NE(error_of([] { read_json_file("/dev/zero"); }).find("/dev/zero: not a regular file (a device, pipe or socket)"),
            std::string::npos);
  EXPECT_NE(error_of([] { read_json_file("/tmp"); }).find("/tmp: not a regular file (a folder)"), std::string::npos);
  EXPECT_EQ(error_of([] { parse_json("{\n  \"a\": 1,\n  \"b\" 2}", "cam.json"); }), "cam.json:3:7: expected ':' after the key \"b\"");
  EXPECT_NE(error_of([] { parse_json("[1, 2", "x"); }).find("x:1:6: expected ',' or ']'"), std::string::npos);
  EXPECT_NE(error_of([] { parse_json("{} x", "x"); }).find("unexpected text after the document"), std::string::npos);
  EXPECT_NE(error_of([] { parse_json("\"abc", "x"); }).find("unterminated string"), std::string::npos);
  EXPECT_NE(error_of([] { parse_json("1e999", "x"); }).find("bad number"), std::string::npos);
  EXPECT_NE(error_of([] { parse_json(std::string(500, '['), "x"); }).find("nested too deeply"), std::string::npos);
  EXPECT_NE(error_of([] { read_json_file("/nonexistent/cam.json"); }).find("cannot open"), std::string::npos);
  EXPECT_EQ(error_of([] { parse_json("{\"a\": 1 2}", "x"); }), "x:1:9: expected ',' or '}' in an object");
  EXPECT_EQ(error_of([] { parse_json("{1: 2}", "x"); }), "x:1:2: expected a key in quotes");
  EXPECT_EQ(error_of([] { parse_json("{\"a\": }", "x"); }), "x:1:7: unexpected character '}'");
  EXPECT_EQ(error_of([] { parse_json("\n\n", "x"); }), "x:3:1: unexpected end of the document");
  EXPECT_EQ(error_of([] { parse_json("\"a\\qb\"", "x"); }), "x:1:4: unknown escape \\q");
  EXPECT_EQ(error_of([] { parse_json("[\"a\tb\"]", "x"); }), "x:1:4: control character in a string");
  EXPECT_EQ(error_of([] { parse_json("[\"\\ud800\"]", "x"); }), "x:1:9: bad \\u escape (unpaired surrogate)");
  EXPECT_EQ(error_of([] { parse_json("[-]", "x"); }), "x:1:3: bad number");
  EXPECT_EQ(error_of([] { parse_json(std::string(300, '['), "x"); }), "x:1:201: nested too deeply (more than 200 levels)");
}

TEST(Recorded, CameraInfoInBothFormats) {
  test::TempDir dir;
  const auto ours = recorded::read_camera_info(dir.file("a.json", R"({"width": 640, "height": 480, "fx": 525, "fy": 526,
      "cx": 319.5, "cy": 239.5, "depth_scale": 5000,
      "camera_to_world": [[0,-1,0,1],[1,0,0,2],[0,0,1,3],[0,0,0,1]]})"));
  EXPECT_EQ(ours.camera.width, 640);
  EXPECT_EQ(ours.camera.fy, 526);
  EXPECT_EQ(ours.depth_scale, 5000);
  EXPECT_TRUE(ours.has_pose);
  EXPECT_TRUE(ours.camera.X_WC.translation().isApprox(Vec3(1, 2, 3)));
  EXPECT_TRUE((ours.camera.X_WC.linear() * Vec3::UnitX()).isApprox(Vec3::UnitY()));
  const auto o3d = recorded::read_camera_info(
      dir.file("b.json", R"({"width": 640, "height": 480, "intrinsic_matrix": [525, 0, 0, 0, 520, 0, 319.5, 239.5, 1]})"));
  EXPECT_EQ(o3d.camera.fx, 525);
  EXPECT_EQ(o3d.camera.fy, 520);
  EXPECT_EQ(o3d.camera.cy, 239.5);
  EXPECT_EQ(o3d.depth_scale, 1000);
  EXPECT_FALSE(o3d.has_pose);
}

TEST(Recorded, BadCameraInfoIsAClearError) {
  test::TempDir dir;
  auto err = [&](const std::string& text) {
    const std::string p = dir.file("c.json", text);
    return error_of([&] { recorded::read_camera_info(p); });
  };
  EXPECT_NE(err(R"({"width": 640, "height": 480})").find("no \"fx\""), std::string::npos);
  EXPECT_NE(err(R"({"height": 480, "fx": 1, "fy": 1, "cx": 0, "cy": 0})").find("no \"width\""), std::string::npos);
  EXPECT_NE(err(R"({"width": 64.5, "height": 480, "fx": 1, "fy": 1, "cx": 0, "cy": 0})").find("whole number"), std::string::npos);
  EXPECT_NE(err(R"({"width": 64, "height": 48, "fx": 0, "fy": 1, "cx": 0, "cy": 0})").find("must be > 0"), std::string::npos);
  EXPECT_NE(err(R"({"width": 64, "height": 48, "intrinsic_matrix": [1, 2, 3]})").find("9 numbers"), std::string::npos);
  EXPECT_NE(err(R"({"width": 64, "height": 48, "fx": 1, "fy": 1, "cx": 0, "cy": 0, "depth_scale": -1})").find("depth_scale"),
            std::string::npos);
  EXPECT_NE(err(R"({"width": 64, "height": 48, "fx": 1, "fy": 1, "cx": 0, "cy": 0,
                   "camera_to_world": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})").find("not a rigid transform"),
            std::string::npos);
  EXPECT_NE(err(R"({"width": 64, "height": 48, "fx": 1, "fy": 1, "cx": 0, "cy": 0,
                   "camera_to_world": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,5]]})").find("its last row must be 0, 0, 0, 1"),
            std::string::npos);
  // Open3D's matrix with a skew or a scaled last entry: read as a plain pinhole before, now refused.
  EXPECT_NE(err(R"({"width": 64, "height": 48, "intrinsic_matrix": [525, 0, 0, 3, 520, 0, 31.5, 23.5, 1]})")
                .find("must be a pinhole without skew"),
            std::string::npos);
  EXPECT_NE(err(R"({"width": 64, "height": 48, "intrinsic_matrix": [525, 0, 0, 0, 520, 0, 31.5, 23.5, 7]})")
                .find("entry 9 must be 1"),
            std::string::npos);
  EXPECT_NE(err(R"([1, 2])").find("must be a JSON object"), std::string::npos);
}

TEST(Recorded, DepthPngRoundTripAndBadImages) {
  test::TempDir dir;
  const auto mm = synthetic_depth(true);
  report::write_png_gray16(dir.path("d.png"), 320, 240, mm.data());
  const auto info = recorded::read_camera_info(dir.file("d.json", kInfo320));
  ASSERT_EQ(recorded::info_beside(dir.path("d.png")).value_or(""), dir.path("d.json"));
  const auto f = recorded::read_depth_frame(dir.path("d.png"), info);
  EXPECT_FLOAT_EQ(f.depth[160 * 1 + 120 * 320], 2.0f);
  EXPECT_FLOAT_EQ(f.depth[5 + 120 * 320], 3.0f);
  EXPECT_EQ(f.depth[7], 0.0f);
  EXPECT_EQ(f.valid, 320 * 239);
  // An 8-bit colour image is not a depth image.
  std::vector<std::uint8_t> rgb(320 * 240 * 3, 100);
  report::write_png_rgb(dir.path("c.png"), 320, 240, rgb.data());
  EXPECT_NE(error_of([&] { recorded::read_depth_frame(dir.path("c.png"), info); }).find("must be a 16-bit single-channel (grey) PNG; this one is 8-bit RGB"),
            std::string::npos);
  // A size that differs from the intrinsics'.
  std::vector<std::uint16_t> small(160 * 120, 1000);
  report::write_png_gray16(dir.path("s.png"), 160, 120, small.data());
  EXPECT_NE(error_of([&] { recorded::read_depth_frame(dir.path("s.png"), info); }).find("the image is 160 x 120 but its intrinsics"),
            std::string::npos);
  // Not a PNG, truncated PNG, missing file.
  EXPECT_NE(error_of([&] { report::read_png_gray16(dir.file("t.png", "hello")); }).find("not a PNG file"), std::string::npos);
  {
    std::ifstream in(dir.path("d.png"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    dir.file("cut.png", bytes.substr(0, bytes.size() / 2));
  }
  EXPECT_NE(error_of([&] { report::read_png_gray16(dir.path("cut.png")); }).find("corrupt PNG"), std::string::npos);
  EXPECT_NE(error_of([&] { report::read_png_gray16(dir.path("none.png")); }).find("cannot open"), std::string::npos);
}

TEST(Recorded, TrajectoryLog) {
  test::TempDir dir;
  const auto poses = recorded::read_trajectory_log(dir.file("t.log",
      "0 0 1\n1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 1 2\n0 -1 0 0\n1 0 0 0\n0 0 1 2\n0 0 0 1\n"));
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_TRUE(poses[0].translation().isApprox(Vec3(0.5, 0, 0)));
  EXPECT_TRUE(poses[1].translation().isApprox(Vec3(0, 0, 2)));
  EXPECT_NE(error_of([&] { recorded::read_trajectory_log(dir.file("a.log", "0 0 1\n1 0 0 0\n0 1 0 0\n")); })
                .find("a.log:3: the file ends inside a 4x4 pose"), std::string::npos);
  EXPECT_NE(error_of([&] { recorded::read_trajectory_log(dir.file("b.log", "x y z\n")); }).find("b.log:1: expected a line of three"),
            std::string::npos);
  EXPECT_NE(error_of([&] { recorded::read_trajectory_log(dir.file("c.log", "\n")); }).find("no poses"), std::string::npos);
  // A row of five numbers, and a last row that is not 0 0 0 1: not a rigid pose (they were read
  // as if they were one).
  EXPECT_NE(error_of([&] { recorded::read_trajectory_log(dir.file("d.log", "0 0 1\n1 0 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")); })
                .find("d.log:2: a row of a 4x4 pose has four numbers, this one has more ('0' after the fourth)"),
            std::string::npos);
  EXPECT_NE(error_of([&] { recorded::read_trajectory_log(dir.file("e.log", "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 7\n")); })
                .find("e.log:5: the last row of a rigid 4x4 pose is 0 0 0 1"),
            std::string::npos);
}

TEST(Recorded, PcdThroughPcl) {
  test::TempDir dir;
  const std::string ok = dir.file("ok.pcd",
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
      "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1 2 3\nnan nan nan\n4 5 6\n");
  const auto c = recorded::read_pcd(ok);
  ASSERT_EQ(c.points.size(), 2u);
  EXPECT_EQ(c.dropped, 1);
  EXPECT_TRUE(c.points[1].isApprox(Vec3(4, 5, 6)));
  // Written back (labelled, binary) and read again, as PCD and PLY.
  recorded::write_labelled_cloud(dir.path("w.pcd"), c.points, {1, 2});
  EXPECT_EQ(recorded::read_pcd(dir.path("w.pcd")).points.size(), 2u);
  recorded::write_labelled_cloud(dir.path("w.ply"), c.points, {1, 2});
  EXPECT_GT(fs::file_size(dir.path("w.ply")), 50u);
  EXPECT_NE(error_of([&] { recorded::write_labelled_cloud(dir.path("w.txt"), c.points, {1, 2}); }).find(".pcd or .ply"),
            std::string::npos);
  // Corrupt: short data, no x y z fields, garbage, missing.
  EXPECT_NE(error_of([&] {
              recorded::read_pcd(dir.file("short.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                                                       "COUNT 1 1 1\nWIDTH 10\nHEIGHT 1\nPOINTS 10\nDATA ascii\n1 2 3\n4 5\n"));
            }).find("short.pcd: the header declares 10 points of 3 values, more than the 10 bytes of data can hold"),
            std::string::npos);
  // ASCII data that does not parse, types and sizes PCL would misread: errors, never zeros.
  const std::string head = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
                           "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n";
  const std::vector<std::pair<std::string, std::string>> bad_clouds = {
      {head + "1 2 3\nabc def ghi\n4 5 6\n", "a.pcd:13: 'abc' is not a number"},
      {head + "1 2 3\n4 5\n6 7 8\n", "a.pcd:13: 2 values on a point's line, the header's fields make 3"},
      {head + "1 2 3\n4 5 6 7\n6 7 8\n", "a.pcd:13: 4 values on a point's line"},
      {head + "1 2 3\n4 5 6\n", "a.pcd: 2 data lines for the 3 points the header declares"},
      {head + "1 2 3\n4 5 6\n7 8 9\n1 1 1\n", "a.pcd:15: more data lines than the 3 points"},
      {head + "1 2 3\n4 5 6\n7 8 9x\n", "'9x' is not a number"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nWIDTH 1\nDATA ascii\n1 2 3\n", "a.pcd:3: TYPE entries must be F, I or U, got 'Q'"},
      {"FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", "field 3 is TYPE F of SIZE 3 (F takes 4 or 8 bytes"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000000000\nDATA ascii\n1 2 3\n",
       "declares 1000000000 points of 3 values, more than the 6 bytes"},
      {head + "1 2 3\n", "a.pcd: the header declares 3 points of 3 values, more than the 6 bytes"},
      // Fuzzing findings: each crashed PCL's reader or read past its data (tests/fuzz/corpus/pcd).
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nFIELDS x y\nWIDTH 1\nDATA ascii\n1 2 3\n", "a.pcd:4: a second FIELDS line"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nFIELDS x y z w\nWIDTH 1\nDATA ascii\n1 2 3\n", "a.pcd:4: a second FIELDS line"},
      {"\r\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", "a.pcd:1: a header line starts with white space"},
      {"FIELDS x y z\n SIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", "a.pcd:2: a header line starts with white space"},
      {"FIELDS x y z\nSIZE 4>> 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", "SIZE entries must be whole numbers >= 1, got '4>>'"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary\n123456789012", "a.pcd:5: the header needs WIDTH before DATA"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 1\nDATA binary\n123456789012", "POINTS 1 is not WIDTH x HEIGHT (2 x 1)"},
      {"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n#\x01\nTYPE I U I\n",
       "a.pcd:9: the data after DATA starts a line with 'TYPE', which PCL would read as a header entry"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4611686018427387904\nHEIGHT 4\nDATA binary\n1234",
       "is too short for 9223372036854775807 points"},
  };
  for (const auto& bad : bad_clouds) {
    const std::string& text = bad.first;
    const std::string& message = bad.second;
    const std::string e = error_of([&] { recorded::read_pcd(dir.file("a.pcd", text)); });
    EXPECT_NE(e.find(message), std::string::npos) << e;
  }
  // x, y, z in any stored type: PCL's own conversion to PointXYZ matched only 4-byte floats and
  // read 8-byte or integer coordinates as (0, 0, 0), silently. And a cloud of no points.
  {
    const double xyz[3] = {1.5, -2.25, 3.0};
    std::string bytes = "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n";
    bytes.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
    const auto d = recorded::read_pcd(dir.file("double.pcd", bytes));
    ASSERT_EQ(d.points.size(), 1u);
    EXPECT_EQ(d.points[0], Vec3(1.5, -2.25, 3.0));
    const auto i = recorded::read_pcd(dir.file(
        "int.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 2 1 4\nTYPE I U I\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n-7 200 9\n"));
    ASSERT_EQ(i.points.size(), 1u);
    EXPECT_EQ(i.points[0], Vec3(-7, 200, 9));
    EXPECT_TRUE(recorded::read_pcd(dir.file("empty.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\n"
                                                         "HEIGHT 1\nPOINTS 0\nDATA binary\n"))
                    .points.empty());
  }
  EXPECT_NE(error_of([&] {
              recorded::read_pcd(dir.file("rgb.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS intensity\nSIZE 4\nTYPE F\nCOUNT 1\n"
                                                     "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n7\n"));
            }).find("no x, y, z fields"),
            std::string::npos);
  EXPECT_NE(error_of([&] { recorded::read_pcd(dir.file("junk.pcd", "not a cloud at all\n")); })
                .find("junk.pcd:1: unknown header entry 'not' (not a PCD file?)"),
            std::string::npos);
  EXPECT_NE(error_of([&] { recorded::read_pcd(dir.file("e.pcd", "")); }).find("ends before the header's DATA line"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              recorded::read_pcd(dir.file("s.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n"));
            }).find("s.pcd:3: SIZE has 2 entries for 3 fields"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              recorded::read_pcd(dir.file("neg.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH -3\nDATA ascii\n"));
            }).find("WIDTH must be a whole number"),
            std::string::npos);
  // A binary cloud cut short.
  {
    std::ifstream in(dir.path("w.pcd"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    dir.file("cut.pcd", bytes.substr(0, bytes.size() - 10));
  }
  EXPECT_NE(error_of([&] { recorded::read_pcd(dir.path("cut.pcd")); }).find("is too short for 2 points of 20 bytes"),
            std::string::npos);
  EXPECT_NE(error_of([&] { recorded::read_pcd(dir.path("none.pcd")); }).find("cannot open"), std::string::npos);
  // A non-finite point handed to the chain directly is refused.
  perception::Perception perc;
  const std::vector<Vec3> bad = {Vec3(0, 0, 1), Vec3(NAN, 0, 1)};
  EXPECT_NE(error_of([&] { perc.update_points(bad, {}); }).find("point 1 of the cloud is not finite"), std::string::npos);
  // Beyond the voxel grid's range (21 bits per axis): an error, not a key that wraps.
  const std::vector<Vec3> far = {Vec3(0, 0, 1), Vec3(30000.0, 0, 1)};
  EXPECT_NE(error_of([&] { perc.update_points(far, {}); }).find("m from the world origin, the range of the voxel grid"),
            std::string::npos);
}

// A recording of a board in front of a wall, with the empty wall as background: one cluster,
// one volume that covers every board point, and every file written.
TEST(Recorded, PerceiveFindsTheBoardOverTheBackground) {
  test::TempDir dir;
  const auto bg = synthetic_depth(false), fg = synthetic_depth(true);
  report::write_png_gray16(dir.path("bg.png"), 320, 240, bg.data());
  report::write_png_gray16(dir.path("f1.png"), 320, 240, fg.data());
  report::write_png_gray16(dir.path("f2.png"), 320, 240, fg.data());
  dir.file("bg.json", kInfo320);
  dir.file("f1.json", kInfo320);
  dir.file("f2.json", kInfo320);
  recorded::PerceiveOptions o;
  o.inputs = {dir.path("f1.png"), dir.path("f2.png")};
  o.background = {dir.path("bg.png")};
  o.out_dir = dir.path("out");
  const auto r = recorded::perceive(o, nullptr);
  ASSERT_EQ(r.frames.size(), 2u);
  for (const auto& f : r.frames) {
    ASSERT_EQ(f.cluster_sizes.size(), 1u) << f.input;
    ASSERT_EQ(f.volumes.size(), 1u);
    EXPECT_GT(f.foreground, 1000);
    EXPECT_EQ(f.track_ids[0], 1);  // tracked from one frame to the next
  }
  // The board's corners (2 m away) lie inside the volume (points + radius).
  const auto& v = r.frames[1].volumes[0];
  for (const Vec3& corner : {Vec3(-0.19, -0.29, 2), Vec3(0.19, 0.29, 2), Vec3(0.19, -0.29, 2), Vec3(0, 0, 2)}) {
    double d = 1e9;
    geometry::DistanceInput in;
    in.a = std::span<const Vec3>(&corner, 1);
    in.b = v.points;
    in.radius_b = v.radius;
    d = geometry::distance(in).distance;
    EXPECT_LE(d, 0.0) << corner.transpose();
  }
  for (const char* f : {"f1_clusters.pcd", "f1_clusters.ply", "f1_volumes.json", "f1_overlay.png", "f2_overlay.png", "perceive.json"})
    EXPECT_TRUE(fs::exists(dir.path("out/") + f)) << f;
  const auto back = recorded::read_pcd(dir.path("out/f1_clusters.pcd"));
  EXPECT_EQ(static_cast<int>(back.points.size()), r.frames[0].cluster_sizes[0]);
  const JsonValue vol = read_json_file(dir.path("out/f1_volumes.json"));
  EXPECT_EQ(vol.find("volumes")->array().size(), 1u);
  const JsonValue sum = read_json_file(dir.path("out/perceive.json"));
  EXPECT_EQ(sum.find("timings")->find("total")->find("count")->number(), 2.0);
  // Without the background, the wall is an obstacle too.
  o.background.clear();
  o.inputs = {dir.path("f1.png")};
  o.out_dir = dir.path("out2");
  EXPECT_EQ(recorded::perceive(o, nullptr).frames[0].cluster_sizes.size(), 2u);
}

// Two cameras as one frame set: the same board seen by a camera at the origin and by one 5 m to
// the side (its pose from its JSON): the merged cloud holds two boards 5 m apart.
TEST(Recorded, PerceiveFrameSetsOfSeveralCameras) {
  test::TempDir dir;
  const auto bg = synthetic_depth(false), fg = synthetic_depth(true);
  const std::string side = R"({"width": 320, "height": 240, "fx": 300, "fy": 300, "cx": 159.5, "cy": 119.5,
    "camera_to_world": [[1,0,0,5],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})";
  for (const char* name : {"a_bg", "a1", "a2"}) dir.file(std::string(name) + ".json", kInfo320);
  for (const char* name : {"b_bg", "b1", "b2"}) dir.file(std::string(name) + ".json", side);
  for (const char* name : {"a_bg", "b_bg"}) report::write_png_gray16(dir.path(std::string(name) + ".png"), 320, 240, bg.data());
  for (const char* name : {"a1", "a2", "b1", "b2"}) report::write_png_gray16(dir.path(std::string(name) + ".png"), 320, 240, fg.data());
  recorded::PerceiveOptions o;
  o.cameras = 2;
  o.inputs = {dir.path("a1.png"), dir.path("b1.png"), dir.path("a2.png"), dir.path("b2.png")};
  o.background = {dir.path("a_bg.png"), dir.path("b_bg.png")};
  o.out_dir = dir.path("out");
  const auto r = recorded::perceive(o, nullptr);
  ASSERT_EQ(r.frames.size(), 2u);
  ASSERT_EQ(r.frames[1].cluster_sizes.size(), 2u);
  ASSERT_EQ(r.frames[1].inputs.size(), 2u);
  double xmin = 1e9, xmax = -1e9;
  for (const auto& v : r.frames[1].volumes)
    for (const Vec3& p : v.points) {
      xmin = std::min(xmin, p.x());
      xmax = std::max(xmax, p.x());
    }
  EXPECT_NEAR(xmin, -0.2, 0.03);
  EXPECT_NEAR(xmax, 5.2, 0.03);
  for (const char* f : {"a1_cam1_overlay.png", "a1_cam2_overlay.png", "a2_cam2_overlay.png", "a1_volumes.json"})
    EXPECT_TRUE(fs::exists(dir.path("out/") + f)) << f;
  // Sets must be whole, clouds cannot join them, a trajectory is for one camera.
  o.inputs.pop_back();
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("3 depth frames do not make whole sets of 2 cameras"),
            std::string::npos);
  o.inputs = {dir.file("c.pcd", "x"), dir.path("b1.png")};
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("takes depth .png files only"), std::string::npos);
  o.inputs = {dir.path("a1.png"), dir.path("b1.png")};
  o.background = {dir.path("a_bg.png")};
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("1 background frames do not make whole sets"), std::string::npos);
  o.background.clear();
  o.trajectory = dir.file("t.log", "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("a trajectory gives one camera's poses"), std::string::npos);
  o.trajectory.clear();
  o.cameras = 0;
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("cameras must be 1..16"), std::string::npos);
}

TEST(Recorded, PerceiveBadInput) {
  test::TempDir dir;
  const auto fg = synthetic_depth(true);
  report::write_png_gray16(dir.path("f.png"), 320, 240, fg.data());
  recorded::PerceiveOptions o;
  o.out_dir = dir.path("out");
  o.inputs = {dir.path("f.png")};
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("no camera intrinsics: give --intrinsics"), std::string::npos);
  o.intrinsics = dir.file("k.json", R"({"width": 640, "height": 480, "fx": 1, "fy": 1, "cx": 0, "cy": 0})");
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("the image is 320 x 240 but its intrinsics"), std::string::npos);
  o.intrinsics = dir.file("k2.json", kInfo320);
  o.trajectory = dir.file("t.log", "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  o.inputs = {dir.path("f.png"), dir.path("f.png")};
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("has 1 poses, too few for depth frame 2"), std::string::npos);
  o.trajectory.clear();
  std::vector<std::uint16_t> small(160 * 120, 1000);
  report::write_png_gray16(dir.path("s.png"), 160, 120, small.data());
  o.intrinsics.clear();
  dir.file("f.json", kInfo320);
  dir.file("s.json", R"({"width": 160, "height": 120, "fx": 150, "fy": 150, "cx": 80, "cy": 60})");
  o.inputs = {dir.path("f.png"), dir.path("s.png")};
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("but the frames before it (and the background) are 320 x 240"),
            std::string::npos);
  o.inputs = {dir.file("x.jpg", "x")};
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("unknown input type '.jpg'"), std::string::npos);
  o.inputs = {dir.path("missing.png")};
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("cannot open"), std::string::npos);
  o.inputs.clear();
  EXPECT_NE(error_of([&] { recorded::perceive(o, nullptr); }).find("no input files"), std::string::npos);
  EXPECT_NE(error_of([&] { perception::PerceptionParams p; perception::set_param(p, "tolerence", 1); }).find("unknown parameter 'tolerence'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { perception::PerceptionParams p; perception::set_param(p, "min_points", 2.5); }).find("whole number"),
            std::string::npos);
}

// Open3D's RGB-D frames (Redwood living room, 640 x 480, millimetres) with their trajectory: the
// world-frame clouds of consecutive frames lie on one another, so intrinsics, depth scale and
// pose convention are read right.
TEST(RecordedShared, Open3dFramesAlignInTheWorld) {
  TG_REQUIRE_SHARED(data, "open3d-rgbd");
  const auto info = recorded::read_camera_info(data + "/camera_primesense.json");
  const auto poses = recorded::read_trajectory_log(data + "/RGBD/trajectory.log");
  ASSERT_GE(poses.size(), 5u);
  perception::PerceptionParams p;
  p.voxel = 0.03;
  auto cloud = [&](int k, const Pose& X) {
    auto f = recorded::read_depth_frame(data + "/RGBD/depth/0000" + std::to_string(k) + ".png", info);
    EXPECT_GT(f.valid, 200000);
    f.camera.X_WC = X;
    perception::Perception perc(p);
    perc.begin_background(1);
    perc.no_background(0, f.camera.width, f.camera.height);
    const perception::DepthView v = f.view();
    perc.update(std::span<const perception::DepthView>(&v, 1), {});
    EXPECT_GE(perc.clusters().cluster_count(), 1);
    return perc.cloud();
  };
  const std::vector<Vec3> a = cloud(0, poses[0]), b = cloud(4, poses[4]), wrong = cloud(4, poses[0]);
  auto median_gap = [&](const std::vector<Vec3>& q) {
    std::vector<double> d;
    for (std::size_t i = 0; i < q.size(); i += 7) {
      double best = 1e9;
      for (const Vec3& r : a) best = std::min(best, (q[i] - r).squaredNorm());
      d.push_back(std::sqrt(best));
    }
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    return d[d.size() / 2];
  };
  const double with_pose = median_gap(b), without = median_gap(wrong);
  EXPECT_LT(with_pose, 0.015) << "frames 0 and 4 should overlap in the world frame";
  EXPECT_GT(without, 1.5 * with_pose) << "frame 4 under frame 0's pose should not fit as well";
  // The chain as `twinguard perceive` runs it, through to files.
  test::TempDir dir;
  recorded::PerceiveOptions o;
  o.inputs = {data + "/RGBD/depth/00000.png", data + "/RGBD/depth/00001.png"};
  o.intrinsics = data + "/camera_primesense.json";
  o.trajectory = data + "/RGBD/trajectory.log";
  o.params.voxel = 0.03;
  o.params.cluster.tolerance = 0.04;
  o.out_dir = dir.path("out");
  const auto r = recorded::perceive(o, nullptr);
  ASSERT_EQ(r.frames.size(), 2u);
  EXPECT_GE(r.frames[0].cluster_sizes.size(), 3u) << "walls, sofa, floor are apart at 4 cm";
  EXPECT_TRUE(fs::exists(dir.path("out/00001_overlay.png")));
}

TEST(RecordedShared, BunnyCloud) {
  TG_REQUIRE_SHARED(data, "pcl-bun0/bun0.pcd");
  const auto c = recorded::read_pcd(data);
  ASSERT_EQ(c.points.size(), 397u);
  EXPECT_EQ(c.dropped, 0);
  Vec3 lo = c.points[0], hi = c.points[0];
  for (const Vec3& q : c.points) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  EXPECT_NEAR((hi - lo).maxCoeff(), 0.155, 0.02);  // the bunny is about 15 cm across
  perception::PerceptionParams p;
  p.voxel = 0;
  p.cluster = {0.02, 20, 1000000};
  perception::Perception perc(p);
  perc.update_points(c.points, {});
  ASSERT_EQ(perc.clusters().cluster_count(), 1);
  ASSERT_EQ(perc.obstacles().size(), 1u);
  // Every point of the bunny is inside its volume.
  for (const Vec3& q : c.points) {
    geometry::DistanceInput in;
    in.a = std::span<const Vec3>(&q, 1);
    in.b = perc.obstacles()[0].points;
    in.radius_b = perc.obstacles()[0].radius;
    EXPECT_LE(geometry::distance(in).distance, 1e-9);
  }
}

}  // namespace
}  // namespace tg
