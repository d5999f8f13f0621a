// The structured-light noise model on rendered depth; skips when no EGL display can be opened.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>

#include "core/cpu.h"
#include "core/hash.h"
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

// The cache, on synthetic true depth (no rendering needed): a near and a far plane, a slanted
// strip (grazing incidence), a step (shadows) and a region out of range.
render::Frame synthetic(int w, int h, double shift = 0.0) {
  render::Frame f;
  f.width = w;
  f.height = h;
  f.depth.resize(static_cast<std::size_t>(w * h));
  f.ids.assign(static_cast<std::size_t>(w * h), 5);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      double z = u < w / 2 ? 1.2 : 2.6;
      if (v < h / 4) z = 0.5;                           // too near
      if (v > 3 * h / 4) z = 1.0 + 0.25 * (u % 16);     // steps: shadows at each
      if (u > w / 3 && u < w / 3 + 6) z = 1.5 + 0.3 * v;  // slanted: steep incidence
      if (u >= 10 && u < 20 && v >= h / 4 + 4 && v < h / 4 + 14) z = 0.9 + shift;  // a block
      f.depth[static_cast<std::size_t>(v * w + u)] = static_cast<float>(z);
    }
  return f;
}

render::Intrinsics small_intrinsics(int w, int h) {
  render::Intrinsics K;
  K.width = w;
  K.height = h;
  K.fx = K.fy = 290.0 * w / 320.0;
  K.cx = (w - 1) / 2.0;
  K.cy = (h - 1) / 2.0;
  return K;
}

TEST(DepthNoiseCache, GivesTheModelsDistribution) {
  const int w = 64, h = 48, frames = 300;
  const render::Intrinsics K = small_intrinsics(w, h);
  const DepthNoise n;
  std::mt19937_64 rng_a(3), rng_b(4);
  std::vector<float> scratch;
  DepthNoiseCache cache;
  std::map<float, double> plain, cached;
  long long plain_zero = 0, cached_zero = 0;
  for (int k = 0; k < frames; ++k) {
    render::Frame a = synthetic(w, h), b = synthetic(w, h);
    apply_depth_noise(a, K, n, rng_a, scratch);
    apply_depth_noise(b, K, n, rng_b, cache);
    for (std::size_t i = 0; i < a.depth.size(); ++i) {
      // What has no measurement is decided by the true depths alone: the same pixels, and their ids cleared.
      ASSERT_EQ(a.depth[i] == 0.0f, b.depth[i] == 0.0f) << "pixel " << i << " frame " << k;
      ASSERT_EQ(a.ids[i], b.ids[i]);
      plain_zero += a.depth[i] == 0.0f;
      cached_zero += b.depth[i] == 0.0f;
      plain[a.depth[i]] += 1;
      cached[b.depth[i]] += 1;
    }
  }
  EXPECT_EQ(plain_zero, cached_zero);
  EXPECT_GT(plain_zero, 0);
  // Every output level, counted over all pixels and frames, agrees within its sampling error.
  std::map<float, double> all = plain;
  for (const auto& [z, c] : cached) all[z] += 0;
  for (const auto& [z, c] : all) {
    const double e = plain[z], o = cached[z];
    EXPECT_LE(std::abs(o - e), 5.0 * std::sqrt(e + o) + 5.0) << "level " << z << ": " << e << " against " << o;
  }
  EXPECT_GT(cache.fast, cache.full);  // after the second frame, the static image is cached
}

TEST(DepthNoiseCache, WhatChangesTakesTheFullModel) {
  const int w = 64, h = 48;
  const render::Intrinsics K = small_intrinsics(w, h);
  const DepthNoise n;
  std::mt19937_64 rng(9);
  std::vector<float> scratch;
  DepthNoiseCache cache;
  for (int k = 0; k < 4; ++k) {
    render::Frame f = synthetic(w, h);
    apply_depth_noise(f, K, n, rng, cache);
  }
  // The block moves back by 0.6 m: in the very next frame its pixels measure the new depth and
  // the shadows are those of the new image.
  render::Frame moved = synthetic(w, h, 0.6), reference = synthetic(w, h, 0.6);
  std::mt19937_64 rng_ref(10);
  apply_depth_noise(moved, K, n, rng, cache);
  apply_depth_noise(reference, K, n, rng_ref, scratch);
  for (std::size_t i = 0; i < moved.depth.size(); ++i) ASSERT_EQ(moved.depth[i] == 0.0f, reference.depth[i] == 0.0f) << i;
  const std::size_t centre = static_cast<std::size_t>((h / 4 + 9) * w + 15);
  EXPECT_NEAR(moved.depth[centre], 1.5, 0.05);
  // Content that changes every frame never uses the cache.
  const long long fast = cache.fast;
  for (int k = 0; k < 6; ++k) {
    render::Frame f = synthetic(w, h, 0.1 * (k % 2));
    apply_depth_noise(f, K, n, rng, cache);
    EXPECT_NEAR(f.depth[centre], 0.9 + 0.1 * (k % 2), 0.03);
  }
  EXPECT_GT(cache.fast, fast);  // the rest of the image still does
}

TEST(DepthNoiseCache, SameSeedSameImages) {
  const int w = 32, h = 24;
  const render::Intrinsics K = small_intrinsics(w, h);
  DepthNoiseCache c1, c2;
  std::mt19937_64 r1(5), r2(5);
  for (int k = 0; k < 5; ++k) {
    render::Frame a = synthetic(w, h), b = synthetic(w, h);
    apply_depth_noise(a, K, DepthNoise{}, r1, c1);
    apply_depth_noise(b, K, DepthNoise{}, r2, c2);
    ASSERT_EQ(a.depth, b.depth);
  }
}

// The cached model's baseline and AVX2 builds (core/cpu.h) give the same bits, frame after
// frame, with content that moves (full model) and content that stays (the cache).
TEST(DepthNoiseCache, BaselineAndAvx2BuildsGiveTheSameImages) {
  if (!cpu::set_avx2(true)) GTEST_SKIP() << "this CPU has no AVX2: only the baseline build runs";
  const int w = 96, h = 72;
  const render::Intrinsics K = small_intrinsics(w, h);
  DepthNoiseCache cache[2];
  std::mt19937_64 rng[2] = {std::mt19937_64(21), std::mt19937_64(21)};
  for (int k = 0; k < 8; ++k) {
    render::Frame f[2];
    for (int build = 0; build < 2; ++build) {
      cpu::set_avx2(build == 1);
      f[build] = synthetic(w, h, 0.05 * (k % 3));
      apply_depth_noise(f[build], K, DepthNoise{}, rng[build], cache[build]);
    }
    cpu::set_avx2(true);
    ASSERT_EQ(std::memcmp(f[0].depth.data(), f[1].depth.data(), f[0].depth.size() * sizeof(float)), 0) << "frame " << k;
    ASSERT_EQ(f[0].ids, f[1].ids);
  }
  EXPECT_GT(cache[1].fast, 0);
  EXPECT_GT(cache[1].full, 0);
}

// Box2D's pinned determinism hash, for the cached model alone (no rendering: it runs on any
// machine): eight frames of the synthetic scene, its block moving, hash to a pinned value on
// both builds. A change that moves a single bit of an image, or that consumes the random
// stream in another order, shows here (the value is the scalar code's, before the model's loops
// were vectorized). If a change of the model is intended, say why in its commit and write the
// new hash here.
TEST(DepthNoiseCache, PinnedImagesOnBothBuilds) {
  const int w = 96, h = 72;
  const render::Intrinsics K = small_intrinsics(w, h);
  const bool have_avx2 = cpu::set_avx2(true);
  for (int build = 0; build < (have_avx2 ? 2 : 1); ++build) {
    cpu::set_avx2(build == 1);
    DepthNoiseCache cache;
    std::mt19937_64 rng(21);
    Hasher hash;
    for (int k = 0; k < 8; ++k) {
      render::Frame f = synthetic(w, h, 0.05 * (k % 3));
      apply_depth_noise(f, K, DepthNoise{}, rng, cache);
      hash.add_bytes(f.depth.data(), f.depth.size() * sizeof(float));
      hash.add_bytes(f.ids.data(), f.ids.size() * sizeof(std::int32_t));
    }
    EXPECT_EQ(hash.value(), 0xfc9cb42bdc8dafd5ull) << (build ? "AVX2" : "baseline") << " build: the images changed, their hash is now 0x"
                                                   << std::hex << hash.value();
  }
  cpu::set_avx2(true);
}

}  // namespace
}  // namespace tg::sensors
