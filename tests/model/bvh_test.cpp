#include "model/bvh.h"

#include <gtest/gtest.h>

#include "test_support.h"

namespace tg {
namespace {

// Root with a translation channel and a Z rotation, one child rotated about X, an end site.
const char* kClip = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 4 Xposition Yposition Zposition Zrotation
  JOINT Knee
  {
    OFFSET 0 -1 0
    CHANNELS 1 Xrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 2 0  0  0
1 2 0 90 90
)";

TEST(Bvh, ParsesHierarchyAndFrames) {
  const model::BvhClip c = model::parse_bvh(kClip, "clip.bvh");
  ASSERT_EQ(c.joints.size(), 3u);
  EXPECT_EQ(c.joints[2].name, "Knee_end");
  EXPECT_EQ(c.joints[2].parent, 1);
  EXPECT_EQ(c.channel_count, 5);
  EXPECT_EQ(c.frame_count, 2);
  EXPECT_DOUBLE_EQ(c.duration(), 0.5);
  EXPECT_EQ(c.find("Knee"), 1);
  EXPECT_EQ(c.find("Elbow"), -1);
}

TEST(Bvh, ForwardKinematicsFollowsTheChannelOrder) {
  const model::BvhClip c = model::parse_bvh(kClip, "clip.bvh");
  std::vector<Vec3> p(c.joints.size());
  std::vector<Pose> scratch(c.joints.size());
  model::bvh_positions(c, 0.0, p, scratch);
  EXPECT_TRUE(p[1].isApprox(Vec3(0, 1, 0)));
  EXPECT_TRUE(p[2].isApprox(Vec3(0, 0, 0)));
  // Frame 2: the root at x = 1 turned 90 deg about z; the knee bent 90 deg about its x.
  model::bvh_positions(c, 0.5, p, scratch);
  EXPECT_NEAR((p[0] - Vec3(1, 2, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((p[1] - Vec3(2, 2, 0)).norm(), 0, 1e-12);  // Rz(90) (0,-1,0) = (1,0,0)
  // Rz(90) Rx(90) (0,-1,0) = Rz(90) (0,0,-1) = (0,0,-1)
  EXPECT_NEAR((p[2] - Vec3(2, 2, -1)).norm(), 0, 1e-12);
  // Half way: rotations by slerp keep the segment lengths.
  model::bvh_positions(c, 0.25, p, scratch);
  EXPECT_NEAR((p[1] - p[0]).norm(), 1.0, 1e-12);
  EXPECT_NEAR((p[2] - p[1]).norm(), 1.0, 1e-12);
  EXPECT_NEAR(p[0].x(), 0.5, 1e-12);
  // Times outside the clip hold its first and last frames.
  model::bvh_positions(c, 9.0, p, scratch);
  EXPECT_NEAR((p[2] - Vec3(2, 2, -1)).norm(), 0, 1e-12);
}

TEST(Bvh, MalformedInputIsAClearError) {
  auto err = [](std::string text) { return test::error_of([&] { model::parse_bvh(text, "bad.bvh"); }); };
  const std::string ok = kClip;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = ok;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  EXPECT_EQ(err(""), "bad.bvh:1: empty file, expected HIERARCHY");
  EXPECT_NE(err(with("Zrotation", "Wrotation")).find("bad.bvh:5: unknown channel 'Wrotation'"), std::string::npos);
  EXPECT_NE(err(with("Frames: 2", "Frames: 3")).find("frame 3 of 3 has 0 of 5 values"), std::string::npos);
  EXPECT_NE(err(with("1 2 0 90 90", "1 2 0 90 90 7")).find("more values than 2 frames of 5 channels"), std::string::npos);
  EXPECT_NE(err(with("1 2 0 90 90", "1 2 nan 90 90")).find("not finite"), std::string::npos);
  EXPECT_NE(err(with("Frame Time: 0.5", "Frame Time: 0")).find("frame time must be > 0"), std::string::npos);
  EXPECT_NE(err(with("MOTION", "MOTON")).find("expected MOTION, found 'MOTON'"), std::string::npos);
  EXPECT_NE(err(with("OFFSET 0 -1 0\n    CHANNELS", "OFFSET 0 x 0\n    CHANNELS")).find("expected an OFFSET value, found 'x'"),
            std::string::npos);
  EXPECT_NE(err(ok.substr(0, ok.find("MOTION") - 3)).find("unexpected end of file"), std::string::npos);
  EXPECT_EQ(test::error_of([] { model::load_bvh("/nonexistent/walk.bvh"); }), "/nonexistent/walk.bvh: cannot open (missing file?)");
  // A frame count the file cannot hold is refused before anything is allocated for it.
  const std::string huge = err(with("Frames: 2", "Frames: 9000000"));
  EXPECT_NE(huge.find("the header declares 9000000 frames of"), std::string::npos) << huge;
  EXPECT_NE(huge.find("bytes after it can hold"), std::string::npos) << huge;
  EXPECT_NE(test::error_of([] { model::load_bvh("/dev/zero"); }).find("/dev/zero: not a regular file"), std::string::npos);
  EXPECT_NE(test::error_of([] { model::load_bvh("/tmp"); }).find("/tmp: not a regular file (a folder)"), std::string::npos);
}

TEST(Bvh, ReadsTheCmuWalk) {
  TG_REQUIRE_SHARED(path, "cmu-mocap-bvh/scaled_131_01.bvh");
  const model::BvhClip c = model::load_bvh(path);
  EXPECT_EQ(c.frame_count, 995);
  EXPECT_NEAR(c.frame_time, 0.008333, 1e-9);
  EXPECT_GE(c.find("LeftElbow"), 0);
  EXPECT_GE(c.find("Head_end"), 0);
  std::vector<Vec3> p(c.joints.size());
  std::vector<Pose> scratch(c.joints.size());
  model::bvh_positions(c, 0.0, p, scratch);
  // Metres, Y up: the head is above the hips, the ankles near the floor.
  const Vec3 hips = p[static_cast<std::size_t>(c.find("Hips"))], head = p[static_cast<std::size_t>(c.find("Head_end"))];
  const Vec3 ankle = p[static_cast<std::size_t>(c.find("LeftAnkle"))];
  EXPECT_GT(head.y(), hips.y() + 0.3);
  EXPECT_LT(ankle.y(), 0.2);
  EXPECT_GT(ankle.y(), 0.0);
}

}  // namespace
}  // namespace tg
