// Speed and separation monitoring (control/ssm.h): S_p against hand arithmetic, the scale of the
// quadratic against brute force, parameter errors, and scripted approaches on the dual-arm model
// (kinematic, q integrated by hand each 1 ms cycle): the separation never falls below S_p while
// the arm moves, the stop stays within the S_s predicted, and the arm resumes; stale and lost
// perception; the twin's safety stage and the Lua binding.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>

#include "control/ssm.h"
#include "scene_support.h"
#include "script/runtime.h"
#include "test_support.h"
#include "twin/twin.h"
#include "world/state.h"

namespace tg::control {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Ssm, ProtectiveDistanceByHand) {
  const SsmParams p;  // T_r = 0.1, C = 0.1, Z_d = 0.05, Z_r = 0.01
  // v_h = 1.6, v_r = 0.5, T_s = 0.2:
  //   S_h = 1.6 (0.1 + 0.2) = 0.48, S_r = 0.5 * 0.1 = 0.05, S_s = 0.5 * 0.2 / 2 = 0.05,
  //   S_p = 0.48 + 0.05 + 0.05 + 0.1 + 0.05 + 0.01 = 0.74
  SsmTerms t = protective_distance(p, 1.6, 0.5, 0.2);
  EXPECT_NEAR(t.S_h, 0.48, 1e-12);
  EXPECT_NEAR(t.S_r, 0.05, 1e-12);
  EXPECT_NEAR(t.S_s, 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(t.C, 0.1);
  EXPECT_DOUBLE_EQ(t.Z_d, 0.05);
  EXPECT_DOUBLE_EQ(t.Z_r, 0.01);
  EXPECT_NEAR(t.S_p, 0.74, 1e-12);
  // 50 ms of extra latency: T_r = 0.15; S_h = 1.6 * 0.35 = 0.56, S_r = 0.5 * 0.15 = 0.075,
  // S_s = 0.05: S_p = 0.56 + 0.075 + 0.05 + 0.16 = 0.845
  t = protective_distance(p, 1.6, 0.5, 0.2, 0.05);
  EXPECT_NEAR(t.S_h, 0.56, 1e-12);
  EXPECT_NEAR(t.S_r, 0.075, 1e-12);
  EXPECT_NEAR(t.S_p, 0.845, 1e-12);
  // A stopped robot: S_p = v_h T_r + C + Z_d + Z_r = 2.0 * 0.1 + 0.16 = 0.36
  EXPECT_NEAR(protective_distance(p, 2.0, 0.0, 0.0).S_p, 0.36, 1e-12);
  // Every term scales: T_r = 0.3, C = 0.2, Z_d = 0.1, Z_r = 0.02, v_h = 1.0, v_r = 2.0, T_s = 0.4:
  //   S_h = 1.0 * 0.7 = 0.7, S_r = 2 * 0.3 = 0.6, S_s = 2 * 0.4 / 2 = 0.4, sum 1.7 + 0.32 = 2.02
  SsmParams q;
  q.reaction_time_s = 0.3;
  q.intrusion_m = 0.2;
  q.perception_uncertainty_m = 0.1;
  q.robot_uncertainty_m = 0.02;
  EXPECT_NEAR(protective_distance(q, 1.0, 2.0, 0.4).S_p, 2.02, 1e-12);
}

TEST(Ssm, IsoHumanSpeedSwitchesAtHalfAMetre) {
  SsmParams p;
  p.human_speed = HumanSpeed::Iso;
  // ISO 13855: 2.0 m/s when the separation is at most 0.5 m, else 1.6 m/s; the measured speed
  // does not count in this mode.
  EXPECT_EQ(human_speed(p, 0.5, kNaN), 2.0);
  EXPECT_EQ(human_speed(p, 0.3, 3.0), 2.0);
  EXPECT_EQ(human_speed(p, 0.5 + 1e-9, kNaN), 1.6);
  EXPECT_EQ(human_speed(p, kInf, 0.2), 1.6);
  // S_p of a stopped robot across the switch: 2.0 * 0.1 + 0.16 = 0.36 at 0.5 m, 1.6 * 0.1 + 0.16 =
  // 0.32 beyond it.
  EXPECT_NEAR(protective_distance(p, human_speed(p, 0.5, kNaN), 0, 0).S_p, 0.36, 1e-12);
  EXPECT_NEAR(protective_distance(p, human_speed(p, 0.51, kNaN), 0, 0).S_p, 0.32, 1e-12);
  p.human_speed = HumanSpeed::Measured;  // the tracked speed; unknown (NaN, negative): the ISO value
  EXPECT_EQ(human_speed(p, 0.8, 1.0), 1.0);
  EXPECT_EQ(human_speed(p, 0.8, kNaN), 1.6);
  EXPECT_EQ(human_speed(p, 0.4, -1.0), 2.0);
  p.human_speed = HumanSpeed::Max;  // max(measured, ISO)
  EXPECT_EQ(human_speed(p, 0.8, 1.0), 1.6);
  EXPECT_EQ(human_speed(p, 0.4, 1.0), 2.0);
  EXPECT_EQ(human_speed(p, 0.8, 2.5), 2.5);
  EXPECT_EQ(human_speed(p, 0.8, kNaN), 1.6);
  EXPECT_EQ(std::string(human_speed_name(parse_human_speed("measured"))), "measured");
}

TEST(Ssm, ScaleSolvesTheQuadraticLikeBruteForce) {
  const SsmParams p;
  // By hand: v_h = 1.6, v_r1 = 1, T_s1 = 0.4, d = 0.8: A = 1.6 * 0.1 + 0.16 = 0.32,
  // B = 1.6 * 0.4 + 1 * 0.1 = 0.74, Q = 1 * 0.4 / 2 = 0.2; S_p(1) = 1.26 > 0.8, so
  // 0.2 s^2 + 0.74 s - 0.48 = 0: s = (-0.74 + sqrt(0.74^2 + 4 * 0.2 * 0.48)) / 0.4
  //   = (-0.74 + sqrt(0.9316)) / 0.4 = (-0.74 + 0.9651942) / 0.4 = 0.5629855
  EXPECT_NEAR(max_safe_scale(p, 1.6, 1.0, 0.4, 0.8), 0.5629855, 1e-6);
  EXPECT_EQ(max_safe_scale(p, 1.6, 1.0, 0.4, 0.31), 0.0);  // d < A: not even a stopped robot fits
  EXPECT_EQ(max_safe_scale(p, 1.6, 1.0, 0.4, 1.26 + 1e-12), 1.0);  // S_p(1) = 0.32 + 0.74 + 0.2
  EXPECT_LT(max_safe_scale(p, 1.6, 1.0, 0.4, 1.26 - 1e-9), 1.0);
  EXPECT_EQ(max_safe_scale(p, 1.6, 1.0, 0.4, kInf), 1.0);
  EXPECT_EQ(max_safe_scale(p, 1.6, 1.0, 0.4, kNaN), 0.0);
  EXPECT_NEAR(max_safe_scale(p, 1.6, 0.0, 0.0, 0.32), 1.0, 0.0);  // nothing moves: S_p = A
  // S_p(s) = A + B s + Q s^2 is S_p of the command scaled by s (v_r = s v_r1, T_s = s T_s1).
  const double s = max_safe_scale(p, 1.6, 1.0, 0.4, 0.8);
  EXPECT_NEAR(protective_distance(p, 1.6, s * 1.0, s * 0.4).S_p, 0.8, 1e-12);
  // Brute force over a grid of s, for random speeds, stopping times and separations.
  std::uint64_t seed = 12345;
  auto uniform = [&](double lo, double hi) {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<double>(seed >> 11) / 9007199254740992.0;
  };
  for (int k = 0; k < 200; ++k) {
    SsmParams q;
    q.reaction_time_s = uniform(0.0, 0.3);
    q.intrusion_m = uniform(0.0, 0.2);
    const double v_h = uniform(0.0, 2.5), v_r1 = k % 10 == 0 ? 0.0 : uniform(0.0, 3.0);
    const double T_s1 = k % 7 == 0 ? 0.0 : uniform(0.0, 0.8), d = uniform(0.0, 2.5);
    const int n = 100000;
    double brute = -1.0;  // the largest grid s with S_p(s) <= d
    for (int i = 0; i <= n; ++i) {
      const double si = static_cast<double>(i) / n;
      if (protective_distance(q, v_h, si * v_r1, si * T_s1).S_p <= d) brute = si;
    }
    const double got = max_safe_scale(q, v_h, v_r1, T_s1, d);
    if (brute < 0.0) {
      EXPECT_EQ(got, 0.0) << k;
      EXPECT_GT(protective_distance(q, v_h, 0, 0).S_p, d) << k;
    } else {
      EXPECT_GE(got, brute - 1e-12) << k;
      EXPECT_LE(got, brute + 1.0 / n) << k;
      EXPECT_LE(protective_distance(q, v_h, got * v_r1, got * T_s1).S_p, d + 1e-12) << k;
    }
  }
}

TEST(Ssm, ValidateNamesTheFieldAndItsRange) {
  auto err = [](auto edit) {
    SsmParams p;
    edit(p);
    return test::error_of([&] { validate(p); });
  };
  EXPECT_EQ(err([](SsmParams&) {}), "");
  EXPECT_EQ(err([](SsmParams& p) { p.reaction_time_s = kNaN; }), "ssm: reaction_time_s must be between 0 and 10 s, got nan");
  EXPECT_EQ(err([](SsmParams& p) { p.intrusion_m = -0.1; }), "ssm: intrusion_m must be between 0 and 5 m, got -0.1");
  EXPECT_EQ(err([](SsmParams& p) { p.perception_uncertainty_m = 6; }),
            "ssm: perception_uncertainty_m must be between 0 and 5 m, got 6");
  EXPECT_EQ(err([](SsmParams& p) { p.robot_uncertainty_m = -1; }), "ssm: robot_uncertainty_m must be between 0 and 5 m, got -1");
  EXPECT_EQ(err([](SsmParams& p) { p.iso_speed_near = 0; }), "ssm: iso_speed_near must be > 0 and <= 10 m/s, got 0");
  EXPECT_EQ(err([](SsmParams& p) { p.iso_speed_far = kInf; }), "ssm: iso_speed_far must be > 0 and <= 10 m/s, got inf");
  EXPECT_EQ(err([](SsmParams& p) { p.iso_near_m = -0.5; }), "ssm: iso_near_m must be between 0 and 5 m, got -0.5");
  EXPECT_EQ(err([](SsmParams& p) { p.joint_decel = {5, 5, 0}; }), "ssm: joint_decel[2] must be > 0 and <= 1000 rad/s^2, got 0");
  EXPECT_EQ(err([](SsmParams& p) { p.scale_rate_per_s = 0; }), "ssm: scale_rate_per_s must be > 0 and <= 1000 1/s, got 0");
  EXPECT_EQ(err([](SsmParams& p) { p.min_scale = 1.5; }), "ssm: min_scale must be between 0 and 1, got 1.5");
  EXPECT_EQ(err([](SsmParams& p) { p.resume_margin_m = -0.01; }), "ssm: resume_margin_m must be between 0 and 5 m, got -0.01");
  EXPECT_EQ(err([](SsmParams& p) { p.resume_after_s = 11; }), "ssm: resume_after_s must be between 0 and 10 s, got 11");
  EXPECT_EQ(err([](SsmParams& p) { p.stale_scale = kNaN; }), "ssm: stale_scale must be between 0 and 1, got nan");
  EXPECT_EQ(err([](SsmParams& p) { p.stale_stop_after_s = -1; }), "ssm: stale_stop_after_s must be between 0 and 10 s, got -1");
  EXPECT_EQ(test::error_of([] { parse_human_speed("fast"); }),
            "ssm: human_speed must be \"iso\" (ISO 13855: 2.0 m/s within 0.5 m, else 1.6), \"measured\" (the tracked "
            "speed) or \"max\" (the larger of the two), got 'fast'");
  // The monitor checks what needs the model: one deceleration per joint, robot ranges.
  SsmParams p;
  p.joint_decel.assign(7, 5.0);
  EXPECT_EQ(test::error_of([&] { SpeedSeparationMonitor(p, {}, 14); }),
            "ssm: joint_decel has 7 values; the model has 14 joints (give one per generalized coordinate, or none for 5 "
            "rad/s^2 each)");
  EXPECT_EQ(test::error_of([] { SpeedSeparationMonitor({}, {{"a", 0, 7, {}}, {"b", 5, 7, {}}}, 14); }),
            "ssm: robots 'a' and 'b' share joint 5");
  EXPECT_EQ(test::error_of([] { SpeedSeparationMonitor({}, {{"a", 10, 7, {}}}, 14); }),
            "ssm: robot 'a' has joints 10..16, outside the model's 0..13");
  EXPECT_EQ(std::string(ssm_state_name(SsmState::Stopping)), "stopping");
  EXPECT_EQ(std::string(stop_reason_name(StopReason::StalePerception)), "stale perception");
}

// The dual-arm cell with its monitor (made by the control channel, from the model's robots and
// moving links); the left arm turns about its base joint at 1 rad/s, towards +y, where a sphere
// comes towards it. q is integrated by hand, one 1 ms cycle at a time.
struct Approach {
  std::shared_ptr<const world::Model> model = test::dual_arm_model(world::SimMode::Kinematic);
  world::State state{model};
  twin::ControlChannel channel;
  SpeedSeparationMonitor* monitor = nullptr;
  VecX q = test::home_q();
  VecX command = VecX::Zero(14), u = VecX::Zero(14);
  double t = 0.0, dt = 0.001;
  geometry::Volume sphere;
  double speed = 0.0;
  std::vector<double> speeds{0.0};
  PerceptionHealth health = PerceptionHealth::Fresh;
  bool has_obstacle = true;

  std::span<const char> given_way;  // per link: velocity dampers that gave way (empty: none)

  explicit Approach(SsmParams p, ControllerParams c = {}) : channel(model, c) {
    channel.set_safety(p);
    monitor = channel.safety();
    command[0] = 1.0;
    state.set_q(q);
    const Vec3 tool = state.link_pose(model->tree.find_link("left_tool")).translation();
    sphere = geometry::Volume::sphere(tool + Vec3(0.0, 2.0, 0.0), 0.1);
  }
  const SsmStatus& left() const { return monitor->status(0); }
  // One cycle: distances, the monitor, q += u dt, the sphere moved by `velocity`.
  void cycle(const Vec3& velocity) {
    state.set_q(q);
    channel.measure(state, has_obstacle ? std::span<const geometry::Volume>(&sphere, 1) : std::span<const geometry::Volume>());
    speeds[0] = velocity.norm();
    u = command;
    monitor->apply(t, dt, model->tree, state.kinematics(), channel.inputs(), speeds, health, 0.0, u, given_way);
    q += u * dt;
    sphere.points[0] += velocity * dt;
    t += dt;
  }
  // World position of a point fixed to `link` (link frame p_L) at the current q.
  Vec3 point(int link, const Vec3& p_L) {
    state.set_q(q);
    return state.link_pose(link) * p_L;
  }
};

SsmParams approach_params(HumanSpeed mode) {
  SsmParams p;
  p.human_speed = mode;
  p.joint_decel.assign(14, 2.0);  // T_s1 = 1 / 2 = 0.5 s: a stop long enough to measure
  return p;
}

struct ApproachResult {
  bool stopped = false, resumed = false;
  double worst_margin = kInf;  // min over moving cycles of separation - S_p
  double worst_stopping = kInf;  // the same over the cycles of the stop
  double stop_path = 0.0, stop_predicted = 0.0;
  double clear_to_resume = kNaN;
  StopReason reason = StopReason::None;
};

// The sphere comes at 1 m/s until the arm has stopped and it is 0.25 m away, waits 0.3 s and
// goes back at 1 m/s.
ApproachResult run_approach(HumanSpeed mode, bool margin_while_stopping) {
  Approach a(approach_params(mode));
  ApproachResult r;
  const Vec3 v_in(0.0, -1.0, 0.0);
  int link = -1;
  Vec3 p_L = Vec3::Zero(), last = Vec3::Zero();
  long long stops = 0;
  double stopped_at = kNaN;
  for (int k = 0; k < 5000 && !std::isfinite(stopped_at); ++k) {
    a.cycle(v_in);
    const SsmStatus& s = a.left();
    const bool moving = s.scale > 0.0 && (margin_while_stopping || s.state == SsmState::Free || s.state == SsmState::Scaled);
    if (moving) r.worst_margin = std::min(r.worst_margin, s.separation - s.terms.S_p);
    if (s.state == SsmState::Stopping) r.worst_stopping = std::min(r.worst_stopping, s.separation - s.terms.S_p);
    if (s.stops != stops) {  // the stop began this cycle: follow the nearest point from before it
      stops = s.stops;
      link = s.link;
      r.stop_predicted = s.stop_distance;
      r.reason = s.stop_reason;
      const VecX q_now = a.q;
      a.q -= a.u * a.dt;  // the configuration the cycle started from
      a.state.set_q(a.q);
      p_L = a.state.link_pose(link).inverse() * s.point;
      last = a.point(link, p_L);
      a.q = q_now;
    }
    if (link >= 0) {
      const Vec3 p = a.point(link, p_L);
      r.stop_path += (p - last).norm();
      last = p;
    }
    if (s.state == SsmState::Stopped) stopped_at = a.t;
  }
  r.stopped = std::isfinite(stopped_at);
  std::printf("approach (%s): stopped at t = %.3f s, separation %.4f m, worst separation - S_p %.2e m (%.2e m "
              "stopping), stop path %.5f m of S_s %.5f m from scale %.3f\n",
              human_speed_name(mode), stopped_at, a.left().separation, r.worst_margin, r.worst_stopping, r.stop_path,
              r.stop_predicted, a.left().stop_scale);
  if (!r.stopped) return r;
  EXPECT_EQ(stops, 1);
  for (int k = 0; k < 1000 && a.left().separation > 0.25; ++k) a.cycle(v_in);
  for (int k = 0; k < 300; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  EXPECT_EQ(a.u.head<7>().norm(), 0.0);
  // Back at 1 m/s: the arm resumes resume_after_s after the separation first clears
  // S_p(min_scale) + resume_margin_m (and stays clear: the sphere keeps going).
  const SsmParams& p = a.monitor->params();
  double clear_since = kNaN;
  for (int k = 0; k < 3000; ++k) {
    a.cycle(-v_in);
    const SsmStatus& s = a.left();
    if (s.state == SsmState::Stopped || s.state == SsmState::Stopping) {
      const double m = p.min_scale;
      const double need =
          protective_distance(p, s.human_speed, m * s.command_speed, m * s.command_stop_time).S_p + p.resume_margin_m;
      if (s.separation >= need && !std::isfinite(clear_since)) clear_since = a.t;
      if (s.separation < need) clear_since = kNaN;
    } else {
      r.resumed = true;
      r.clear_to_resume = a.t - clear_since;
      EXPECT_GT(s.scale, 0.0);
      EXPECT_LE(s.scale, p.scale_rate_per_s * a.dt + 1e-12);  // rising from 0 at scale_rate_per_s
      break;
    }
  }
  for (int k = 0; k < 1000; ++k) a.cycle(-v_in);
  EXPECT_GT(a.left().scale, 0.5) << "the arm speeds up again as the sphere goes";
  return r;
}

TEST(Ssm, ApproachingSphereScalesThenStopsTheArmWithinSsAndItResumes) {
  // The measured speed (1 m/s, the sphere's own) as v_h: S_p shrinks continuously and the scale
  // can follow it down at the deceleration limit until it falls below min_scale.
  const ApproachResult r = run_approach(HumanSpeed::Measured, true);
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.reason, StopReason::Separation);
  EXPECT_GE(r.worst_margin, -1e-3) << "separation fell below S_p while the arm moved";
  EXPECT_GT(r.stop_predicted, 0.0);
  EXPECT_LE(r.stop_path, r.stop_predicted + 1e-3) << "the nearest point travelled beyond the S_s predicted";
  ASSERT_TRUE(r.resumed);
  EXPECT_NEAR(r.clear_to_resume, 0.5, 0.002);
}

TEST(Ssm, IsoSpeedStepAtHalfAMetreIsAProtectiveStop) {
  // The default (Max) mode: v_h jumps from 1.6 to 2.0 m/s as the separation reaches 0.5 m, S_p
  // with it by 0.4 (T_r + T_s), faster than the deceleration limits let the scale follow: the
  // arm, scaled until then with S_p <= separation, stops there within its S_s. (During that
  // stop the separation is below the new S_p, by up to 0.4 (T_r + s T_s1), 8 cm here: the
  // sphere's real 1 m/s is what keeps it safe.)
  const ApproachResult r = run_approach(HumanSpeed::Max, false);
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.reason, StopReason::Separation);
  EXPECT_GE(r.worst_margin, -1e-3);
  EXPECT_LE(r.stop_path, r.stop_predicted + 1e-3);
  ASSERT_TRUE(r.resumed);
  EXPECT_NEAR(r.clear_to_resume, 0.5, 0.002);
}

TEST(Ssm, StopFromFullSpeedStaysWithinTheSsPredicted) {
  // Perception lost while the arm turns at full speed towards a sphere 2 m away (free): the stop
  // ramps the scale from 1 to 0 in T_s1 = 0.2 s; its nearest point travels at most S_s.
  Approach a(SsmParams{});
  for (int k = 0; k < 100; ++k) a.cycle(Vec3::Zero());
  ASSERT_EQ(a.left().state, SsmState::Free);
  a.health = PerceptionHealth::Lost;
  a.cycle(Vec3::Zero());
  // Follow the point nearest the sphere when the stop began, from the configuration before it.
  const double predicted = a.left().stop_distance;
  const int stop_link = a.left().link;
  a.q -= a.u * a.dt;
  a.state.set_q(a.q);
  const Vec3 p0_L = a.state.link_pose(stop_link).inverse() * a.left().point;
  Vec3 last = a.point(stop_link, p0_L);
  a.q += a.u * a.dt;
  double path = 0.0;
  for (int k = 0; k < 1000 && a.left().state != SsmState::Stopped; ++k) {
    const Vec3 p = a.point(stop_link, p0_L);
    path += (p - last).norm();
    last = p;
    a.cycle(Vec3::Zero());
  }
  path += (a.point(stop_link, p0_L) - last).norm();
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  EXPECT_EQ(a.left().stop_scale, 1.0);
  // S_s = v_r1 T_s1 / 2 with T_s1 = 1 rad/s / 5 rad/s^2 = 0.2 s
  EXPECT_NEAR(predicted, 0.5 * a.left().command_speed * 0.2, 2e-3);
  EXPECT_GT(path, 0.9 * predicted);
  EXPECT_LE(path, predicted + 1e-3);
  std::printf("stop from full speed: path %.5f m of S_s %.5f m\n", path, predicted);
}

TEST(Ssm, StalePerceptionCapsTheScaleThenStops) {
  Approach a(SsmParams{});  // joint 5 rad/s^2: T_s1 = 1 / 5 = 0.2 s
  a.has_obstacle = false;   // nothing perceived: separation +inf
  for (int k = 0; k < 100; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Free);
  EXPECT_EQ(a.left().scale, 1.0);
  EXPECT_EQ(a.left().separation, kInf);
  EXPECT_EQ(a.u[0], 1.0);
  a.health = PerceptionHealth::Stale;
  // Down to stale_scale = 0.25 at the deceleration limit, dt / T_s1 = 0.005 a cycle: 150 cycles.
  for (int k = 0; k < 100; ++k) a.cycle(Vec3::Zero());
  EXPECT_NEAR(a.left().scale, 0.5, 1e-9);
  for (int k = 0; k < 100; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Scaled);
  EXPECT_NEAR(a.left().scale, 0.25, 1e-12);
  EXPECT_NEAR(a.u[0], 0.25, 1e-12);
  // Stale for longer than stale_stop_after_s = 0.3 s: a protective stop, at the joint limit.
  int k = 200;
  while (a.left().state == SsmState::Scaled && k < 1000) {
    a.cycle(Vec3::Zero());
    ++k;
  }
  EXPECT_EQ(k, 301);
  EXPECT_EQ(a.left().state, SsmState::Stopping);
  EXPECT_EQ(a.left().stop_reason, StopReason::StalePerception);
  EXPECT_EQ(a.left().stops, 1);
  EXPECT_NEAR(a.left().scale, 0.25 - 0.005, 1e-9);
  for (int i = 0; i < 49; ++i) a.cycle(Vec3::Zero());  // 0.25 at 5 / s: 50 cycles
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  EXPECT_EQ(a.u[0], 0.0);
  EXPECT_NEAR(a.left().time_scaled_s, 0.300, 1e-9);
  EXPECT_NEAR(a.left().time_stopped_s, 0.050, 1e-9);
  // Fresh again: resumes after resume_after_s = 0.5 s.
  a.health = PerceptionHealth::Fresh;
  for (int i = 0; i < 499; ++i) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Scaled);
  EXPECT_NEAR(a.left().scale, 0.002, 1e-12);  // scale_rate_per_s * dt
  for (int i = 0; i < 500; ++i) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Free);
  EXPECT_EQ(a.left().stop_reason, StopReason::StalePerception);  // the last stop's
  a.monitor->reset();
  EXPECT_EQ(a.left().stops, 0);
  EXPECT_EQ(a.left().stop_reason, StopReason::None);
}

TEST(Ssm, LostPerceptionStopsAtOnceAndHolds) {
  Approach a(SsmParams{});
  a.has_obstacle = false;
  for (int k = 0; k < 100; ++k) a.cycle(Vec3::Zero());
  a.health = PerceptionHealth::Lost;
  a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopping);
  EXPECT_EQ(a.left().stop_reason, StopReason::PerceptionLost);
  EXPECT_NEAR(a.left().scale, 1.0 - 0.005, 1e-12);  // ds/dt = -1 / T_s1 = -5 / s
  EXPECT_NEAR(a.left().stop_distance, 0.5 * a.left().command_speed * 0.2, 1e-12);  // S_s = v_r T_s / 2
  for (int k = 0; k < 199; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  // The right arm has no command: it stops at once.
  EXPECT_EQ(a.monitor->status(1).state, SsmState::Stopped);
  EXPECT_EQ(a.monitor->status(1).stops, 1);
  for (int k = 0; k < 2000; ++k) a.cycle(Vec3::Zero());  // separation +inf, but still lost
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  EXPECT_EQ(a.u.norm(), 0.0);
  a.health = PerceptionHealth::Stale;  // resuming needs Fresh perception
  for (int k = 0; k < 1000; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  EXPECT_EQ(a.left().stops, 1);
  a.health = PerceptionHealth::Fresh;
  for (int k = 0; k < 500; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Scaled);
  EXPECT_NEAR(a.left().time_stopped_s, 0.2 + 2.0 + 1.0 + 0.499, 1e-6);
}

// Velocity dampers that gave way (the controller's QP needed its slack: obstacles on either
// side of the left flange, nearer than ds) are a protective stop of the left arm only, held
// until they hold again; with stop_on_infeasible = false they are only counted.
TEST(Ssm, DampersThatGaveWayStopTheirRobotOnly) {
  ControllerParams c;
  c.avoidance = AvoidanceMethod::Damper;
  Approach a(SsmParams{}, c);
  a.has_obstacle = false;
  Controller& ctl = a.channel.controller();
  const int tool = a.model->tree.find_link("left_tool"), link7 = a.model->tree.find_link("left_link_7");
  AvoidSpec spec;
  spec.name = "avoid";
  spec.links = {tool, link7};
  spec.d0 = 0.3;
  spec.ds = 0.1;
  ctl.add_avoidance(spec);
  AvoidInput in[2];
  a.state.set_q(a.q);
  const Vec3 p_link = a.state.link_pose(tool).translation();
  for (int k = 0; k < 2; ++k) {
    in[k].link = k == 0 ? tool : link7;
    in[k].distance = 0.05;
    in[k].link_point = p_link;
    in[k].away = Vec3(k == 0 ? 1.0 : -1.0, 0.0, 0.0);
  }
  for (int k = 0; k < 50; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Free);
  ctl.update(0.0, a.q, a.state.kinematics(), in);
  ASSERT_TRUE(ctl.damper_report().infeasible);
  a.given_way = ctl.damper_given_way();  // the controller's flags, as the twin's step passes them
  a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopping);
  EXPECT_EQ(a.left().stop_reason, StopReason::AvoidanceInfeasible);
  EXPECT_EQ(std::string(stop_reason_name(a.left().stop_reason)), "avoidance infeasible");
  EXPECT_EQ(a.monitor->status(1).state, SsmState::Free) << "the right arm's dampers held";
  EXPECT_EQ(a.monitor->status(1).stops, 0);
  // Still infeasible: held, even with the separation clear, well past resume_after.
  for (int k = 0; k < 1500; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  EXPECT_EQ(a.left().stops, 1);
  EXPECT_NEAR(a.left().time_infeasible_s, 1.501, 1e-9);
  // One obstacle beyond ds: the dampers hold again, and it resumes after resume_after.
  in[0].distance = 0.2;
  ctl.update(0.001, a.q, a.state.kinematics(), std::span<const AvoidInput>(in, 1));
  ASSERT_FALSE(ctl.damper_report().infeasible);
  for (int k = 0; k < 499; ++k) a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Stopped);
  a.cycle(Vec3::Zero());
  EXPECT_EQ(a.left().state, SsmState::Scaled);
  EXPECT_NEAR(a.left().time_infeasible_s, 1.501, 1e-9);
  // Counted, not stopped, without stop_on_infeasible.
  SsmParams off;
  off.stop_on_infeasible = false;
  Approach b(off, c);
  b.has_obstacle = false;
  b.channel.controller().add_avoidance(spec);
  in[0].distance = 0.05;
  b.channel.controller().update(0.0, b.q, b.state.kinematics(), in);
  ASSERT_TRUE(b.channel.controller().damper_report().infeasible);
  b.given_way = b.channel.controller().damper_given_way();
  for (int k = 0; k < 100; ++k) b.cycle(Vec3::Zero());
  EXPECT_EQ(b.left().state, SsmState::Free);
  EXPECT_EQ(b.left().stops, 0);
  EXPECT_NEAR(b.left().time_infeasible_s, 0.1, 1e-9);
}

TEST(Ssm, ExtraLatencyAndMeasuredSpeedEnterSp) {
  SsmParams p;
  p.human_speed = HumanSpeed::Measured;
  Approach a(p);
  a.cycle(Vec3(0.0, -1.5, 0.0));  // measured 1.5 m/s
  const SsmStatus s = a.left();
  EXPECT_EQ(s.human_speed, 1.5);
  EXPECT_GE(s.obstacle, 0);
  EXPECT_NEAR(s.terms.S_p, protective_distance(p, 1.5, s.robot_speed, s.stop_time).S_p, 1e-12);
  a.monitor->reset();
  a.u = a.command;
  a.monitor->apply(a.t, a.dt, a.model->tree, a.state.kinematics(), a.channel.inputs(), a.speeds, PerceptionHealth::Fresh,
                   0.2, a.u);
  EXPECT_NEAR(a.left().terms.S_p, protective_distance(p, 1.5, a.left().robot_speed, a.left().stop_time, 0.2).S_p, 1e-12);
  EXPECT_EQ(test::error_of([&] {
              a.monitor->apply(a.t, 0.0, a.model->tree, a.state.kinematics(), a.channel.inputs(), a.speeds,
                               PerceptionHealth::Fresh, 0.0, a.u);
            }),
            "ssm: the control cycle dt must be a finite number > 0, got 0");
}

// The twin's step runs the monitor in its own stage after control, on the controller's command.
TEST(Ssm, TwinStepTimesTheSafetyStageAndScalesTheCommand) {
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  twin::Twin tw(model);
  tw.state().set_q(test::home_q());
  auto channel = std::make_shared<twin::ControlChannel>(model, ControllerParams{});
  PoseTaskSpec reach;
  reach.name = "reach";
  reach.link = model->tree.find_link("left_tool");
  Pose goal = tw.state().link_pose(reach.link);
  goal.translation() += Vec3(0.0, 0.4, 0.0);
  reach.reference = FixedPose{goal};
  channel->controller().add_pose_task(reach);
  channel->set_safety(SsmParams{});
  ASSERT_NE(channel->safety(), nullptr);
  twin::ControlSetup setup;
  setup.source = twin::ControlSetup::Source::Known;
  tw.attach_controller(channel, setup);
  const geometry::Volume sphere = geometry::Volume::sphere(goal.translation() + Vec3(0.0, 0.15, 0.0), 0.1);
  tw.set_obstacles(std::span<const geometry::Volume>(&sphere, 1));
  const double speeds[] = {0.5};
  tw.set_safety_inputs({speeds, PerceptionHealth::Fresh, 0.0});
  for (int k = 0; k < 3000; ++k) twin::step(*model, tw);
  const auto& timings = tw.state().timings();
  EXPECT_EQ(timings[static_cast<std::size_t>(Stage::Safety)].count, 3000);
  EXPECT_EQ(kStageNames[static_cast<std::size_t>(Stage::Safety)], "safety");
  EXPECT_EQ(kStageNames[static_cast<std::size_t>(Stage::Control) + 1], "safety");
  const SsmStatus& s = channel->safety()->status(0);
  EXPECT_EQ(s.obstacle, 0);
  EXPECT_EQ(s.human_speed, s.separation <= 0.5 ? 2.0 : 1.6);  // Max: max(0.5 measured, ISO)
  EXPECT_GT(s.time_scaled_s + s.time_stopped_s, 0.0) << "the arm reaching towards the sphere was never slowed";
  EXPECT_GE(s.separation, s.terms.S_p - 1e-3);
  // What was commanded is the scaled command.
  EXPECT_NEAR((tw.state().u() - channel->u()).norm(), 0.0, 1e-12);
  // Attaching it anew resets the monitor; without one the stage is not run.
  tw.attach_controller(nullptr, setup);
  tw.attach_controller(channel, setup);
  EXPECT_EQ(channel->safety()->status(0).stops, 0);
  EXPECT_EQ(channel->safety()->status(0).time_scaled_s, 0.0);
  channel->set_safety(std::nullopt);
  EXPECT_EQ(channel->safety(), nullptr);
  twin::step(*model, tw);
  EXPECT_EQ(timings[static_cast<std::size_t>(Stage::Safety)].count, 3000);
}

// The error of running `code` as a scene ("" when it ran).
std::string scene_error(const std::string& code) { return test::run_scene(code); }

const std::string kCell = R"(local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
local model = tg.compile()
local sim = model:new_state()
local ctl = tg.controller(model)
ctl:pose_task{ name = "track", link = "left_tool", reference = { kind = "fixed", xyz = { 0.5, 0.7, 1.2 } } }
)";

TEST(Ssm, LuaAttachWithSsmAndReadTheStatus) {
  EXPECT_EQ(scene_error(kCell + R"(
sim:attach_controller(ctl, { obstacles = "known" })
assert(sim:safety() == nil)
sim:attach_controller(ctl, { ssm = true })
sim:set_obstacles({ { points = { { 0.5, 0.8, 1.2 } }, radius = 0.1 } })
sim:step(200)
local s = sim:safety()
assert(s.left and s.right, "a status per robot")
local l = s.left
for _, k in ipairs({ "protective_distance", "separation", "human_speed", "robot_speed", "scale", "time_scaled_s",
                     "time_stopped_s", "stops" }) do
  assert(type(l[k]) == "number", k)
end
assert(l.state == "free" or l.state == "scaled" or l.state == "stopping" or l.state == "stopped", l.state)
assert(type(l.stop_reason) == "string")
assert(math.abs(l.terms.C - 0.1) < 1e-12 and math.abs(l.terms.Z_d - 0.05) < 1e-12 and math.abs(l.terms.Z_r - 0.01) < 1e-12)
local sum = l.terms.S_h + l.terms.S_r + l.terms.S_s + l.terms.C + l.terms.Z_d + l.terms.Z_r
assert(math.abs(sum - l.protective_distance) < 1e-12)
assert(l.separation < 1.0, "the sphere is seen: " .. l.separation)
sim:attach_controller(ctl, { ssm = { human_speed = "iso", joint_decel = 3, reaction_time = 0.2, intrusion = 0.2,
  perception_uncertainty = 0.1, robot_uncertainty = 0.02, scale_rate = 1, min_scale = 0.1, resume_margin = 0.1,
  resume_after = 1, stale_scale = 0.5, stale_stop_after = 0.2, stop_on_infeasible = false } })
sim:step(1)
l = sim:safety().left
assert(l.time_infeasible_s == 0, "the field has no dampers to give way")
assert(math.abs(l.terms.C - 0.2) < 1e-12 and math.abs(l.terms.Z_r - 0.02) < 1e-12)
sim:attach_controller(ctl, { ssm = false })
assert(sim:safety() == nil)
)"),
            "");
}

TEST(Ssm, LuaSsmOptionErrorsNameTheField) {
  auto message = [](const std::string& line) {
    const std::string e = scene_error(kCell + line + "\n");
    const std::size_t p = e.find("scene.lua:7: ");
    return p == std::string::npos ? e : e.substr(p + 13, e.find('\n', p) - p - 13);
  };
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { reaction = 0.1 } })"),
            "sim:attach_controller ssm: unknown option 'reaction' (known: reaction_time, intrusion, perception_uncertainty, "
            "robot_uncertainty, human_speed, joint_decel, scale_rate, min_scale, resume_margin, resume_after, stale_scale, "
            "stale_stop_after, stop_on_infeasible)");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { reaction_time = -1 } })"),
            "ssm: reaction_time_s must be between 0 and 10 s, got -1");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { min_scale = 2 } })"), "ssm: min_scale must be between 0 and 1, got 2");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { human_speed = 'slow' } })"),
            "ssm: human_speed must be \"iso\" (ISO 13855: 2.0 m/s within 0.5 m, else 1.6), \"measured\" (the tracked "
            "speed) or \"max\" (the larger of the two), got 'slow'");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { joint_decel = { 1, 2, 3 } } })"),
            "ssm: joint_decel has 3 values; the model has 14 joints (give one per generalized coordinate, or none for 5 "
            "rad/s^2 each)");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { joint_decel = -2 } })"),
            "ssm: joint_decel[0] must be > 0 and <= 1000 rad/s^2, got -2");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { joint_decel = 'fast' } })"),
            "sim:attach_controller ssm: field 'joint_decel' must be a number or a list of one number per joint (rad/s^2)");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = 3 })"),
            "sim:attach_controller: field 'ssm' must be true, false or a table of options, got number");
  EXPECT_EQ(message("sim:attach_controller(ctl, { ssm = { scale_rate = 'x' } })"),
            "sim:attach_controller ssm: field 'scale_rate' must be a number, got string");
}

}  // namespace
}  // namespace tg::control
