// The perception watchdog (twin/watchdog.h) on the twin's step: each camera fault drives it to
// Stale or Lost and back to Fresh once the fault ends, with the reason per camera, the extra
// latency and the counters; its parameters' validation. Renders through EGL (skips without).
#include <gtest/gtest.h>

#include <cmath>

#include "coexistence_cell.h"
#include "scene_support.h"
#include "twin/watchdog.h"

namespace tg {
namespace {

using control::PerceptionHealth;
using sensors::Fault;
using sensors::FaultKind;

// Three cameras of the dual-arm cell at 80 x 60 (scripts/cameras.lua's three(), smaller), the
// faults on the first; perception on all three and a watchdog updated after every step.
struct Sample {
  double t;
  PerceptionHealth health;
  double extra;
  twin::CameraIssue issue;  // of camera 0
};

struct Timeline {
  std::vector<Sample> samples;
  double time_stale = 0, time_lost = 0;
  long long stale_episodes = 0, lost_episodes = 0;
  sensors::FaultCounts counts;
  long long updates = 0;

  const Sample& at(double t) const {
    for (const Sample& s : samples)
      if (s.t >= t) return s;
    return samples.back();
  }
  // The health over [a, b): every sample's.
  bool always(PerceptionHealth h, double a, double b) const {
    for (const Sample& s : samples)
      if (s.t >= a && s.t < b && s.health != h) return false;
    return true;
  }
  bool ever(PerceptionHealth h) const {
    for (const Sample& s : samples)
      if (s.health == h) return true;
    return false;
  }
};

std::shared_ptr<sensors::Camera> small_camera(const Vec3& eye, std::uint64_t seed, std::vector<Fault> faults) {
  sensors::CameraSpec spec;
  spec.name = "cam" + std::to_string(seed);
  spec.K.width = 80;
  spec.K.height = 60;
  spec.K.fx = spec.K.fy = 0.5 * 80 / std::tan(0.5 * 58.0 * M_PI / 180.0);
  spec.K.cx = 0.5 * (80 - 1);
  spec.K.cy = 0.5 * (60 - 1);
  spec.K.near_m = 0.3;
  spec.K.far_m = 8.0;
  spec.X_MC = twin::look_at(eye, Vec3(0.7, 0.0, 1.05));
  spec.seed = seed;
  spec.images = render::Images::Depth;
  spec.faults = std::move(faults);
  return std::make_shared<sensors::Camera>(spec);
}

Timeline run_with(const std::shared_ptr<twin::RenderDevice>& device, std::vector<Fault> faults, double duration = 1.5) {
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  twin::Twin t(model);
  t.set_device(device);
  t.state().set_q(test::home_q());
  std::vector<std::shared_ptr<sensors::Camera>> cams;
  cams.push_back(small_camera(Vec3(2.2, 0.0, 1.8), 1, std::move(faults)));
  cams.push_back(small_camera(Vec3(1.1, 1.9, 1.9), 2, {}));
  cams.push_back(small_camera(Vec3(1.1, -1.9, 1.9), 3, {}));
  twin::PerceptionSetup ps;
  ps.background_frames = 2;
  auto unit = t.attach_perception(cams, ps);
  twin::Watchdog wd(*unit);
  Timeline r;
  const int steps = static_cast<int>(std::lround(duration * model->settings.rate_hz));
  r.samples.reserve(static_cast<std::size_t>(steps));
  for (int i = 0; i < steps; ++i) {
    twin::step(*model, t);
    wd.update(t.state().time(), *unit);
    r.samples.push_back({t.state().time(), wd.health(), wd.extra_latency_s(), wd.cameras()[0].issue});
  }
  r.time_stale = wd.time_stale_s();
  r.time_lost = wd.time_lost_s();
  r.stale_episodes = wd.stale_episodes();
  r.lost_episodes = wd.lost_episodes();
  r.counts = cams[0]->fault_counts();
  r.updates = unit->updates();
  return r;
}

class WatchdogFaults : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    device_ = twin::RenderDevice::create(&why);
    if (!device_) GTEST_SKIP() << "no EGL display: " << why;
  }
  std::shared_ptr<twin::RenderDevice> device_;
};

// Frames at the first 1 ms step at or after k / 30 s; the faults below cover ticks 16 .. 30
// (0.534 .. 1.0 s): the last frame before them is that of 0.5 s, the first after them that of
// 1.034 s, which the watchdog sees after that step (t = 1.035). Frame ticks rounded up to a step
// leave the data up to one step (1 ms) older than one frame period: extra latency within 1.1 ms.
constexpr double kFrom = 0.51, kTo = 1.01;

TEST_F(WatchdogFaults, HealthyCamerasStayFreshWithoutExtraLatency) {
  const Timeline r = run_with(device_, {});
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 0.0, 2.0));
  for (const Sample& s : r.samples) ASSERT_LT(s.extra, 1.1e-3) << "t = " << s.t;
  EXPECT_EQ(r.at(1.0).issue, twin::CameraIssue::None);
  EXPECT_EQ(r.stale_episodes, 0);
  EXPECT_EQ(r.time_stale, 0.0);
  EXPECT_EQ(r.updates, 44);  // the sets of 1/30 .. 44/30 s
}

TEST_F(WatchdogFaults, DropoutGoesStaleThenLostAndRecovers) {
  const Timeline r = run_with(device_, {{FaultKind::Dropout, kFrom, kTo, 0.0}});
  EXPECT_EQ(r.counts.dropped, 15);
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 0.0, 0.5995));
  EXPECT_TRUE(r.always(PerceptionHealth::Stale, 0.6005, 0.9995));  // the set of 0.5 s is older than 0.1 s
  EXPECT_TRUE(r.always(PerceptionHealth::Lost, 1.0005, 1.0345));  // no frame from camera 0 for 0.5 s
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 1.0355, 2.0));   // its frame of 1.034 s
  EXPECT_EQ(r.at(0.7).issue, twin::CameraIssue::NoFrame);
  EXPECT_EQ(r.at(1.2).issue, twin::CameraIssue::None);
  // The data's age beyond one frame period grows while nothing comes.
  EXPECT_NEAR(r.at(0.9).extra, 0.9 - 0.5 - 1.0 / 30.0, 2e-3);
  EXPECT_EQ(r.stale_episodes, 1);
  EXPECT_EQ(r.lost_episodes, 1);
  EXPECT_NEAR(r.time_stale, 0.4, 3e-3);
  EXPECT_NEAR(r.time_lost, 1.0 / 30.0, 3e-3);
}

TEST_F(WatchdogFaults, FrozenFramesAreStaleNotLost) {
  const Timeline r = run_with(device_, {{FaultKind::Frozen, kFrom, kTo, 0.0}});
  EXPECT_EQ(r.counts.frozen, 15);
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 0.0, 0.5995));
  EXPECT_TRUE(r.always(PerceptionHealth::Stale, 0.6005, 1.0345));  // perceived, but the stamp stays 0.5 s
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 1.0355, 2.0));
  EXPECT_FALSE(r.ever(PerceptionHealth::Lost));
  EXPECT_EQ(r.at(0.7).issue, twin::CameraIssue::Frozen);
  EXPECT_EQ(r.updates, 44) << "frozen frames are perceived";
  EXPECT_EQ(r.stale_episodes, 1);
}

TEST_F(WatchdogFaults, LateFramesAreStaleWithTheirLatency) {
  const Timeline r = run_with(device_, {{FaultKind::Latency, kFrom, kTo, 0.2}});
  EXPECT_GT(r.counts.late, 0);
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 0.0, 0.5995));
  EXPECT_TRUE(r.always(PerceptionHealth::Stale, 0.6005, 1.0345));
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 1.0355, 2.0));
  EXPECT_FALSE(r.ever(PerceptionHealth::Lost));
  EXPECT_EQ(r.at(0.9).issue, twin::CameraIssue::Late);
  for (const Sample& s : r.samples)
    if (s.t > 0.8 && s.t < 1.0) { ASSERT_NEAR(s.extra, 0.2, 1.1e-3) << "t = " << s.t; }
  EXPECT_LT(r.at(1.2).extra, 1.1e-3);
}

TEST_F(WatchdogFaults, AllNanFramesAreUnusableAndLost) {
  const Timeline r = run_with(device_, {{FaultKind::NanBurst, kFrom, kTo, 1.0}});
  EXPECT_EQ(r.counts.nan_pixels, 15 * 80 * 60);
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 0.0, 0.5995));
  EXPECT_TRUE(r.always(PerceptionHealth::Stale, 0.6005, 0.9995));
  EXPECT_TRUE(r.always(PerceptionHealth::Lost, 1.0005, 1.0345));
  EXPECT_TRUE(r.always(PerceptionHealth::Fresh, 1.0355, 2.0));
  EXPECT_EQ(r.at(0.7).issue, twin::CameraIssue::Invalid);
  EXPECT_EQ(r.updates, 44) << "NaN frames go through perception as no data";
}

// A partial burst (most pixels still measured) and more noise leave the data usable and fresh.
TEST_F(WatchdogFaults, PartialNanAndNoiseStayFresh) {
  const Timeline nan = run_with(device_, {{FaultKind::NanBurst, kFrom, kTo, 0.3}}, 1.2);
  EXPECT_TRUE(nan.always(PerceptionHealth::Fresh, 0.0, 2.0));
  EXPECT_EQ(nan.at(0.7).issue, twin::CameraIssue::None);
  const Timeline noise = run_with(device_, {{FaultKind::Noise, kFrom, kTo, 5.0}}, 1.2);
  EXPECT_TRUE(noise.always(PerceptionHealth::Fresh, 0.0, 2.0));
  EXPECT_EQ(noise.counts.noisy, 15);
}

// The same faults, the same verdicts.
TEST_F(WatchdogFaults, Deterministic) {
  const std::vector<Fault> f = {{FaultKind::Dropout, 0.2, 0.35, 0}, {FaultKind::NanBurst, 0.4, 0.6, 0.7}};
  const Timeline a = run_with(device_, f, 0.8), b = run_with(device_, f, 0.8);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    ASSERT_EQ(a.samples[i].health, b.samples[i].health) << i;
    ASSERT_EQ(a.samples[i].extra, b.samples[i].extra) << i;
  }
  EXPECT_EQ(a.time_stale, b.time_stale);
  EXPECT_GE(a.stale_episodes, 2);
}

TEST(Watchdog, ParametersAreValidated) {
  twin::WatchdogParams p;
  twin::validate(p);
  p.max_age_s = 0.0;
  EXPECT_EQ(test::error_of([&] { twin::validate(p); }), "watchdog: max_age_s must be a finite number > 0 (s), got 0.000000");
  p.max_age_s = 0.2;
  p.lost_after_s = 0.1;
  EXPECT_EQ(test::error_of([&] { twin::validate(p); }),
            "watchdog: lost_after_s (0.100000 s) must not be below max_age_s (0.200000 s)");
  p.lost_after_s = 0.5;
  p.min_valid_fraction = 1.5;
  EXPECT_EQ(test::error_of([&] { twin::validate(p); }), "watchdog: min_valid_fraction must be in [0, 1], got 1.500000");
  p.min_valid_fraction = NAN;
  EXPECT_NE(test::error_of([&] { twin::validate(p); }), "");
  EXPECT_STREQ(twin::camera_issue_name(twin::CameraIssue::NoFrame), "no_frame");
}

// Without rendering: a unit whose cameras never deliver goes Stale after max_age_s and Lost
// after lost_after_s from the first update (its grace period), and time must not go back.
TEST(Watchdog, CamerasThatNeverDeliverAreLost) {
  std::vector<std::shared_ptr<sensors::Camera>> cams = {test::cell_camera(Vec3(2, 0, 2), 1)};
  twin::PerceptionUnit unit(cams, twin::PerceptionSetup{});
  twin::Watchdog wd(unit);
  wd.update(1.0, unit);
  EXPECT_EQ(wd.health(), PerceptionHealth::Fresh);
  EXPECT_EQ(wd.cameras()[0].issue, twin::CameraIssue::Waiting);
  wd.update(1.05, unit);
  EXPECT_EQ(wd.health(), PerceptionHealth::Fresh);
  wd.update(1.2, unit);
  EXPECT_EQ(wd.health(), PerceptionHealth::Stale);
  wd.update(1.6, unit);
  EXPECT_EQ(wd.health(), PerceptionHealth::Lost);
  EXPECT_TRUE(wd.cameras()[0].lost);
  EXPECT_NEAR(wd.time_stale_s(), 0.4, 1e-12);
  EXPECT_EQ(wd.stale_episodes(), 1);
  EXPECT_EQ(wd.lost_episodes(), 1);
  EXPECT_NE(test::error_of([&] { wd.update(1.5, unit); }).find("before the last one"), std::string::npos);
  wd.reset();
  wd.update(0.0, unit);
  EXPECT_EQ(wd.health(), PerceptionHealth::Fresh);
  std::vector<std::shared_ptr<sensors::Camera>> two = {cams[0], test::cell_camera(Vec3(2, 1, 2), 2)};
  twin::PerceptionUnit other(two, twin::PerceptionSetup{});
  EXPECT_EQ(test::error_of([&] { wd.update(0.1, other); }), "watchdog: made for 1 cameras, the perception has 2");
}

}  // namespace
}  // namespace tg
