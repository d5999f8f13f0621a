// Camera faults (sensors/faults.h): each kind does what it says on both depth backends and in
// the multi-camera path, the noise fault's cache, validation and its messages (C++ and Lua), and
// NaN depth reaching perception as no data. Rendering tests skip without an EGL display.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>

#include "perception/pipeline.h"
#include "render/renderer.h"
#include "scene_support.h"
#include "sensors/camera.h"
#include "sensors/faults.h"

namespace tg::sensors {
namespace {

// The text contains the part.
#define EXPECT_CONTAINS(text, part)                               \
  do {                                                            \
    const std::string text_ = (text);                             \
    EXPECT_NE(text_.find(part), std::string::npos) << text_;      \
  } while (0)

constexpr double kPeriod = 1.0 / 30.0;

// Camera at the origin looking along +x (camera z = world x, camera x = world -y, camera y = -z).
Pose camera_along_x() {
  Mat3 R;
  R.col(0) = Vec3(0, -1, 0);
  R.col(1) = Vec3(0, 0, -1);
  R.col(2) = Vec3(1, 0, 0);
  return make_pose(Vec3::Zero(), R);
}

render::Intrinsics small_K() {
  render::Intrinsics K;
  K.width = 64;
  K.height = 48;
  K.fx = K.fy = 60.0;
  K.cx = 31.5;
  K.cy = 23.5;
  return K;
}

// A wall 3 m ahead and a 0.3 m box 2 m ahead crossing the view at 1 m/s: about a pixel per frame,
// so that every frame time gives its own image.
struct Cell {
  std::unique_ptr<render::GlContext> gl;
  std::unique_ptr<render::Renderer> r;
  render::Snapshot s;
  Pose X_WC = camera_along_x();
  explicit Cell(render::DepthBackend backend, double wall = 3.0, bool box = true) {
    std::string why;
    gl = render::GlContext::create(&why);
    if (!gl) return;
    r = std::make_unique<render::Renderer>(*gl);
    r->set_depth_backend(backend);
    s.meshes.push_back(render::box_mesh(Vec3(0.02, 8, 8)));
    s.instances.push_back({0, make_pose(Vec3(wall + 0.01, 0, 0), Mat3::Identity()), {1, 1, 1}, 1});
    if (box) {
      s.meshes.push_back(render::box_mesh(Vec3(0.3, 0.3, 0.3)));
      s.instances.push_back({1, Pose::Identity(), {1, 0, 0}, 2});
    }
  }
  const render::Snapshot& at(double t) {
    if (s.instances.size() > 1) s.instances[1].X_WM = make_pose(Vec3(2.15, -0.5 + t, 0.0), Mat3::Identity());
    return s;
  }
  void tick(Camera& c, double t) { c.capture(*r, at(t), X_WC, t); }
  // The noiseless image of time t.
  std::vector<float> truth(const render::Intrinsics& K, double t) {
    render::Frame f;
    r->render(at(t), K, X_WC, f, render::Images::Depth);
    return f.depth;
  }
};

CameraSpec spec_of(std::vector<Fault> faults, bool noise = false, std::uint64_t seed = 3) {
  CameraSpec spec;
  spec.name = "test";
  spec.K = small_K();
  spec.noise.enabled = noise;
  spec.seed = seed;
  spec.images = render::Images::Depth;
  spec.faults = std::move(faults);
  return spec;
}

double tick_time(int k) { return k * kPeriod; }

bool same_image(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

class CameraFaults : public ::testing::TestWithParam<render::DepthBackend> {};

#define TG_REQUIRE_CELL(cell, ...)  \
  Cell cell(GetParam(), ##__VA_ARGS__); \
  if (!cell.gl) GTEST_SKIP() << "no EGL display: headless rendering unavailable here"

TEST_P(CameraFaults, DropoutDeliversNothingAndRendersNothing) {
  TG_REQUIRE_CELL(cell);
  Camera c(spec_of({{FaultKind::Dropout, 0.09, 0.19, 0.0}}, true));
  for (int k = 0; k < 10; ++k) {
    const double t = tick_time(k);
    ASSERT_TRUE(c.due(t));
    const long long frames = c.frame_count(), noised = c.noise_cached_pixels() + c.noise_full_pixels();
    const std::vector<float> before = c.frame().depth;
    cell.tick(c, t);
    const bool dropped = k >= 3 && k <= 5;
    EXPECT_EQ(c.frame_count(), frames + (dropped ? 0 : 1)) << "tick " << k;
    EXPECT_FALSE(c.due(t)) << "the tick is used up either way";
    if (dropped) {
      EXPECT_EQ(c.noise_cached_pixels() + c.noise_full_pixels(), noised) << "nothing rendered at tick " << k;
      EXPECT_TRUE(same_image(c.frame().depth, before));
      EXPECT_NEAR(c.stamp(), tick_time(2), 1e-12);
      EXPECT_NEAR(c.last_time(), tick_time(2), 1e-12);
    } else {
      EXPECT_NEAR(c.stamp(), t, 1e-12);
      EXPECT_TRUE(c.fresh());
    }
  }
  EXPECT_EQ(c.fault_counts().dropped, 3);
  EXPECT_EQ(c.fault_counts().frozen, 0);
  EXPECT_EQ(c.frame_count(), 7);
}

TEST_P(CameraFaults, FrozenResendsTheLastGoodFrameAndItsStamp) {
  TG_REQUIRE_CELL(cell);
  Camera c(spec_of({{FaultKind::Frozen, 0.09, 0.19, 0.0}}, true));
  std::vector<float> good;
  Pose good_pose;
  for (int k = 0; k < 8; ++k) {
    const double t = tick_time(k);
    cell.tick(c, t);
    EXPECT_EQ(c.frame_count(), k + 1) << "a frozen tick still delivers";
    EXPECT_NEAR(c.last_time(), t, 1e-12);
    if (k >= 3 && k <= 5) {
      EXPECT_FALSE(c.fresh());
      EXPECT_TRUE(same_image(c.frame().depth, good)) << "tick " << k;
      EXPECT_NEAR(c.stamp(), tick_time(2), 1e-12);
    } else {
      EXPECT_TRUE(c.fresh());
      EXPECT_NEAR(c.stamp(), t, 1e-12);
      if (k == 6) { EXPECT_FALSE(same_image(c.frame().depth, good)) << "a new image after the fault"; }
      good = c.frame().depth;
    }
  }
  EXPECT_EQ(c.fault_counts().frozen, 3);
  EXPECT_EQ(c.fault_counts().dropped, 0);
}

TEST_P(CameraFaults, LatencyDeliversTheFrameRenderedEarlier) {
  TG_REQUIRE_CELL(cell);
  Camera c(spec_of({{FaultKind::Latency, 0.0, 10.0, 0.2}}));
  long long delivered = 0;
  for (int k = 0; k < 15; ++k) {
    const double t = tick_time(k);
    cell.tick(c, t);
    if (k < 6) {  // nothing is 0.2 s old yet
      EXPECT_EQ(c.frame_count(), 0) << "tick " << k;
      continue;
    }
    ++delivered;
    EXPECT_EQ(c.frame_count(), delivered);
    EXPECT_NEAR(c.stamp(), tick_time(k - 6), 1e-9) << "tick " << k;
    EXPECT_NEAR(c.last_time() - c.stamp(), 0.2, 1e-9);
    EXPECT_TRUE(same_image(c.frame().depth, cell.truth(c.spec().K, tick_time(k - 6)))) << "the image of its stamp, tick " << k;
  }
  EXPECT_EQ(c.fault_counts().late, delivered);
  EXPECT_EQ(c.fault_counts().dropped, 6);
}

// A latency that sets in mid-run holds the frames back (stamps never go back in time), lags by
// its value once the pipeline is full, and lets the newest frame through when it ends.
TEST_P(CameraFaults, LatencySetsInAndEndsWithoutGoingBackInTime) {
  TG_REQUIRE_CELL(cell);
  Camera c(spec_of({{FaultKind::Latency, 0.29, 0.59, 0.1}}));
  double last_stamp = -1.0;
  for (int k = 0; k < 25; ++k) {
    const double t = tick_time(k);
    cell.tick(c, t);
    EXPECT_GE(c.stamp(), last_stamp) << "tick " << k;
    last_stamp = c.stamp();
    if (t < 0.29 || t >= 0.59) {
      EXPECT_NEAR(c.stamp(), t, 1e-9) << "tick " << k;
    } else if (t >= 0.29 + 0.1) {
      EXPECT_NEAR(t - c.stamp(), 0.1, 1e-9) << "tick " << k;
    }
  }
  // 0.05 s is a tick and a half: the frame delivered is two ticks old.
  Camera d(spec_of({{FaultKind::Latency, 0.0, 1.0, 0.05}}));
  for (int k = 0; k < 6; ++k) cell.tick(d, tick_time(k));
  EXPECT_NEAR(d.last_time() - d.stamp(), 2 * kPeriod, 1e-9);
}

TEST_P(CameraFaults, NanBurstSetsItsFractionInBlocks) {
  TG_REQUIRE_CELL(cell);
  Camera a(spec_of({{FaultKind::NanBurst, 0.0, 1.0, 0.3}}, true, 5));
  Camera b(spec_of({{FaultKind::NanBurst, 0.0, 1.0, 0.3}}, true, 5));
  Camera other(spec_of({{FaultKind::NanBurst, 0.0, 1.0, 0.3}}, true, 6));
  const long long N = 64 * 48, expected = std::llround(0.3 * N);
  std::vector<std::uint8_t> previous;
  for (int k = 0; k < 4; ++k) {
    for (Camera* c : {&a, &b, &other}) cell.tick(*c, tick_time(k));
    std::vector<std::uint8_t> mask(static_cast<std::size_t>(N));
    std::set<int> blocks;
    long long nan = 0;
    for (long long i = 0; i < N; ++i) {
      mask[static_cast<std::size_t>(i)] = std::isnan(a.frame().depth[static_cast<std::size_t>(i)]);
      if (!mask[static_cast<std::size_t>(i)]) continue;
      ++nan;
      blocks.insert(static_cast<int>((i / 64) / 8 * 8 + (i % 64) / 8));
    }
    EXPECT_EQ(nan, expected) << "frame " << k;
    long long measured = 0;
    for (float z : a.frame().depth) measured += z > 0.0f && std::isfinite(z);
    EXPECT_EQ(a.valid_pixels(), measured);
    EXPECT_GT(measured, (N - nan) * 9 / 10) << "beside the NaN blocks only the noise model's shadows";
    // 922 pixels: 14 full 8 x 8 blocks and part of a 15th.
    EXPECT_EQ(blocks.size(), 15u);
    EXPECT_NE(mask, previous) << "new blocks every frame";
    previous = mask;
    EXPECT_TRUE(same_image(a.frame().depth, b.frame().depth)) << "the same seed, the same noise and blocks";
  }
  EXPECT_EQ(a.fault_counts().nan_pixels, 4 * expected);
  long long differ = 0;
  for (long long i = 0; i < N; ++i)
    differ += std::isnan(a.frame().depth[static_cast<std::size_t>(i)]) != std::isnan(other.frame().depth[static_cast<std::size_t>(i)]);
  EXPECT_GT(differ, 0) << "another seed, other blocks";
  // The whole image.
  Camera all(spec_of({{FaultKind::NanBurst, 0.0, 1.0, 1.0}}));
  cell.tick(all, 0.0);
  for (float z : all.frame().depth) ASSERT_TRUE(std::isnan(z));
  EXPECT_EQ(all.valid_pixels(), 0);
}

// The rms error of a frame against the wall's true depth, over its measured pixels.
double rms_error(const render::Frame& f, double z) {
  double s2 = 0.0;
  long long n = 0;
  for (float d : f.depth) {
    if (!(d > 0.0f)) continue;
    s2 += (d - z) * (d - z);
    ++n;
  }
  return n ? std::sqrt(s2 / static_cast<double>(n)) : NAN;
}

// The noise factor widens the spread from its first frame (its parameters key their own cache,
// so the nominal cache's entries are never used for them) and the nominal noise is back, through
// the nominal cache, once the fault ends.
TEST_P(CameraFaults, NoiseWidensTheSpreadFromItsFirstFrame) {
  TG_REQUIRE_CELL(cell, 1.5, false);
  CameraSpec spec = spec_of({{FaultKind::Noise, 4 * kPeriod - 0.01, 8 * kPeriod - 0.01, 5.0}}, true);
  spec.K = render::Intrinsics{};  // 320 x 240: quantization does not hide the axial noise
  Camera c(spec);
  const long long N = 320 * 240;
  double nominal = 0.0;
  for (int k = 0; k < 12; ++k) {
    const long long cached = c.noise_cached_pixels();
    cell.tick(c, tick_time(k));
    const double rms = rms_error(c.frame(), 1.5);
    if (k < 4) nominal = std::max(nominal, rms);
    if (k >= 4 && k < 8) { EXPECT_GT(rms, 2.5 * nominal) << "frame " << k; }
    if (k >= 8) { EXPECT_LT(rms, 1.3 * nominal) << "frame " << k; }
    if (k == 8) { EXPECT_GT(c.noise_cached_pixels() - cached, N * 9 / 10) << "the nominal cache again"; }
  }
  EXPECT_GT(nominal, 0.002);
  EXPECT_EQ(c.fault_counts().noisy, 4);
}

// capture_set renders several cameras with their faults as each would render alone.
TEST_P(CameraFaults, CaptureSetGivesEachCameraWhatItGetsAlone) {
  TG_REQUIRE_CELL(cell);
  const std::vector<CameraSpec> specs = {spec_of({{FaultKind::Dropout, 0.09, 0.19, 0}}, true, 1),
                                         spec_of({{FaultKind::Frozen, 0.05, 0.15, 0}}, true, 2),
                                         spec_of({}, true, 3),
                                         spec_of({{FaultKind::Latency, 0.0, 1.0, 0.1}, {FaultKind::Noise, 0.1, 0.2, 3.0}}, true, 4),
                                         spec_of({{FaultKind::NanBurst, 0.1, 0.3, 0.4}}, true, 5)};
  std::vector<std::unique_ptr<Camera>> together, alone;
  std::vector<Camera*> set;
  for (const CameraSpec& s : specs) {
    together.push_back(std::make_unique<Camera>(s));
    alone.push_back(std::make_unique<Camera>(s));
    set.push_back(together.back().get());
  }
  const std::vector<Pose> poses(specs.size(), cell.X_WC);
  for (int k = 0; k < 12; ++k) {
    const double t = tick_time(k);
    capture_set(*cell.r, cell.at(t), set, poses, t);
    for (std::size_t i = 0; i < specs.size(); ++i) {
      cell.tick(*alone[i], t);
      ASSERT_EQ(together[i]->frame_count(), alone[i]->frame_count()) << "camera " << i << " tick " << k;
      ASSERT_EQ(together[i]->stamp(), alone[i]->stamp());
      ASSERT_TRUE(same_image(together[i]->frame().depth, alone[i]->frame().depth)) << "camera " << i << " tick " << k;
    }
  }
  EXPECT_EQ(together[0]->fault_counts().dropped, 3);
  EXPECT_EQ(together[1]->fault_counts().frozen, 3);
  EXPECT_GT(together[3]->fault_counts().late, 0);
  EXPECT_GT(together[4]->fault_counts().nan_pixels, 0);
}

INSTANTIATE_TEST_SUITE_P(Backends, CameraFaults, ::testing::Values(render::DepthBackend::Gl, render::DepthBackend::Cpu),
                         [](const auto& info) { return info.param == render::DepthBackend::Gl ? "Gl" : "Cpu"; });

// ---- validation (no rendering) ----

TEST(FaultValidation, MessagesSayWhatAndWhere) {
  EXPECT_EQ(test::error_of([] { parse_fault_kind("blackout"); }),
            "unknown fault kind 'blackout' (valid: dropout, frozen, latency, nan_burst, noise)");
  EXPECT_EQ(parse_fault_kind("nan_burst"), FaultKind::NanBurst);
  auto camera_error = [](Fault f) {
    CameraSpec spec = spec_of({{FaultKind::Dropout, 0, 1, 0}, f});
    spec.name = "front";
    return test::error_of([&] { Camera c(spec); });
  };
  EXPECT_EQ(camera_error({FaultKind::Latency, 0, 1, 2.0}),
            "camera 'front': fault 2 (latency): value must be the delay in seconds, in [0, 1]; got 2");
  EXPECT_EQ(camera_error({FaultKind::NanBurst, 0, 1, -0.1}),
            "camera 'front': fault 2 (nan_burst): value must be the fraction of NaN pixels, in [0, 1]; got -0.1");
  EXPECT_EQ(camera_error({FaultKind::Noise, 0, 1, 0.5}),
            "camera 'front': fault 2 (noise): value must be the factor on the noise's standard deviations, in [1, 100]; got 0.5");
  EXPECT_CONTAINS(camera_error({FaultKind::Noise, 0, 1, 101}), ("in [1, 100]; got 101"));
  EXPECT_EQ(camera_error({FaultKind::Dropout, 2, 1, 0}), "camera 'front': fault 2 (dropout): to (1 s) must not be before from (2 s)");
  EXPECT_EQ(camera_error({FaultKind::Frozen, NAN, 1, 0}),
            "camera 'front': fault 2 (frozen): from and to must be finite times (s), got from = nan, to = 1");
  EXPECT_CONTAINS(camera_error({FaultKind::Frozen, 0, INFINITY, 0}), ("must be finite"));
  EXPECT_EQ(camera_error({FaultKind::Dropout, 1, 1, 7.0}), "") << "an empty interval is valid; dropout ignores value";
  CameraSpec fast = spec_of({{FaultKind::Latency, 0, 1, 0.5}});
  fast.rate_hz = 1000;
  EXPECT_EQ(test::error_of([&] { Camera c(fast); }),
            "camera 'test': fault 1 (latency): 0.5 s at 1000 Hz needs 502 past frames, more than 256 (lower the latency or "
            "the rate)");
  Camera c(spec_of({}));
  EXPECT_EQ(test::error_of([&] { c.add_fault({FaultKind::Latency, 0, 1, 1.5}); }),
            "camera 'test': fault 1 (latency): value must be the delay in seconds, in [0, 1]; got 1.5");
  EXPECT_TRUE(c.faults().empty()) << "a rejected fault is not added";
  c.add_fault({FaultKind::Latency, 0, 1, 0.3});
  ASSERT_EQ(c.faults().size(), 1u);
  EXPECT_EQ(c.faults()[0].value, 0.3);
}

TEST(FaultValidation, ActiveFaultsCombine) {
  const std::vector<Fault> f = {{FaultKind::Latency, 0, 2, 0.1}, {FaultKind::Latency, 1, 3, 0.3},
                                {FaultKind::Noise, 0, 1, 4},     {FaultKind::NanBurst, 0.5, 1, 0.2},
                                {FaultKind::Dropout, 5, 6, 0}};
  ActiveFaults a = active_faults(f, 1.5);
  EXPECT_DOUBLE_EQ(a.latency, 0.3);
  EXPECT_DOUBLE_EQ(a.noise_factor, 1.0);
  EXPECT_FALSE(a.dropout);
  a = active_faults(f, 0.75);
  EXPECT_DOUBLE_EQ(a.latency, 0.1);
  EXPECT_DOUBLE_EQ(a.noise_factor, 4.0);
  EXPECT_DOUBLE_EQ(a.nan_fraction, 0.2);
  EXPECT_TRUE(active_faults(f, 5.0).dropout);
  EXPECT_FALSE(active_faults(f, 6.0).dropout) << "to is exclusive";
}

// ---- Lua ----

TEST(FaultLua, CameraFaultsFromTheSceneAndTheirMessages) {
  EXPECT_EQ(test::run_scene(R"lua(
local cam = tg.camera{ name = "c", faults = { { kind = "dropout", from = 5, to = 6.5 },
                                              { kind = "latency", from = 0, to = 24, value = 0.2 } } }
cam:fault{ kind = "nan_burst", from = 1, to = 2, value = 0.25 }
local f = cam:faults()
assert(#f == 3, #f)
assert(f[1].kind == "dropout" and f[1].from == 5 and f[1].to == 6.5 and f[1].value == nil)
assert(f[2].kind == "latency" and f[2].value == 0.2)
assert(f[3].kind == "nan_burst" and f[3].value == 0.25)
local n = cam:fault_counts()
assert(n.dropped == 0 and n.frozen == 0 and n.late == 0 and n.nan_pixels == 0 and n.noisy == 0)
assert(cam:stamp() == -1 and cam:fresh() == false)
)lua"),
            "");
  EXPECT_CONTAINS(test::run_scene("tg.camera{ faults = { { kind = 'blackout', to = 1 } } }\n"), ("tg.camera: faults[1]: unknown fault kind 'blackout' (valid: dropout, frozen, latency, nan_burst, noise)"));
  EXPECT_CONTAINS(test::run_scene("tg.camera{ faults = { { kind = 'latency', to = 1 } } }\n"), ("tg.camera: faults[1]: a latency fault needs a value (the delay in seconds, in [0, 1])"));
  EXPECT_CONTAINS(test::run_scene("tg.camera{ faults = { { kind = 'dropout' } } }\n"), ("tg.camera: faults[1]: needs to, the end time (s)"));
  EXPECT_CONTAINS(test::run_scene("tg.camera{ name = 'x', faults = { { kind = 'noise', from = 0, to = 1, value = 200 } } }\n"), ("camera 'x': fault 1 (noise): value must be the factor on the noise's standard deviations, in [1, 100]; got 200"));
  EXPECT_CONTAINS(test::run_scene("local c = tg.camera{}\nc:fault{ kind = 'frozen', from = 2, to = 1 }\n"), ("scene.lua:2: camera '': fault 1 (frozen): to (1 s) must not be before from (2 s)"));
  EXPECT_CONTAINS(test::run_scene("local c = tg.camera{}\nc:fault{ kind = 'frozen', to = 1, valeu = 1 }\n"), ("cam:fault: unknown option 'valeu' (known: kind, from, to, value)"));
}

// ---- NaN depth in perception ----

perception::DepthView view_of(const std::vector<float>& depth) {
  const render::Intrinsics K = small_K();
  return {{K.width, K.height, K.fx, K.fy, K.cx, K.cy, camera_along_x()}, depth.data()};
}

// NaN pixels are no data: not background, not foreground, never points.
TEST(NanDepth, NeverBecomesPointsOrBackground) {
  const std::size_t N = 64 * 48;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  perception::PerceptionParams params;
  params.cluster.min_points = 5;
  perception::Perception p(params);
  p.begin_background(1);
  std::vector<float> wall(N, 3.0f);
  for (std::size_t i = 0; i < N; i += 7) wall[i] = nan;  // the background's own NaN pixels are ignored
  p.learn_background(0, view_of(wall));
  std::fill(wall.begin(), wall.end(), 3.0f);
  p.learn_background(0, view_of(wall));
  EXPECT_EQ(p.background_pixels(0), static_cast<long long>(N));
  // An object of 10 x 10 px at 2 m, the rest of the image NaN (a burst over the wall).
  std::vector<float> frame(N, nan);
  for (int v = 19; v < 29; ++v)
    for (int u = 27; u < 37; ++u) frame[static_cast<std::size_t>(v * 64 + u)] = 2.0f;
  p.update(std::span<const perception::DepthView>(std::vector<perception::DepthView>{view_of(frame)}), {});
  EXPECT_EQ(p.foreground_pixels(), 100);
  ASSERT_FALSE(p.cloud().empty());
  for (const Vec3& q : p.cloud()) {
    ASSERT_TRUE(q.allFinite());
    EXPECT_NEAR(q.x(), 2.0, 0.02);
  }
  EXPECT_EQ(p.clusters().cluster_count(), 1);
  // All NaN: nothing at all.
  std::fill(frame.begin(), frame.end(), nan);
  const std::vector<perception::DepthView> views = {view_of(frame)};
  p.update(views, {});
  EXPECT_EQ(p.foreground_pixels(), 0);
  EXPECT_TRUE(p.cloud().empty());
  EXPECT_EQ(p.clusters().cluster_count(), 0);
  // A background learned from NaN frames alone has no depth: every measured pixel would be
  // foreground, NaN ones still are not.
  perception::Perception q(params);
  q.begin_background(1);
  q.learn_background(0, view_of(frame));
  EXPECT_EQ(q.background_pixels(0), 0);
  frame[100] = 2.5f;
  q.update(std::vector<perception::DepthView>{view_of(frame)}, {});
  EXPECT_EQ(q.foreground_pixels(), 1);
  EXPECT_EQ(q.points_before_filter(), 1);
}

}  // namespace
}  // namespace tg::sensors
