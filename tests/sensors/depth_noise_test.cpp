// The structured-light noise model on rendered depth; skips when no EGL display can be opened.
#include <gtest/gtest.h>

#include <cmath>

#include "render/renderer.h"
#include "sensors/depth_noise.h"

namespace tg::sensors {
namespace {

struct Wall {
  std::unique_ptr<render::GlContext> gl;
  std::unique_ptr<render::Renderer> r;
  render::Snapshot s;
  render::Intrinsics K;
  Pose X_WC;
  explicit Wall(double distance) {
    std::string why;
    gl = render::GlContext::create(&why);
    if (!gl) return;
    r = std::make_unique<render::Renderer>(*gl);
    s.meshes.push_back(render::box_mesh(Vec3(0.02, 8, 8)));
    s.instances.push_back({0, make_pose(Vec3(distance + 0.01, 0, 0), Mat3::Identity()), {1, 1, 1}, 1});
    Mat3 R;
    R.col(0) = Vec3(0, -1, 0);
    R.col(1) = Vec3(0, 0, -1);
    R.col(2) = Vec3(1, 0, 0);
    X_WC = make_pose(Vec3::Zero(), R);
  }
  render::Frame capture(const DepthNoise& n, std::uint64_t seed) {
    render::Frame f;
    r->render(s, K, X_WC, f);
    std::mt19937_64 rng(seed);
    apply_depth_noise(f, K, n, rng);
    return f;
  }
};

#define TG_REQUIRE_WALL(w, d) \
  Wall w(d);                  \
  if (!w.gl) GTEST_SKIP() << "no EGL display: headless rendering unavailable here"

TEST(DepthNoise, OffGivesTheRenderedDepth) {
  TG_REQUIRE_WALL(w, 2.0);
  DepthNoise n;
  n.enabled = false;
  const render::Frame f = w.capture(n, 1);
  for (float z : f.depth) ASSERT_NEAR(z, 2.0f, 1e-3f);
}

TEST(DepthNoise, StatisticsFollowTheModel) {
  TG_REQUIRE_WALL(w, 2.0);
  DepthNoise n;
  const render::Frame f = w.capture(n, 7);
  const double sigma = n.sigma_a + n.sigma_b * 1.6 * 1.6;    // 6.1 mm at 2 m
  const double step = quantization_step(2.0, w.K.width, n);  // disparity quantization
  double sum = 0, sum2 = 0;
  int count = 0;
  for (float z : f.depth) {
    if (z <= 0) continue;
    ++count;
    sum += z - 2.0;
    sum2 += (z - 2.0) * (z - 2.0);
    ASSERT_LT(std::abs(z - 2.0), 5 * sigma + step);
  }
  ASSERT_GT(count, static_cast<int>(f.depth.size() * 9 / 10));
  const double mean = sum / count, rms = std::sqrt(sum2 / count);
  EXPECT_LT(std::abs(mean), 0.5 * step);
  // Quantization dominates at 320 x 240 (a step of about 2.3 cm at 2 m): the spread lies between
  // the axial noise alone and half a step.
  EXPECT_GT(rms, 0.5 * sigma);
  EXPECT_LT(rms, 0.5 * step + 2 * sigma);
}

TEST(DepthNoise, SameSeedSameImageOtherSeedOther) {
  TG_REQUIRE_WALL(w, 1.5);
  DepthNoise n;
  const render::Frame a = w.capture(n, 11), b = w.capture(n, 11), c = w.capture(n, 12);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_NE(a.depth, c.depth);
}

TEST(DepthNoise, OutOfRangeIsMissing) {
  TG_REQUIRE_WALL(w, 4.0);
  const render::Frame f = w.capture(DepthNoise{}, 1);
  for (float z : f.depth) ASSERT_EQ(z, 0.0f);
}

TEST(DepthNoise, QuantizationStepMatchesThePublishedFigures) {
  DepthNoise n;
  // About 3 mm at 1 m and 11 mm at 2 m for a 640 x 480 sensor (DESIGN.md).
  EXPECT_NEAR(quantization_step(1.0, 640, n), 0.0029, 0.0003);
  EXPECT_NEAR(quantization_step(2.0, 640, n), 0.0115, 0.001);
}

}  // namespace
}  // namespace tg::sensors
