#include <gtest/gtest.h>

#include <random>

#include "core/error.h"
#include "geometry/distance.h"
#include "geometry/tracker.h"

namespace tg::geometry {
namespace {

std::vector<Vec3> noisy_box(std::mt19937& rng, const Vec3& centre, const Vec3& size, int n, double noise) {
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::normal_distribution<double> e(0.0, noise);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i)
    pts.push_back(centre + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(size) + Vec3(e(rng), e(rng), e(rng)));
  return pts;
}

bool covers(const Volume& v, const std::vector<Vec3>& pts) {
  for (const Vec3& p : pts) {
    DistanceInput in;
    in.a = std::span<const Vec3>(&p, 1);
    in.b = v.points;
    in.radius_b = v.radius;
    if (distance(in).distance > 1e-9) return false;
  }
  return true;
}

TEST(Tracker, FollowsAMovingNoisyObjectWithOneTrack) {
  std::mt19937 rng(3);
  VolumeTracker tracker;
  for (int frame = 0; frame < 30; ++frame) {
    const Vec3 c(0.5 + 0.02 * frame, 0.1, 1.0);  // 0.6 m/s at 30 Hz
    const auto pts = noisy_box(rng, c, Vec3(0.3, 0.2, 0.5), 400, 0.005);
    tracker.update({std::span<const Vec3>(pts)});
    ASSERT_EQ(tracker.tracks().size(), 1u);
    const Track& t = tracker.tracks()[0];
    EXPECT_EQ(t.id, 1);
    EXPECT_TRUE(covers(t.volume, pts)) << "frame " << frame;
    EXPECT_LE(t.volume.points.size(), 16u);
    EXPECT_LT(t.volume.radius, 0.05);  // no ratchet: a fresh fit of one frame gives about 0.02
  }
  EXPECT_EQ(tracker.born(), 1);
  EXPECT_EQ(tracker.retired(), 0);
}

TEST(Tracker, TracksAreBornAndRetired) {
  std::mt19937 rng(5);
  TrackParams p;
  p.max_missed = 2;
  VolumeTracker tracker(p);
  const auto a = noisy_box(rng, Vec3(0, 0, 1), Vec3(0.2, 0.2, 0.2), 100, 0.0);
  const auto b = noisy_box(rng, Vec3(2, 0, 1), Vec3(0.2, 0.2, 0.2), 100, 0.0);
  tracker.update({std::span<const Vec3>(a), std::span<const Vec3>(b)});
  ASSERT_EQ(tracker.tracks().size(), 2u);
  // b leaves: its track survives max_missed frames, then retires.
  for (int k = 0; k < 3; ++k) tracker.update({std::span<const Vec3>(a)});
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].id, 1);
  EXPECT_EQ(tracker.retired(), 1);
  // Something new appears far away: a new id.
  const auto c = noisy_box(rng, Vec3(-2, 1, 1), Vec3(0.2, 0.2, 0.2), 100, 0.0);
  tracker.update({std::span<const Vec3>(a), std::span<const Vec3>(c)});
  ASSERT_EQ(tracker.tracks().size(), 2u);
  EXPECT_EQ(tracker.tracks()[1].id, 3);
  EXPECT_EQ(tracker.born(), 3);
}

TEST(Tracker, BadInputIsAnError) {
  VolumeTracker tracker;
  std::vector<Vec3> bad = {{0, 0, 0}, {std::nan(""), 0, 0}};
  EXPECT_THROW(tracker.update({std::span<const Vec3>(bad)}), Error);
  std::vector<Vec3> empty;
  EXPECT_THROW(tracker.update({std::span<const Vec3>(empty)}), Error);
  TrackParams p;
  p.match_distance = -1;
  EXPECT_THROW(VolumeTracker{p}, Error);
}

}  // namespace
}  // namespace tg::geometry
