// Recorded clouds as PCL users expect them: the PCD VIEWPOINT taken as the sensor's pose, depth
// limits along the sensor's z, a crop box in the cloud's or the world's frame, planes removed
// with PCL's SACSegmentation, cluster labels by size, honest counts and stage timings, a top view
// from above, and every option that does not apply refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/json.h"
#include "recorded/perceive.h"
#include "recorded/recorded.h"
#include "recorded_support.h"
#include "report/png.h"
#include "test_support.h"

namespace tg {
namespace {

using test::cube;
using test::error_of;
using test::floor_and_boxes;
using test::joined;
using test::pcd_text;

std::string viewpoint_of(const Pose& X_WS) {
  const Eigen::Quaterniond q(X_WS.linear());
  std::ostringstream s;
  s.precision(12);
  s << X_WS.translation().x() << ' ' << X_WS.translation().y() << ' ' << X_WS.translation().z() << ' ' << q.w() << ' ' << q.x()
    << ' ' << q.y() << ' ' << q.z();
  return s.str();
}

recorded::PerceiveOptions options(const std::string& input, const std::string& out) {
  recorded::PerceiveOptions o;
  o.inputs = {input};
  o.out_dir = out;
  o.independent = true;
  return o;
}

Vec3 centroid_of_label(const std::string& volumes_json, int label) {
  const JsonValue doc = read_json_file(volumes_json);
  for (const JsonValue& c : doc.find("clusters")->array())
    if (c.find("label")->number() == label) {
      const auto& a = c.find("centroid")->array();
      return {a[0].number(), a[1].number(), a[2].number()};
    }
  ADD_FAILURE() << "no cluster " << label << " in " << volumes_json;
  return Vec3::Constant(NAN);
}

// The camera at the world's (1, 2, 3) turned 90 degrees about z: its x axis is the world's y.
TEST(RecordedCloud, ViewpointIsTheSensorPose) {
  test::TempDir dir;
  const double h = std::sqrt(0.5);
  std::ostringstream vp;
  vp.precision(17);
  vp << "1 2 3 " << h << " 0 0 " << h;
  const std::string file = dir.file("v.pcd", pcd_text(cube(Vec3(1, 0, 0), 0.1), vp.str()));
  const recorded::Cloud c = recorded::read_pcd(file);
  EXPECT_TRUE(c.has_viewpoint);
  EXPECT_TRUE((c.X_WS * Vec3(1, 0, 0)).isApprox(Vec3(1, 3, 3), 1e-6)) << (c.X_WS * Vec3(1, 0, 0)).transpose();
  EXPECT_TRUE(c.points[0].isApprox(Vec3(0.9, -0.1, -0.1), 1e-6)) << "read_pcd gives the points as stored";
  EXPECT_FALSE(recorded::read_pcd(dir.file("i.pcd", pcd_text(cube(Vec3(1, 0, 0), 0.1)))).has_viewpoint);
  // The chain works in the world: the cluster is at (1, 3, 3), and so are its written points.
  const auto r = recorded::perceive(options(file, dir.path("out")), nullptr);
  ASSERT_EQ(r.frames[0].cluster_sizes.size(), 1u);
  EXPECT_LT((centroid_of_label(dir.path("out/v_volumes.json"), 1) - Vec3(1, 3, 3)).norm(), 0.01);
  const recorded::Cloud back = recorded::read_pcd(dir.path("out/v_clusters.pcd"));
  EXPECT_FALSE(back.has_viewpoint);
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : back.points) mean += p / static_cast<double>(back.points.size());
  EXPECT_LT((mean - Vec3(1, 3, 3)).norm(), 0.01);
  // A VIEWPOINT that is no pose is an error at its line.
  const std::string head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n";
  const std::pair<std::string, std::string> bad[] = {
      {"VIEWPOINT 1 2 3 1 0 0\n", "a.pcd:8: VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz), got 6"},
      {"VIEWPOINT 1 2 3 2 0 0 0\n", "a.pcd:8: VIEWPOINT's quaternion qw qx qy qz has length 2.000000, not 1"},
      {"VIEWPOINT 0 0 0 0 0 0 0\n", "VIEWPOINT's quaternion qw qx qy qz has length 0.000000, not 1"},
      {"VIEWPOINT 1 2 nan 1 0 0 0\n", "a.pcd:8: VIEWPOINT entry 3 must be a finite number, got 'nan'"},
      {"VIEWPOINT 1 2 3x 1 0 0 0\n", "VIEWPOINT entry 3 must be a finite number, got '3x'"},
      {"VIEWPOINT 0 0 0 1 0 0 0\nVIEWPOINT 1 0 0 1 0 0 0\n", "a.pcd:9: a second VIEWPOINT line"},
  };
  for (const auto& entry : bad) {
    const std::string& viewpoint = entry.first;  // Clang 14 cannot capture a structured binding
    const std::string e = error_of([&] { recorded::read_pcd(dir.file("a.pcd", head + viewpoint + "POINTS 1\nDATA ascii\n1 2 3\n")); });
    EXPECT_NE(e.find(entry.second), std::string::npos) << e;
  }
}

// Two cubes 2 and 4 m in front of a sensor standing 10 m along the world's x.
TEST(RecordedCloud, CropInTheCloudOrTheWorldFrame) {
  test::TempDir dir;
  const auto near = cube(Vec3(0, 0, 2), 0.1), far = cube(Vec3(0, 0, 4), 0.1);
  const std::string file = dir.file("c.pcd", pcd_text(joined({near, far}), "10 0 0 1 0 0 0"));
  auto run = [&](const recorded::CropBox& box, std::optional<recorded::Frame> frame, const std::string& out) {
    auto o = options(file, dir.path(out));
    o.crop = box;
    o.crop_frame = frame;
    return recorded::perceive(o, nullptr).frames[0];
  };
  const recorded::CropBox cloud_box{Vec3(-1, -1, 1), Vec3(1, 1, 3)};
  // The cloud frame by default: the near cube only, in the world at x = 10.
  auto f = run(cloud_box, std::nullopt, "a");
  ASSERT_EQ(f.cluster_sizes.size(), 1u);
  EXPECT_EQ(f.outside_crop, static_cast<long long>(far.size()));
  EXPECT_EQ(f.points_read, static_cast<long long>(near.size() + far.size()));
  EXPECT_LT((centroid_of_label(dir.path("a/c_volumes.json"), 1) - Vec3(10, 0, 2)).norm(), 0.01);
  // The same box in the world frame holds nothing; one around the far cube's world place holds it.
  f = run(cloud_box, recorded::Frame::World, "b");
  EXPECT_TRUE(f.cluster_sizes.empty());
  EXPECT_EQ(f.outside_crop, f.points_read);
  f = run({Vec3(9, -1, 3), Vec3(11, 1, 5)}, recorded::Frame::World, "c");
  ASSERT_EQ(f.cluster_sizes.size(), 1u);
  EXPECT_LT((centroid_of_label(dir.path("c/c_volumes.json"), 1) - Vec3(10, 0, 4)).norm(), 0.01);
  // Depth frames: the board 2 m and the wall 3 m in front of a camera 5 m along the world's x.
  const auto depth = test::synthetic_depth(true);
  report::write_png_gray16(dir.path("d.png"), 320, 240, depth.data());
  dir.file("d.json", R"({"width": 320, "height": 240, "fx": 300, "fy": 300, "cx": 159.5, "cy": 119.5,
    "camera_to_world": [[1,0,0,5],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})");
  const recorded::CropBox board_in_camera{Vec3(-2, -2, 0), Vec3(2, 2, 2.5)}, board_in_world{Vec3(4.5, -1, 0), Vec3(5.5, 1, 2.5)};
  auto run_depth = [&](const recorded::CropBox& box, std::optional<recorded::Frame> frame, const std::string& out) {
    auto o = options(dir.path("d.png"), dir.path(out));
    o.crop = box;
    o.crop_frame = frame;
    return recorded::perceive(o, nullptr).frames[0];
  };
  EXPECT_EQ(recorded::perceive(options(dir.path("d.png"), dir.path("d0")), nullptr).frames[0].cluster_sizes.size(), 2u);
  f = run_depth(board_in_camera, std::nullopt, "d1");
  ASSERT_EQ(f.cluster_sizes.size(), 1u) << "the board alone";
  EXPECT_GT(f.outside_crop, 50000);
  EXPECT_LT((centroid_of_label(dir.path("d1/d_volumes.json"), 1) - Vec3(5, 0, 2)).norm(), 0.02);
  EXPECT_EQ(run_depth(board_in_world, recorded::Frame::World, "d2").cluster_sizes.size(), 1u);
  EXPECT_TRUE(run_depth(board_in_world, recorded::Frame::Cloud, "d3").cluster_sizes.empty());
  EXPECT_TRUE(run_depth(board_in_camera, recorded::Frame::World, "d4").cluster_sizes.empty());
}

// min_depth and max_depth, when given, along z of the sensor's frame (whatever its VIEWPOINT).
TEST(RecordedCloud, DepthLimitsApplyToCloudsWhenGiven) {
  test::TempDir dir;
  const auto a = cube(Vec3(0, 0, 0.1), 0.06), b = cube(Vec3(0, 0, 2), 0.06), c = cube(Vec3(0, 0, 7), 0.06);
  for (const std::string viewpoint : {"0 0 0 1 0 0 0", "3 0 -50 0.5 0.5 0.5 0.5"}) {
    const std::string file = dir.file("z.pcd", pcd_text(joined({a, b, c}), viewpoint));
    auto o = options(file, dir.path("o"));
    o.params.voxel = 0;
    // Not given: the depth camera's defaults (0.3 to 6 m) do not cut a cloud.
    EXPECT_EQ(recorded::perceive(o, nullptr).frames[0].cluster_sizes.size(), 3u) << viewpoint;
    o.params.max_depth = 5;
    o.max_depth_given = true;
    auto f = recorded::perceive(o, nullptr).frames[0];
    EXPECT_EQ(f.cluster_sizes.size(), 2u) << viewpoint;
    EXPECT_EQ(f.outside_depth, static_cast<long long>(c.size()));
    o.params.min_depth = 1;
    o.min_depth_given = true;
    f = recorded::perceive(o, nullptr).frames[0];
    ASSERT_EQ(f.cluster_sizes.size(), 1u) << viewpoint;
    EXPECT_EQ(f.outside_depth, static_cast<long long>(a.size() + c.size()));
    EXPECT_EQ(f.cluster_sizes[0], static_cast<int>(b.size()));
  }
}

TEST(RecordedCloud, PlaneRemovalLeavesTheBoxesLabelledLargestFirst) {
  test::TempDir dir;
  std::size_t small_box = 0, large_box = 0;
  const std::vector<Vec3> pts = floor_and_boxes(&small_box, &large_box);
  recorded::write_labelled_cloud(dir.path("room.pcd"), pts, std::vector<int>(pts.size(), 0));
  // With the floor, one cluster: the boxes stand on it.
  EXPECT_EQ(recorded::perceive(options(dir.path("room.pcd"), dir.path("a")), nullptr).frames[0].cluster_sizes.size(), 1u);
  auto o = options(dir.path("room.pcd"), dir.path("b"));
  o.plane_tolerance = 0.02;
  const auto r = recorded::perceive(o, nullptr);
  const recorded::FrameResult& f = r.frames[0];
  ASSERT_EQ(f.planes.size(), 1u);
  EXPECT_TRUE(f.planes[0].coefficients.isApprox(Eigen::Vector4d(0, 0, 1, 1), 1e-3)) << f.planes[0].coefficients.transpose();
  EXPECT_GT(f.planes[0].points, f.voxels / 3);
  EXPECT_EQ(f.clustered, f.voxels - f.planes[0].points);
  ASSERT_EQ(f.cluster_sizes.size(), 2u);
  EXPECT_GT(f.cluster_sizes[0], f.cluster_sizes[1]) << "labels by size, largest first";
  // Label 1 is the large box (the chain found the small one first), in every output.
  EXPECT_LT((centroid_of_label(dir.path("b/room_volumes.json"), 1) - Vec3(0.6, 0, -0.6)).norm(), 0.05);
  EXPECT_LT((centroid_of_label(dir.path("b/room_volumes.json"), 2) - Vec3(-0.65, 0.45, -0.8)).norm(), 0.05);
  const JsonValue vol = read_json_file(dir.path("b/room_volumes.json"));
  for (const JsonValue& v : vol.find("volumes")->array()) {
    const double x = v.find("points")->array()[0].array()[0].number();
    EXPECT_EQ(v.find("cluster_label")->number(), x > 0 ? 1.0 : 2.0);
  }
  const JsonValue plane = vol.find("planes")->array()[0];
  EXPECT_EQ(plane.find("points")->number(), static_cast<double>(f.planes[0].points));
  EXPECT_NEAR(plane.find("coefficients")->array()[3].number(), 1.0, 1e-3);
  EXPECT_EQ(recorded::read_pcd(dir.path("b/room_clusters.pcd")).points.size(),
            static_cast<std::size_t>(f.cluster_sizes[0] + f.cluster_sizes[1]));
  const JsonValue sum = read_json_file(dir.path("b/perceive.json"));
  const JsonValue& frame = sum.find("frames")->array()[0];
  EXPECT_EQ(frame.find("points_read")->number(), static_cast<double>(pts.size()));
  EXPECT_EQ(frame.find("voxels")->number(), static_cast<double>(f.voxels));
  EXPECT_EQ(frame.find("cluster_sizes")->array()[0].number(), f.cluster_sizes[0]);
  EXPECT_NE(sum.find("timings")->find("plane"), nullptr);
  // More planes asked for, but none of 5000 points is left: the boxes stay whole.
  o.planes = 3;
  o.plane_min_points = 5000;
  o.out_dir = dir.path("c");
  const recorded::FrameResult g = recorded::perceive(o, nullptr).frames[0];
  EXPECT_EQ(g.planes.size(), 1u);
  EXPECT_GT(g.smaller_plane, 0);
  EXPECT_LT(g.smaller_plane, 5000);
  EXPECT_EQ(g.cluster_sizes, f.cluster_sizes);
  // A floor smaller than plane_min_points stays too.
  o.plane_min_points = 100000;
  EXPECT_TRUE(recorded::perceive(o, nullptr).frames[0].planes.empty());
  // Depth frames: the wall behind the board is the plane.
  const auto depth = test::synthetic_depth(true);
  report::write_png_gray16(dir.path("d.png"), 320, 240, depth.data());
  dir.file("d.json", test::kInfo320);
  auto d = options(dir.path("d.png"), dir.path("d"));
  d.plane_tolerance = 0.02;
  const recorded::FrameResult w = recorded::perceive(d, nullptr).frames[0];
  ASSERT_EQ(w.planes.size(), 1u);
  EXPECT_TRUE(w.planes[0].coefficients.isApprox(Eigen::Vector4d(0, 0, -1, 3), 1e-3)) << w.planes[0].coefficients.transpose();
  EXPECT_EQ(w.cluster_sizes.size(), 1u) << "the board alone";
}

// The mean pixel of a label's colour in an overlay.
Eigen::Vector2d where_label(const report::RgbImage& img, int label) {
  unsigned char rgb[3];
  recorded::label_colour(label, rgb);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const std::uint8_t* p = &img.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(x)) * 3];
      if (p[0] == rgb[0] && p[1] == rgb[1] && p[2] == rgb[2]) {
        sum += Eigen::Vector2d(x, y);
        ++n;
      }
    }
  EXPECT_GT(n, 20) << "label " << label;
  return sum / std::max(n, 1);
}

TEST(RecordedCloud, TopViewLooksFromAbove) {
  test::TempDir dir;
  // A camera-frame cloud (x right, y down, z forward): the large cube far on the left, the small
  // one near on the right. From above, far is up the image.
  const std::vector<Vec3> cam = joined({cube(Vec3(-1, 0, 3), 0.15), cube(Vec3(1, 0, 1), 0.1)});
  recorded::write_labelled_cloud(dir.path("cam.pcd"), cam, std::vector<int>(cam.size(), 0));
  recorded::perceive(options(dir.path("cam.pcd"), dir.path("a")), nullptr);
  auto img = report::read_png_rgb(dir.path("a/cam_overlay.png"));
  Eigen::Vector2d large = where_label(img, 1), small = where_label(img, 2);
  EXPECT_LT(large.x(), small.x() - 200);
  EXPECT_LT(large.y(), small.y() - 200) << "the far cube is up the image (the camera view flipped would put both on one row)";
  // A camera 1 m above the floor looking along the world's x (z up): camera x is world -y,
  // camera y world -z, camera z world x. Large cube at world (3, 1, 1), small at (1, -1, 1).
  Pose X_WS = Pose::Identity();
  X_WS.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  X_WS.translation() = Vec3(0, 0, 1);
  std::vector<Vec3> pts = joined({cube(Vec3(3, 1, 1), 0.15), cube(Vec3(1, -1, 1), 0.1)});
  for (Vec3& p : pts) p = X_WS.inverse() * p;
  const std::string file = dir.file("world.pcd", pcd_text(pts, viewpoint_of(X_WS)));
  recorded::perceive(options(file, dir.path("b")), nullptr);  // a VIEWPOINT: the world's top view
  img = report::read_png_rgb(dir.path("b/world_overlay.png"));
  large = where_label(img, 1);
  small = where_label(img, 2);
  EXPECT_GT(large.x(), small.x() + 200) << "world x to the right";
  EXPECT_LT(large.y(), small.y() - 200) << "world y up the image";
  auto o = options(file, dir.path("c"));
  o.top_view = recorded::Frame::Cloud;
  recorded::perceive(o, nullptr);
  img = report::read_png_rgb(dir.path("c/world_overlay.png"));
  large = where_label(img, 1);
  small = where_label(img, 2);
  EXPECT_LT(large.x(), small.x() - 200) << "camera x (world -y) to the right";
  EXPECT_LT(large.y(), small.y() - 200) << "camera z (world x) up the image";
}

// The stages reported are those that ran; the log says points read and voxels.
TEST(RecordedCloud, CountsAndStagesAreThoseOfTheInput) {
  test::TempDir dir;
  auto names = [](const recorded::PerceiveResult& r) {
    std::string out;
    for (const auto& s : r.stages) out += (out.empty() ? "" : " ") + s.name;
    return out;
  };
  std::vector<Vec3> pts = cube(Vec3(0, 0, 2), 0.1);
  const std::size_t n = pts.size();
  pts.emplace_back(0, 0, 9);
  std::string text = pcd_text(pts);
  text.replace(text.rfind("0 0 9"), 5, "nan nan nan");
  const std::string file = dir.file("p.pcd", text);
  std::ostringstream log;
  auto r = recorded::perceive(options(file, dir.path("a")), &log);
  EXPECT_EQ(names(r), "cloud clustering volumes other total");
  // The stages listed add up to the total: none of the frame's time is left out.
  double listed = 0.0;
  for (const auto& s : r.stages)
    if (s.name != "total") listed += s.stats.total_s;
  EXPECT_NEAR(listed, r.stages.back().stats.total_s, 1e-9);
  EXPECT_EQ(r.frames[0].points_read, static_cast<long long>(n + 1));
  EXPECT_EQ(r.frames[0].non_finite, 1);
  EXPECT_NE(log.str().find("p.pcd: " + std::to_string(n + 1) + " points read, " + std::to_string(r.frames[0].voxels) +
                           " voxels (left out: 1 non-finite), 1 clusters, 1 volumes"),
            std::string::npos)
      << log.str();
  EXPECT_LT(r.frames[0].voxels, static_cast<long long>(n)) << "2 cm voxels of a 2 cm grid merge points";
  auto o = options(file, dir.path("b"));
  o.max_depth_given = true;
  o.crop = recorded::CropBox{Vec3(-1, -1, -1), Vec3(1, 1, 2)};
  o.plane_tolerance = 0.01;
  o.params.voxel = 0;
  log.str("");
  r = recorded::perceive(o, &log);
  EXPECT_EQ(names(r), "depth_range cloud crop plane clustering volumes other total");
  EXPECT_NE(log.str().find(" points read, " + std::to_string(r.frames[0].voxels) + " points kept (left out: 1 non-finite, "),
            std::string::npos)
      << log.str();
  EXPECT_NE(log.str().find("outside the crop box), no plane of 1000 points or more (the largest: "), std::string::npos) << log.str();
  const JsonValue timings = *read_json_file(dir.path("b/perceive.json")).find("timings");
  EXPECT_EQ(timings.find("self_filter"), nullptr);
  EXPECT_EQ(timings.find("background"), nullptr);
  EXPECT_EQ(timings.find("crop")->find("count")->number(), 1.0);
  // The stages' totals add up to total's (to rounding in the last digits of the sum).
  double sum = 0.0;
  for (const char* stage : {"depth_range", "cloud", "crop", "plane", "clustering", "volumes", "other"})
    sum += timings.find(stage)->find("total_ms")->number();
  EXPECT_NEAR(sum, timings.find("total")->find("total_ms")->number(), 1e-9 * (1.0 + sum));
  // Depth frames: a background stage only with background frames.
  const auto bg = test::synthetic_depth(false), fg = test::synthetic_depth(true);
  report::write_png_gray16(dir.path("bg.png"), 320, 240, bg.data());
  report::write_png_gray16(dir.path("f.png"), 320, 240, fg.data());
  dir.file("bg.json", test::kInfo320);
  dir.file("f.json", test::kInfo320);
  auto d = options(dir.path("f.png"), dir.path("c"));
  EXPECT_EQ(names(recorded::perceive(d, nullptr)), "depth_range cloud clustering volumes other total");
  d.background = {dir.path("bg.png")};
  EXPECT_EQ(names(recorded::perceive(d, nullptr)), "background cloud clustering volumes other total");
}

TEST(RecordedCloud, OptionsThatDoNotApplyAreRefused) {
  auto message = [](const recorded::PerceiveOptions& o, recorded::Spelling s = recorded::Spelling::Lua) {
    return error_of([&] { recorded::validate(o, s); });
  };
  recorded::PerceiveOptions o;
  o.inputs = {"a.pcd", "b.pcd"};
  o.out_dir = "out";
  EXPECT_EQ(message(o), "");
  o.background = {"bg.png"};
  EXPECT_EQ(message(o), "perceive: background applies to depth .png frames, and every input is a .pcd cloud (a cloud has no "
                        "background subtraction: crop and remove_plane take the room out of it)");
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine).rfind("perceive: --background applies to depth .png frames, and every", 0), 0u);
  o.background.clear();
  o.intrinsics = "k.json";
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine), "perceive: --intrinsics applies to depth .png frames, and every input is a .pcd cloud");
  o.intrinsics.clear();
  o.depth_scale = 5000;
  EXPECT_EQ(message(o), "perceive: depth_scale applies to depth .png frames, and every input is a .pcd cloud");
  o.depth_scale.reset();
  o.trajectory = "t.log";
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine),
            "perceive: --trajectory applies to depth .png frames, and every input is a .pcd cloud (a cloud's pose is its VIEWPOINT)");
  o.trajectory.clear();
  o.cameras = 2;
  EXPECT_EQ(message(o), "a.pcd: a frame set of 2 cameras takes depth .png files only");
  o.cameras = 1;
  o.crop_frame = recorded::Frame::World;
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine), "perceive: --crop-frame needs --crop (the box it is the frame of)");
  o.crop = recorded::CropBox{Vec3(0, 0, 3), Vec3(1, 1, 1)};
  EXPECT_EQ(message(o), "perceive: crop: z min 3 must be below z max 1");
  o.crop = recorded::CropBox{Vec3(0, NAN, 0), Vec3(1, 1, 1)};
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine), "perceive: --crop: the box's bounds must be finite numbers (metres), got y nan to 1");
  o.crop = recorded::CropBox{Vec3(0, 0, 0), Vec3(1, 1, 1)};
  EXPECT_EQ(message(o), "");
  o.planes = 2;
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine), "perceive: --planes needs --remove-plane TOL");
  o.planes.reset();
  o.plane_min_points = 50;
  EXPECT_EQ(message(o), "perceive: plane_min_points needs remove_plane TOL");
  o.plane_tolerance = 0.0;
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine),
            "perceive: --remove-plane is the planes' inlier distance, in (0, 1] m (e.g. 0.02), got 0");
  o.plane_tolerance = 0.02;
  o.plane_min_points = 2;
  EXPECT_EQ(message(o), "perceive: plane_min_points must be a whole number >= 3, got 2");
  o.plane_min_points = 3;
  o.planes = 21;
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine), "perceive: --planes must be 1..20, got 21");
  o.planes = 20;
  o.top_view = recorded::Frame::Cloud;
  EXPECT_EQ(message(o), "");
  // Depth frames alone: no top view; a crop box in the cloud frame is one camera's.
  o.inputs = {"a.png", "b.png"};
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine),
            "perceive: --top-view applies to .pcd clouds (a depth frame's overlay is its camera's image)");
  o.top_view.reset();
  o.cameras = 2;
  o.crop_frame.reset();
  EXPECT_EQ(message(o, recorded::Spelling::CommandLine),
            "perceive: a crop box in the cloud frame needs one camera (each of a frame set of 2 has its own frame): give "
            "--crop-frame world");
  o.crop_frame = recorded::Frame::World;
  EXPECT_EQ(message(o), "");
  EXPECT_EQ(error_of([] { recorded::parse_frame("sky", "--top-view"); }), "--top-view must be cloud or world, got 'sky'");
}

// A real room: the largest plane of Open3D's living room (frame 0, camera frame) is the floor,
// under the camera; PCL's bunny has no plane of 1000 points to lose.
TEST(RecordedCloudShared, RoomFloorAndBunny) {
  TG_REQUIRE_SHARED(data, "open3d-rgbd");
  test::TempDir dir;
  auto o = options(data + "/RGBD/depth/00000.png", dir.path("room"));
  o.intrinsics = data + "/camera_primesense.json";
  o.params.cluster.tolerance = 0.04;
  o.plane_tolerance = 0.02;
  const recorded::FrameResult f = recorded::perceive(o, nullptr).frames[0];
  ASSERT_EQ(f.planes.size(), 1u);
  const Eigen::Vector4d& p = f.planes[0].coefficients;
  EXPECT_LT(p[1], -0.95) << "a normal up the camera's -y: the floor, " << p.transpose();
  EXPECT_GT(p[3], 0.2);
  EXPECT_GT(f.planes[0].points, f.voxels / 5);
  EXPECT_EQ(f.clustered, f.voxels - f.planes[0].points);
  const std::string bunny = test::shared_data("pcl-bun0/bun0.pcd");
  if (bunny.empty()) GTEST_SKIP() << "reference data ../shared/data/pcl-bun0 is absent";
  auto b = options(bunny, dir.path("bunny"));
  b.params.voxel = 0;
  b.params.cluster.tolerance = 0.02;
  b.plane_tolerance = 0.005;
  const recorded::FrameResult g = recorded::perceive(b, nullptr).frames[0];
  EXPECT_TRUE(g.planes.empty());
  EXPECT_LT(g.smaller_plane, 397);
  EXPECT_EQ(g.cluster_sizes, std::vector<int>{397});
}

}  // namespace
}  // namespace tg
