// The episode metrics, one definition each, against values worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_support.h"
#include "tuning/episode.h"
#include "tuning/metrics.h"

namespace tg::tuning {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(Metrics, PositionErrorAndRms) {
  control::Vec6 e;
  e << 3, 4, 12, 100, 100, 100;  // the angular part does not count
  EXPECT_DOUBLE_EQ(position_error(e), 13.0);
  Rms r;
  EXPECT_TRUE(std::isnan(r.value()));  // no samples, no figure
  r.add(3);
  r.add(4);
  EXPECT_DOUBLE_EQ(r.value(), std::sqrt(12.5));
  EXPECT_EQ(r.count(), 2);
}

TEST(Metrics, ActivationsCountSwitchingOnIncludingTheFirstSample) {
  Activations a;
  const bool pattern[] = {true, true, false, false, true, false, true, true};
  for (int k = 0; k < 8; ++k) a.add(pattern[k], 0.1 * k, 0.1);
  EXPECT_EQ(a.count(), 3);
  EXPECT_NEAR(a.active_s(), 0.5, 1e-12);
  EXPECT_NEAR(a.last_off_s(), 0.5, 1e-12);  // the last switch off was at sample 5
  EXPECT_TRUE(a.active());
}

TEST(Metrics, JointLimitsAllowRoundingOnly) {
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  JointLimits l;
  VecX q = VecX::Zero(14), qd = VecX::Zero(14);
  qd[3] = 0.5 * model->qd_max[3];
  l.add(*model, q, qd);
  EXPECT_TRUE(l.ok());
  EXPECT_DOUBLE_EQ(l.max_speed_ratio(), 0.5);
  q[0] = model->q_upper[0] + 1e-10;
  l.add(*model, q, qd);
  EXPECT_TRUE(l.ok());
  q[0] = model->q_upper[0] + 1e-6;
  l.add(*model, q, qd);
  EXPECT_FALSE(l.ok());
  JointLimits fast;
  qd[3] = 1.01 * model->qd_max[3];
  fast.add(*model, VecX::Zero(14), qd);
  EXPECT_TRUE(fast.positions_ok());
  EXPECT_FALSE(fast.ok());
}

TEST(Metrics, RmsAccelerationOfAParabola) {
  // x = t^2 / 2 has acceleration 1, y = 0: RMS 1 over the masked inner samples.
  std::vector<double> t, x, y;
  for (int k = 0; k < 11; ++k) {
    t.push_back(0.1 * k);
    x.push_back(0.5 * t.back() * t.back());
    y.push_back(0.0);
  }
  std::vector<bool> mask(11, true);
  EXPECT_NEAR(rms_acceleration_xy(t, x, y, mask), 1.0, 1e-9);
  EXPECT_TRUE(std::isnan(rms_acceleration_xy(t, x, y, std::vector<bool>(11, false))));
}

TEST(Metrics, ReturnTimeAfterTheLastSwitchOff) {
  // Calm error 1 cm; the avoidance pushes it to 5 cm and switches off at t = 3; the error is
  // back within the band (99th percentile 1 cm + 5 mm) from t = 4.
  std::vector<double> t, e;
  std::vector<bool> calm;
  Activations a;
  for (int k = 0; k <= 60; ++k) {
    const double tk = 0.1 * k;
    const bool avoiding = tk >= 2.0 && tk < 3.0;
    a.add(avoiding, tk, 0.1);
    t.push_back(tk);
    e.push_back(avoiding ? 0.05 : (tk >= 3.0 && tk < 4.0 ? 0.03 : 0.01));
    calm.push_back(!avoiding && tk < 2.0);
  }
  const ReturnTime r = return_time(t, e, calm, a);
  EXPECT_NEAR(r.band_m, 0.015, 1e-12);
  EXPECT_NEAR(r.back_at_s, 3.9, 1e-9);  // the last sample above the band
  EXPECT_NEAR(r.return_time_s, 0.9, 1e-9);
  Activations never;
  never.add(false, 0, 0.1);
  EXPECT_EQ(return_time(t, e, calm, never).return_time_s, 0.0);
  Activations still;
  still.add(true, 0, 0.1);
  EXPECT_TRUE(std::isnan(return_time(t, e, calm, still).return_time_s));
  // Off, but the error still outside the band at the last sample: not back by the end.
  e.back() = 0.04;
  const ReturnTime late = return_time(t, e, calm, a);
  EXPECT_TRUE(std::isnan(late.return_time_s));
  EXPECT_TRUE(std::isnan(late.back_at_s));
}

TEST(Metrics, PerceptionMarginFlagsWhatWasMissed) {
  // Near samples only (true < 1 m): perceived 5 cm nearer is conservative.
  const std::vector<double> d_true = {2.0, 0.8, 0.4, kNaN}, d_conservative = {1.9, 0.75, 0.35, kNaN};
  PerceptionMargin m = perception_margin(d_true, d_conservative, 0.01);
  EXPECT_NEAR(m.excess_max_m, -0.05, 1e-12);
  EXPECT_EQ(m.blind_s, 0.0);
  EXPECT_TRUE(m.conservative);
  // Nothing perceived while someone is at 0.4 m: blind for one sample, not conservative.
  const std::vector<double> d_missed = {1.9, 0.75, kNaN, kNaN};
  m = perception_margin(d_true, d_missed, 0.01);
  EXPECT_NEAR(m.blind_s, 0.01, 1e-12);
  EXPECT_FALSE(m.conservative);
  // Perceived 10 cm farther than true: beyond the 3 cm tolerance.
  const std::vector<double> d_far = {1.9, 0.9, 0.45, kNaN};
  m = perception_margin(d_true, d_far, 0.01);
  EXPECT_NEAR(m.excess_max_m, 0.1, 1e-12);
  EXPECT_FALSE(m.conservative);
  // Nobody near at all.
  m = perception_margin(std::vector<double>{kNaN, 3.0}, std::vector<double>{kNaN, kNaN}, 0.01);
  EXPECT_TRUE(std::isnan(m.excess_max_m));
  EXPECT_EQ(m.unseen_s, 0.0);
  EXPECT_TRUE(m.conservative);
  // Someone at 0.7 m (outside the blind radius) and nothing perceived at all, as NaN or as
  // infinity: unseen, not conservative, although no excess could be measured.
  const double inf = std::numeric_limits<double>::infinity();
  m = perception_margin(std::vector<double>{0.7, 0.7, 2.0}, std::vector<double>{kNaN, inf, inf}, 0.01);
  EXPECT_TRUE(std::isnan(m.excess_max_m));
  EXPECT_EQ(m.blind_s, 0.0);
  EXPECT_NEAR(m.unseen_s, 0.02, 1e-12);
  EXPECT_FALSE(m.conservative);
  // Seen at some samples and not at others: the excess of the seen ones, and the unseen time.
  m = perception_margin(std::vector<double>{0.8, 0.8}, std::vector<double>{0.75, kNaN}, 0.01);
  EXPECT_NEAR(m.excess_max_m, -0.05, 1e-12);
  EXPECT_NEAR(m.unseen_s, 0.01, 1e-12);
  EXPECT_FALSE(m.conservative);
  // The running sum gives what the spans give.
  PerceptionMarginSum sum;
  sum.add(0.8, 0.75, 0.01);
  sum.add(0.8, kNaN, 0.01);
  EXPECT_EQ(sum.result().excess_max_m, m.excess_max_m);
  EXPECT_EQ(sum.result().unseen_s, m.unseen_s);
}

TEST(Metrics, RecorderNamesUnknownTasks) {
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  auto channel = std::make_shared<twin::ControlChannel>(model, control::ControllerParams{});
  control::PoseTaskSpec p;
  p.name = "traj";
  p.link = model->link_index("left_tool");
  channel->controller().add_pose_task(p);
  AvoidanceMetricsSpec spec;
  spec.track_task = "trajectory";
  EXPECT_EQ(test::error_of([&] { AvoidanceMetrics(model, channel, spec); }),
            "metrics: track task 'trajectory' is not a task of the controller; its tasks are: traj");
  spec.track_task = "traj";
  control::AvoidSpec av;
  av.name = "avoid";
  av.links = world::moving_links(*model, 0);
  channel->controller().add_avoidance(av);
  spec.avoid_tasks = {"avoid", "avoid"};
  EXPECT_EQ(test::error_of([&] { AvoidanceMetrics(model, channel, spec); }), "metrics: avoidance task 'avoid' is listed twice");
  spec.avoid_tasks.clear();
  spec.trace_every = 0;
  EXPECT_EQ(test::error_of([&] { AvoidanceMetrics(model, channel, spec); }), "metrics: trace_every must be >= 1");
}

TEST(ParallelFor, EveryItemOnceAndFailuresRethrown) {
  std::vector<int> hits(100, 0);
  parallel_for(100, 3, [&](int, std::size_t i) { ++hits[i]; });
  for (int h : hits) EXPECT_EQ(h, 1);
  EXPECT_EQ(test::error_of([] { parallel_for(10, 2, [](int, std::size_t i) { if (i == 4) throw Error("item 4 failed"); }); }),
            "item 4 failed");
  EXPECT_NE(test::error_of([] { parallel_for(1, 0, [](int, std::size_t) {}); }).find("threads must be >= 1"), std::string::npos);
}

}  // namespace
}  // namespace tg::tuning
