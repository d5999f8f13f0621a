// Self-filter accounting of the perception chain: points removed near a tracked person, a track
// that coasts while the robot's self-filter hides its cluster (and the time it stays hidden),
// and the tracks' speeds; on world points (update_points), no rendering. The Lua view of it
// renders (skips without EGL).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/cpu.h"
#include "geometry/distance.h"

#include "geometry/tracker.h"
#include "perception/pipeline.h"
#include "scene_support.h"

namespace tg::perception {
namespace {

// A fixed pattern of points filling a 0.3 x 0.3 x 0.6 m box (a person's torso), centred at c.
std::vector<Vec3> person_at(const Vec3& c) {
  std::vector<Vec3> pts;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 10; ++k) pts.push_back(c + Vec3(-0.15 + 0.06 * i, -0.15 + 0.06 * j, -0.3 + 0.0667 * k));
  return pts;
}

// A link lying along x at z = 1 m, radius 6 cm.
const geometry::Volume kLink = geometry::Volume::capsule(Vec3(0.0, 0.0, 1.0), Vec3(0.6, 0.0, 1.0), 0.06);

PerceptionParams params() {
  PerceptionParams p;
  p.voxel = 0.0;  // every point counted
  return p;
}

// The person stands beside the link, steps towards it at 1.2 m/s, then reaches behind it: its
// remaining points are inside the link's filter volume and the cluster vanishes.
struct Walk {
  Perception p{params()};
  std::vector<geometry::Volume> robot{kLink};
  void frame(const std::vector<Vec3>& pts) { p.update_points(pts, robot); }
  void approach() {
    for (int f = 0; f < 5; ++f) frame(person_at(Vec3(0.3, 0.5, 1.0)));
    for (int f = 1; f <= 5; ++f) frame(person_at(Vec3(0.3, 0.5 - 0.04 * f, 1.0)));  // to y = 0.3
  }
  // 40 points within the link's radius plus margin (a hand behind the arm): all removed.
  static std::vector<Vec3> hidden_hand() {
    std::vector<Vec3> pts;
    for (int i = 0; i < 40; ++i) pts.push_back(Vec3(0.2 + 0.005 * i, 0.02, 1.0 + 0.001 * (i % 5)));
    return pts;
  }
};

TEST(SelfFilter, SpeedsAreNaNForANewbornTrackThenTheSmoothedCentroidSpeed) {
  Walk w;
  w.frame(person_at(Vec3(0.3, 0.5, 1.0)));
  ASSERT_EQ(w.p.obstacle_speeds().size(), 1u);
  EXPECT_TRUE(std::isnan(w.p.obstacle_speeds()[0]));
  w.frame(person_at(Vec3(0.3, 0.5, 1.0)));
  EXPECT_NEAR(w.p.obstacle_speeds()[0], 0.0, 1e-9);
  // 4 cm per frame at 30 Hz: 1.2 m/s, approached with weight 0.5 per frame.
  double expected = 0.0;
  for (int f = 1; f <= 5; ++f) {
    w.frame(person_at(Vec3(0.3, 0.5 - 0.04 * f, 1.0)));
    expected = 0.5 * 1.2 + 0.5 * expected;
    ASSERT_EQ(w.p.obstacle_speeds().size(), 1u);
    EXPECT_NEAR(w.p.obstacle_speeds()[0], expected, 1e-6) << "frame " << f;
  }
  EXPECT_EQ(w.p.removed_near_person(), 0);
  EXPECT_FALSE(w.p.coasting());
}

TEST(SelfFilter, ATrackHiddenByTheLinkCoastsForMaxCoastFramesAndCountsItsTime) {
  Walk w;
  w.approach();
  ASSERT_EQ(w.p.tracks().size(), 1u);
  const int id = w.p.tracks()[0].id;
  const geometry::Volume last = w.p.tracks()[0].volume;
  const double speed = w.p.obstacle_speeds()[0];
  // The hand behind the link: every point removed, all of them near the tracked person.
  w.frame(Walk::hidden_hand());
  EXPECT_EQ(w.p.points_before_filter(), 40);
  EXPECT_TRUE(w.p.cloud().empty());
  EXPECT_EQ(w.p.removed_near_person(), 40);
  EXPECT_EQ(w.p.removed_near_person_total(), 40);
  const int max_coast = w.p.params().track.max_coast;
  ASSERT_EQ(max_coast, 30);
  for (int missed = 1; missed <= max_coast; ++missed) {
    if (missed > 1) w.frame({});
    ASSERT_EQ(w.p.tracks().size(), 1u) << "missed frame " << missed;
    const geometry::Track& t = w.p.tracks()[0];
    EXPECT_EQ(t.id, id);
    EXPECT_TRUE(t.coasting);
    EXPECT_EQ(t.volume.points, last.points) << "the same volume while coasting";
    EXPECT_TRUE(w.p.coasting());
    EXPECT_EQ(w.p.coasting_tracks(), 1);
    ASSERT_EQ(w.p.obstacles().size(), 1u) << "the controller still sees it";
    EXPECT_DOUBLE_EQ(w.p.obstacle_speeds()[0], speed) << "its speed held";
    EXPECT_NEAR(w.p.hidden_s(), missed / 30.0, 1e-9);
  }
  w.frame({});
  EXPECT_TRUE(w.p.tracks().empty()) << "retired after max_coast frames";
  EXPECT_FALSE(w.p.coasting());
  EXPECT_NEAR(w.p.hidden_s(), 1.0, 1e-9);
  EXPECT_EQ(w.p.removed_near_person(), 0);
}

// Without a link within reach the same disappearance retires the track after max_missed.
TEST(SelfFilter, AMissedTrackFarFromTheRobotRetiresAsBefore) {
  Walk w;
  w.robot = {geometry::Volume::capsule(Vec3(3.0, 0.0, 1.0), Vec3(3.6, 0.0, 1.0), 0.06)};
  w.approach();
  ASSERT_EQ(w.p.tracks().size(), 1u);
  for (int missed = 1; missed <= 3; ++missed) {
    w.frame({});
    ASSERT_EQ(w.p.tracks().size(), 1u);
    EXPECT_FALSE(w.p.tracks()[0].coasting);
  }
  w.frame({});
  EXPECT_TRUE(w.p.tracks().empty());
  EXPECT_EQ(w.p.hidden_s(), 0.0);
}

// The frame time comes from the views' stamps when they have them: frozen frames (the same
// stamp again) move no velocity; without stamps it is frame_period.
TEST(SelfFilter, FrameTimeFromStampsOrTheFramePeriod) {
  PerceptionParams pp = params();
  pp.cluster.min_points = 5;
  Perception p(pp);
  p.begin_background(1);
  const int W = 32, H = 24;
  std::vector<float> wall(static_cast<std::size_t>(W * H), 3.0f);
  DepthView v{{W, H, 30.0, 30.0, 15.5, 11.5, Pose::Identity()}, wall.data()};
  p.learn_background(0, v);
  std::vector<float> frame = wall;
  for (int r = 8; r < 16; ++r)
    for (int c = 8; c < 16; ++c) frame[static_cast<std::size_t>(r * W + c)] = 2.0f;
  v.depth = frame.data();
  std::vector<DepthView> views{v};
  p.update(views, {});
  EXPECT_NEAR(p.frame_dt(), 1.0 / 30.0, 1e-12) << "no stamps: frame_period";
  views[0].stamp = 1.0;
  p.update(views, {});
  EXPECT_NEAR(p.frame_dt(), 1.0 / 30.0, 1e-12) << "the first stamp has nothing before it";
  views[0].stamp = 1.1;
  p.update(views, {});
  EXPECT_NEAR(p.frame_dt(), 0.1, 1e-12);
  p.update(views, {});
  EXPECT_EQ(p.frame_dt(), 0.0) << "a frozen frame";
  ASSERT_EQ(p.obstacle_speeds().size(), 1u);
  EXPECT_NEAR(p.obstacle_speeds()[0], 0.0, 1e-9);
}

// The filter's answers are those of the plain tests, point by point: a point is the robot's when
// it is inside a link's bounding sphere (grown by the margin) and within the margin of the link
// (geometry::point_distance: closed forms for spheres and capsules, GJK otherwise); a removed
// point is near a person when it is inside the last tracks' sphere (grown by near_person) and
// GJK puts it within near_person. Random points, and points at and within 1e-15 .. 1e-6 m of every boundary.
bool inside_sphere(const Vec3& p, const geometry::Volume& v, double grow) {
  geometry::BoundingSphere s = geometry::bounding_sphere(v.points, v.radius);
  s.radius += grow;
  return (p - s.center).squaredNorm() <= s.radius * s.radius;
}

// `drop` capsules of the second arm left out (16 links fill four blocks of four exactly; 13
// leave padding lanes and a group block of fewer than four link blocks).
void check_plain_answers(int drop) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // 14 capsules along two chains, a sphere and a box (no closed form: GJK).
  std::vector<geometry::Volume> robot;
  for (int arm = 0; arm < 2; ++arm) {
    Vec3 a(0.0, arm ? 0.6 : -0.6, 0.8);
    for (int k = 0; k < 7; ++k) {
      const Vec3 b = a + 0.18 * Vec3(u(rng), u(rng), 0.8 + 0.2 * u(rng)).normalized();
      robot.push_back(geometry::Volume::capsule(a, b, 0.05 + 0.03 * std::abs(u(rng))));
      a = b;
    }
  }
  robot.erase(robot.end() - drop, robot.end());
  robot.push_back(geometry::Volume::sphere(Vec3(0.4, 0.0, 1.4), 0.1));
  robot.push_back(geometry::Volume::box(Pose(Eigen::Translation3d(0.3, 0.0, 0.5)), Vec3(0.2, 0.3, 0.1), 0.02));
  PerceptionParams P = params();
  P.cluster.min_points = 1;
  const double depth = 2.0;
  const double m = P.self_margin + P.self_margin_z2 * depth * depth;
  // A person's cluster first, so that frame two has a track to count removed points near.
  Perception perc(P);
  const std::vector<Vec3> person = person_at(Vec3(0.35, 0.0, 1.1));
  perc.update_points(person, robot, depth);
  ASSERT_EQ(perc.tracks().size(), 1u);
  const geometry::Volume track = perc.tracks()[0].volume;
  ASSERT_GT(track.points.size(), 2u);
  // Frame two: random points, and points at the boundaries: off each link's axis (and beyond
  // its ends) by its radius plus the margin, off its sphere, and off the track's surface by
  // near_person (along GJK's normal from points around it), each moved by a small offset.
  const double offsets[] = {-1e-6, -1e-9, -1e-12, -1e-15, 0.0, 1e-15, 1e-12, 1e-9, 1e-6};
  std::vector<Vec3> pts;
  for (int i = 0; i < 4000; ++i) pts.push_back(Vec3(0.3 + 0.8 * u(rng), 0.9 * u(rng), 1.0 + 0.6 * u(rng)));
  for (const geometry::Volume& link : robot) {
    const geometry::BoundingSphere bs = geometry::bounding_sphere(link.points, link.radius);
    for (int k = 0; k < 40; ++k) {
      const Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
      for (double d : offsets) {
        pts.push_back(bs.center + (bs.radius + m + d) * dir);  // the sphere grown by the margin
        if (link.points.size() == 2) {
          const Vec3 ab = link.points[1] - link.points[0];
          const Vec3 side = ab.cross(dir).normalized();
          const double t = (k % 4) * 0.4 - 0.1;  // before, along and beyond the segment
          const Vec3 axis = link.points[0] + std::clamp(t, 0.0, 1.0) * ab;
          const Vec3 out = t < 0 ? Vec3(-ab.normalized()) : t > 1 ? Vec3(ab.normalized()) : side;
          pts.push_back(axis + (link.radius + m + d) * out);
        }
      }
    }
  }
  for (int k = 0; k < 300; ++k) {
    const Vec3 q = track.points[0] + 0.8 * Vec3(u(rng), u(rng), u(rng));
    geometry::DistanceInput in;
    in.a = std::span<const Vec3>(&q, 1);
    in.b = track.points;
    in.radius_b = track.radius;
    const geometry::DistanceOutput o = geometry::distance(in);
    if (o.status != geometry::DistanceStatus::Separated) continue;
    for (double d : offsets) pts.push_back(o.point_b - (P.near_person + d) * o.normal);
  }
  perc.update_points(pts, robot, depth);
  // The plain tests.
  std::vector<Vec3> kept;
  long long near = 0;
  for (const Vec3& p : pts) {
    bool on = false;
    for (const geometry::Volume& link : robot) on = on || (inside_sphere(p, link, m) && geometry::point_distance(p, link) <= m);
    if (!on) {
      kept.push_back(p);
      continue;
    }
    if (inside_sphere(p, track, P.near_person) && geometry::point_distance(p, track) <= P.near_person) ++near;
  }
  ASSERT_EQ(perc.points_before_filter(), static_cast<long long>(pts.size()));
  ASSERT_EQ(perc.cloud().size(), kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) ASSERT_EQ(perc.cloud()[i], kept[i]) << "kept point " << i;
  EXPECT_EQ(perc.removed_near_person(), near);
  // Both answers occur often enough to mean something.
  EXPECT_GT(near, 500);
  EXPECT_GT(static_cast<long long>(pts.size() - kept.size()) - near, 500);
  EXPECT_GT(kept.size(), 2000u);
}

// Both builds of the test (core/cpu.h), and both link counts.
TEST(SelfFilter, TheAnswersAreThePlainTestsAtAndAroundEveryBoundary) {
  const bool had = cpu::avx2();
  for (const bool avx2 : {true, false}) {
    if (cpu::set_avx2(avx2) != avx2) continue;  // no AVX2 here: the baseline build only
    for (const int drop : {0, 3}) {
      SCOPED_TRACE(std::string(avx2 ? "avx2" : "baseline") + " build, " + std::to_string(16 - drop) + " links");
      check_plain_answers(drop);
    }
  }
  cpu::set_avx2(had);
}

TEST(SelfFilter, NewParametersAreValidatedAndNamed) {
  PerceptionParams p;
  set_param(p, "max_coast", 12);
  set_param(p, "near_person", 0.5);
  set_param(p, "coast_reach", 0.2);
  set_param(p, "frame_period", 0.05);
  set_param(p, "velocity_smoothing", 0.3);
  EXPECT_EQ(p.track.max_coast, 12);
  EXPECT_EQ(p.near_person, 0.5);
  EXPECT_EQ(p.coast_reach, 0.2);
  EXPECT_EQ(p.frame_period, 0.05);
  EXPECT_EQ(p.track.velocity_smoothing, 0.3);
  validate(p);
  p.frame_period = 0.0;
  EXPECT_EQ(test::error_of([&] { validate(p); }), "perception: frame_period must be in (0, 10] s, got 0.000000");
  p.frame_period = 0.05;
  p.track.velocity_smoothing = 0.0;
  EXPECT_EQ(test::error_of([&] { validate(p); }), "tracker: velocity_smoothing must be in (0, 1]");
  p.track.velocity_smoothing = 0.5;
  p.track.max_coast = -1;
  EXPECT_EQ(test::error_of([&] { validate(p); }), "tracker: max_coast must be >= 0");
  p.track.max_coast = 1;
  p.near_person = -1;
  EXPECT_EQ(test::error_of([&] { validate(p); }), "perception: near_person must be a number >= 0");
}

// The Lua view: perc:filter_stats() and the obstacles' speed and coasting fields.
TEST(SelfFilter, LuaFilterStats) {
  TG_REQUIRE_GL();
  EXPECT_EQ(test::run_scene(R"lua(
local dual_arm = require("dual_arm")
dual_arm.build { mode = "kinematic" }
tg.add_human{ name = "w", xyz = { 1.5, 0.2, 0 }, heading_deg = 180 }
local sim = tg.compile():new_state()
sim:set_q(dual_arm.home, "left")
sim:set_q(dual_arm.home, "right")
local cam = tg.camera{ width = 160, height = 120, eye = { 2.4, 0.0, 1.8 }, target = { 0.7, 0, 1.0 }, images = "depth", seed = 3 }
local perc = tg.perception(sim, { cam }, { background_frames = 2, max_coast = 15 })
sim:run(0.3)
local s = perc:filter_stats()
assert(s.removed_near_person >= 0 and s.removed_near_person_total >= s.removed_near_person)
assert(s.coasting == false and s.coasting_tracks == 0 and s.hidden_s == 0, tostring(s.coasting))
local obs = perc:obstacles()
assert(#obs >= 1, "obstacles " .. #obs)
for _, o in ipairs(obs) do
  assert(o.coasting == false)
  assert(o.speed and o.speed >= 0 and o.speed < 1.0, "a standing worker: " .. tostring(o.speed))
end
)lua"),
            "");
}

}  // namespace
}  // namespace tg::perception
