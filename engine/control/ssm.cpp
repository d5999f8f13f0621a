#include "control/ssm.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace tg::control {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// "ssm: FIELD must be between LO and HI UNIT, got V" (lo excluded when lo_open).
void check_range(const std::string& field, double v, double lo, double hi, const char* unit, bool lo_open = false) {
  const bool ok = (lo_open ? v > lo : v >= lo) && v <= hi;  // false for NaN
  if (ok) return;
  const std::string range = lo_open ? "> " + number_text(lo) + " and <= " + number_text(hi)
                                    : "between " + number_text(lo) + " and " + number_text(hi);
  throw Error("ssm: " + field + " must be " + range + (*unit ? std::string(" ") + unit : "") + ", got " + number_text(v));
}

double quadratic(double A, double B, double Q, double s) { return A + (B + Q * s) * s; }

}  // namespace

const char* human_speed_name(HumanSpeed mode) {
  switch (mode) {
    case HumanSpeed::Iso: return "iso";
    case HumanSpeed::Measured: return "measured";
    case HumanSpeed::Max: return "max";
  }
  return "?";
}

HumanSpeed parse_human_speed(const std::string& name) {
  if (name == "iso") return HumanSpeed::Iso;
  if (name == "measured") return HumanSpeed::Measured;
  if (name == "max") return HumanSpeed::Max;
  throw Error("ssm: human_speed must be \"iso\" (ISO 13855: 2.0 m/s within 0.5 m, else 1.6), \"measured\" (the "
              "tracked speed) or \"max\" (the larger of the two), got '" + name + "'");
}

const char* ssm_state_name(SsmState state) {
  switch (state) {
    case SsmState::Free: return "free";
    case SsmState::Scaled: return "scaled";
    case SsmState::Stopping: return "stopping";
    case SsmState::Stopped: return "stopped";
  }
  return "?";
}

const char* stop_reason_name(StopReason reason) {
  switch (reason) {
    case StopReason::None: return "";
    case StopReason::Separation: return "separation";
    case StopReason::StalePerception: return "stale perception";
    case StopReason::PerceptionLost: return "perception lost";
    case StopReason::AvoidanceInfeasible: return "avoidance infeasible";
  }
  return "?";
}

void validate(const SsmParams& p) {
  check_range("reaction_time_s", p.reaction_time_s, 0.0, kSsmMaxTime, "s");
  check_range("intrusion_m", p.intrusion_m, 0.0, kSsmMaxDistance, "m");
  check_range("perception_uncertainty_m", p.perception_uncertainty_m, 0.0, kSsmMaxDistance, "m");
  check_range("robot_uncertainty_m", p.robot_uncertainty_m, 0.0, kSsmMaxDistance, "m");
  if (p.human_speed != HumanSpeed::Iso && p.human_speed != HumanSpeed::Measured && p.human_speed != HumanSpeed::Max)
    throw Error("ssm: human_speed must be Iso, Measured or Max");
  check_range("iso_speed_far", p.iso_speed_far, 0.0, kSsmMaxSpeed, "m/s", true);
  check_range("iso_speed_near", p.iso_speed_near, 0.0, kSsmMaxSpeed, "m/s", true);
  check_range("iso_near_m", p.iso_near_m, 0.0, kSsmMaxDistance, "m");
  for (std::size_t i = 0; i < p.joint_decel.size(); ++i)
    check_range("joint_decel[" + std::to_string(i) + "]", p.joint_decel[i], 0.0, kSsmMaxRate, "rad/s^2", true);
  check_range("scale_rate_per_s", p.scale_rate_per_s, 0.0, kSsmMaxRate, "1/s", true);
  check_range("min_scale", p.min_scale, 0.0, 1.0, "");
  check_range("resume_margin_m", p.resume_margin_m, 0.0, kSsmMaxDistance, "m");
  check_range("resume_after_s", p.resume_after_s, 0.0, kSsmMaxTime, "s");
  check_range("stale_scale", p.stale_scale, 0.0, 1.0, "");
  check_range("stale_stop_after_s", p.stale_stop_after_s, 0.0, kSsmMaxTime, "s");
}

double human_speed(const SsmParams& p, double separation, double measured) {
  const double iso = separation <= p.iso_near_m ? p.iso_speed_near : p.iso_speed_far;
  const bool known = std::isfinite(measured) && measured >= 0.0;
  switch (p.human_speed) {
    case HumanSpeed::Iso: return iso;
    case HumanSpeed::Measured: return known ? measured : iso;
    case HumanSpeed::Max: return known ? std::max(measured, iso) : iso;
  }
  return iso;
}

SsmTerms protective_distance(const SsmParams& p, double v_h, double v_r, double T_s, double extra_latency_s) {
  const double T_r = p.reaction_time_s + extra_latency_s;
  SsmTerms t;
  t.S_h = v_h * (T_r + T_s);
  t.S_r = v_r * T_r;
  t.S_s = 0.5 * v_r * T_s;
  t.C = p.intrusion_m;
  t.Z_d = p.perception_uncertainty_m;
  t.Z_r = p.robot_uncertainty_m;
  t.S_p = t.S_h + t.S_r + t.S_s + t.C + t.Z_d + t.Z_r;
  return t;
}

double max_safe_scale(const SsmParams& p, double v_h, double v_r1, double T_s1, double separation,
                      double extra_latency_s) {
  const double T_r = p.reaction_time_s + extra_latency_s;
  const double A = v_h * T_r + p.intrusion_m + p.perception_uncertainty_m + p.robot_uncertainty_m;
  const double B = v_h * T_s1 + v_r1 * T_r;
  const double Q = 0.5 * v_r1 * T_s1;
  if (!(A <= separation)) return 0.0;  // NaN separation too
  if (quadratic(A, B, Q, 1.0) <= separation) return 1.0;
  // The root of Q s^2 + B s - (d - A) = 0 in the form that stays exact as Q -> 0.
  const double e = separation - A;
  const double s = 2.0 * e / (B + std::sqrt(B * B + 4.0 * Q * e));
  return std::clamp(s, 0.0, 1.0);
}

SpeedSeparationMonitor::SpeedSeparationMonitor(const SsmParams& params, std::vector<SsmRobot> robots, int dof)
    : params_(params), robots_(std::move(robots)), dof_(dof) {
  validate(params_);
  if (dof_ < 0) throw Error("ssm: the model's dof must be >= 0");
  if (!params_.joint_decel.empty() && static_cast<int>(params_.joint_decel.size()) != dof_)
    throw Error("ssm: joint_decel has " + std::to_string(params_.joint_decel.size()) + " values; the model has " +
                std::to_string(dof_) + " joints (give one per generalized coordinate, or none for " +
                number_text(kDefaultJointDecel) + " rad/s^2 each)");
  decel_ = VecX::Constant(dof_, kDefaultJointDecel);
  for (std::size_t i = 0; i < params_.joint_decel.size(); ++i) decel_[static_cast<Eigen::Index>(i)] = params_.joint_decel[i];
  int max_link = -1;
  std::vector<int> owner(static_cast<std::size_t>(dof_), -1);
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    const SsmRobot& R = robots_[r];
    if (R.q_offset < 0 || R.dof < 0 || R.q_offset + R.dof > dof_)
      throw Error("ssm: robot '" + R.name + "' has joints " + std::to_string(R.q_offset) + ".." +
                  std::to_string(R.q_offset + R.dof - 1) + ", outside the model's 0.." + std::to_string(dof_ - 1));
    for (int i = R.q_offset; i < R.q_offset + R.dof; ++i) {
      if (owner[static_cast<std::size_t>(i)] >= 0)
        throw Error("ssm: robots '" + robots_[static_cast<std::size_t>(owner[static_cast<std::size_t>(i)])].name + "' and '" +
                    R.name + "' share joint " + std::to_string(i));
      owner[static_cast<std::size_t>(i)] = static_cast<int>(r);
    }
    for (int l : R.links) {
      if (l < 0) throw Error("ssm: robot '" + R.name + "' lists a negative link index");
      max_link = std::max(max_link, l);
    }
  }
  link_robot_.assign(static_cast<std::size_t>(max_link + 1), -1);
  for (std::size_t r = 0; r < robots_.size(); ++r)
    for (int l : robots_[r].links) {
      int& o = link_robot_[static_cast<std::size_t>(l)];
      if (o >= 0 && o != static_cast<int>(r))
        throw Error("ssm: link " + std::to_string(l) + " is listed for robots '" + robots_[static_cast<std::size_t>(o)].name +
                    "' and '" + robots_[r].name + "'");
      o = static_cast<int>(r);
    }
  status_.resize(robots_.size());
  track_.resize(robots_.size());
  J_ = Mat6X::Zero(6, dof_);
}

int SpeedSeparationMonitor::find_robot(const std::string& name) const {
  for (std::size_t r = 0; r < robots_.size(); ++r)
    if (robots_[r].name == name) return static_cast<int>(r);
  return -1;
}

void SpeedSeparationMonitor::reset() {
  for (auto& s : status_) s = SsmStatus{};
  for (auto& k : track_) k = Track{};
}

void SpeedSeparationMonitor::stop(int r, double t, StopReason why, double T_s1, double v_r1) {
  SsmStatus& S = status_[static_cast<std::size_t>(r)];
  Track& K = track_[static_cast<std::size_t>(r)];
  S.state = SsmState::Stopping;
  S.stop_reason = why;
  ++S.stops;
  S.stop_began_t = t;
  S.stop_scale = S.scale;
  // S_s of the command being applied: v_r = s0 v_r1, T_s = s0 T_s1.
  S.stop_distance = 0.5 * (S.scale * v_r1) * (S.scale * T_s1);
  K.stop_rate = T_s1 > 0.0 ? 1.0 / T_s1 : kInf;
  K.clear_for = 0.0;
}

void SpeedSeparationMonitor::apply(double t, double dt, const model::KinematicTree& tree, const model::KinematicsData& kin,
                                   std::span<const AvoidInput> inputs, std::span<const double> obstacle_speeds,
                                   PerceptionHealth health, double extra_latency_s, VecX& u,
                                   std::span<const char> given_way) {
  if (!(std::isfinite(dt) && dt > 0.0))
    throw Error("ssm: the control cycle dt must be a finite number > 0, got " + number_text(dt));
  if (!(std::isfinite(extra_latency_s) && extra_latency_s >= 0.0))
    throw Error("ssm: extra_latency_s must be a finite number >= 0, got " + number_text(extra_latency_s));
  if (u.size() != dof_ || tree.dof() != dof_)
    throw Error("ssm: the command has " + std::to_string(u.size()) + " joints and the tree " + std::to_string(tree.dof()) +
                "; the monitor was made for " + std::to_string(dof_));
  if (static_cast<int>(link_robot_.size()) > tree.link_count())
    throw Error("ssm: the robots list link " + std::to_string(link_robot_.size() - 1) + "; the tree has " +
                std::to_string(tree.link_count()) + " links");
  const SsmParams& p = params_;
  const double T_r = p.reaction_time_s + extra_latency_s;
  const double K0 = p.intrusion_m + p.perception_uncertainty_m + p.robot_uncertainty_m;
  const double stale_stop = p.stale_stop_after_s + 1e-9;  // clear of the sum of dt's rounding
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    const SsmRobot& R = robots_[r];
    SsmStatus& S = status_[r];
    Track& K = track_[r];
    auto seg = u.segment(R.q_offset, R.dof);

    // The nearest obstacle of this robot's links (a NaN distance counts as contact).
    int best = -1;
    double d = kInf;
    for (std::size_t k = 0; k < inputs.size(); ++k) {
      const int l = inputs[k].link;
      if (l < 0 || l >= static_cast<int>(link_robot_.size()) || link_robot_[static_cast<std::size_t>(l)] != static_cast<int>(r))
        continue;
      const double dk = std::isnan(inputs[k].distance) ? 0.0 : inputs[k].distance;
      if (best < 0 || dk < d) {
        best = static_cast<int>(k);
        d = dk;
      }
    }

    // The unscaled command: T_s1 and the speed v_r1 of the nearest point.
    double T_s1 = 0.0;
    for (int i = 0; i < R.dof; ++i) T_s1 = std::max(T_s1, std::abs(seg[i]) / decel_[R.q_offset + i]);
    if (!std::isfinite(T_s1)) T_s1 = 0.0;  // a non-finite command is the state's to count and refuse
    double v_r1 = 0.0;
    double measured = std::numeric_limits<double>::quiet_NaN();
    if (best >= 0) {
      const AvoidInput& in = inputs[static_cast<std::size_t>(best)];
      model::point_jacobian(tree, kin, in.link, in.link_point, J_);
      Vec3 v = Vec3::Zero();
      for (int i = 0; i < R.dof; ++i) v += J_.block<3, 1>(0, R.q_offset + i) * seg[i];
      v_r1 = std::isfinite(v.norm()) ? v.norm() : 0.0;
      if (in.obstacle >= 0 && in.obstacle < static_cast<int>(obstacle_speeds.size()))
        measured = obstacle_speeds[static_cast<std::size_t>(in.obstacle)];
    }
    // A velocity damper on one of this robot's links gave way.
    bool infeasible = false;
    for (int l : R.links)
      if (l < static_cast<int>(given_way.size()) && given_way[static_cast<std::size_t>(l)]) infeasible = true;
    if (infeasible) S.time_infeasible_s += dt;
    const bool infeasible_stop = infeasible && p.stop_on_infeasible;
    const double v_h = human_speed(p, d, measured);
    const double A = v_h * T_r + K0, B = v_h * T_s1 + v_r1 * T_r, Q = 0.5 * v_r1 * T_s1;
    const double s_star = max_safe_scale(p, v_h, v_r1, T_s1, d, extra_latency_s);
    const bool stale = health == PerceptionHealth::Stale;
    K.stale_for = stale ? K.stale_for + dt : 0.0;
    const double target = stale ? std::min(s_star, p.stale_scale) : s_star;
    const double prev = S.scale;

    // From a protective stop: resume once the separation has stayed clear long enough.
    if (S.state == SsmState::Stopping || S.state == SsmState::Stopped) {
      const bool clear = health == PerceptionHealth::Fresh && !infeasible_stop &&
                         d >= quadratic(A, B, Q, p.min_scale) + p.resume_margin_m;
      K.clear_for = clear ? K.clear_for + dt : 0.0;
      if (K.clear_for >= p.resume_after_s - 1e-9) {
        S.state = SsmState::Scaled;
        K.clear_for = 0.0;
      }
    }
    if (S.state == SsmState::Free || S.state == SsmState::Scaled) {
      StopReason why = StopReason::None;
      double s_new = prev;
      if (health == PerceptionHealth::Lost) {
        why = StopReason::PerceptionLost;
      } else if (stale && K.stale_for > stale_stop) {
        why = StopReason::StalePerception;
      } else if (infeasible_stop) {
        why = StopReason::AvoidanceInfeasible;
      } else if (s_star < p.min_scale || s_star <= 0.0) {
        why = StopReason::Separation;
      } else if (target < p.min_scale) {
        why = StopReason::StalePerception;  // the Stale cap below min_scale
      } else {
        // Down no faster than the joint deceleration limits: |d(s qd_i)/dt| <= a_i.
        const double max_down = T_s1 > 0.0 ? dt / T_s1 : kInf;
        s_new = target < prev ? std::max(target, prev - max_down) : std::min(target, prev + p.scale_rate_per_s * dt);
        if (quadratic(A, B, Q, s_new) > d + 1e-12 * std::max(1.0, std::abs(d))) why = StopReason::Separation;
      }
      if (why != StopReason::None) {
        stop(static_cast<int>(r), t, why, T_s1, v_r1);
      } else {
        S.scale = s_new;
        S.state = s_new >= 1.0 ? SsmState::Free : SsmState::Scaled;
      }
    }
    if (S.state == SsmState::Stopping) {
      S.scale = std::max(0.0, prev - K.stop_rate * dt);
      if (S.scale <= 0.0) S.state = SsmState::Stopped;
    }
    if (S.state == SsmState::Stopped) S.scale = 0.0;
    seg *= S.scale;

    S.separation = d;
    S.link = best >= 0 ? inputs[static_cast<std::size_t>(best)].link : -1;
    S.obstacle = best >= 0 ? inputs[static_cast<std::size_t>(best)].obstacle : -1;
    if (best >= 0) S.point = inputs[static_cast<std::size_t>(best)].link_point;
    S.human_speed = v_h;
    S.command_speed = v_r1;
    S.command_stop_time = T_s1;
    S.robot_speed = S.scale * v_r1;
    S.stop_time = S.scale * T_s1;
    S.target_scale = target;
    S.terms = protective_distance(p, v_h, S.robot_speed, S.stop_time, extra_latency_s);
    if (S.state == SsmState::Stopping || S.state == SsmState::Stopped)
      S.time_stopped_s += dt;
    else if (S.scale < 1.0)
      S.time_scaled_s += dt;
  }
}

}  // namespace tg::control
