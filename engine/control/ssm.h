#pragma once
// Speed and separation monitoring (ISO/TS 15066:2016 clause 5.5.4), a safety layer after the
// controller: per robot, the separation from the nearest perceived obstacle (a person) must stay
// at least the protective separation distance
//
//   S_p = S_h + S_r + S_s + C + Z_d + Z_r
//   S_h = v_h (T_r + T_s)          the person walks on during the reaction and the stop
//   S_r = v_r T_r                  the robot moves on at its speed during the reaction
//   S_s = v_r T_s / 2              the robot stops at constant deceleration along its path
//   T_s = max_i |qd_i| / a_i       over that robot's joints (qd: the command, a: joint_decel)
//
// with T_r the reaction time (plus any extra latency of a late sensor), C the intrusion
// distance, Z_d and Z_r the position uncertainties of the person and the robot, v_r the speed of
// the robot's point nearest the obstacle under the command (J_p(x_a) qd, the linear rows of
// model::point_jacobian) and v_h the person's speed:
//   Iso:      v_h = 2.0 m/s when the separation is at most 0.5 m, else 1.6 m/s (ISO 13855)
//   Measured: the tracked speed of the obstacle (unknown: the Iso value)
//   Max:      max(measured, Iso)
//
// Scaling the command by s in [0, 1] scales v_r and T_s by s (subscript 1: the unscaled
// command), so
//   S_p(s) = A + B s + Q s^2,  A = v_h T_r + C + Z_d + Z_r,  B = v_h T_s1 + v_r1 T_r,
//                              Q = v_r1 T_s1 / 2
// and the largest safe scale for a separation d is, with B, Q >= 0 (S_p grows with s),
//   s* = 1                                    when S_p(1) <= d
//   s* = 2 (d - A) / (B + sqrt(B^2 + 4 Q (d - A)))   (the root of S_p(s) = d) when A <= d < S_p(1)
//   s* = 0                                    when A > d (even a stopped robot is too close).
//
// Scale dynamics (per robot, one call per control cycle of length dt): the target scale is s*,
// capped at stale_scale while perception is Stale. A decrease is followed at most at the joint
// deceleration limits, |d(s qd_i)/dt| <= a_i, i.e. ds/dt >= -1/T_s1; an increase at most at
// scale_rate_per_s. A protective stop (state Stopping) begins when the decrease is not fast
// enough to keep S_p(s) <= d, when s* < min_scale, when perception is Lost, or when it has been
// Stale for longer than stale_stop_after_s; the scale then ramps to 0 at ds/dt = -1/T_s1 of the
// command when the stop began (the applied command stops within s0 T_s1 at the deceleration
// limits), and the robot is Stopped (u = 0). It resumes (from s = 0, rising at scale_rate_per_s)
// once the separation has stayed >= S_p(min_scale) + resume_margin_m for resume_after_s with
// Fresh perception. No obstacle perceived: the separation is +inf (Stale and Lost still apply).
// With the velocity-damper avoidance, a cycle whose dampers could not all be met (the QP's
// slack gave way: a person too near on every side) is a protective stop of every robot owning
// one of the links that gave way (stop_on_infeasible), and resuming waits until they hold again.
// Nothing is allocated per cycle.
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "control/controller.h"
#include "control/health.h"
#include "model/kinematic_tree.h"

namespace tg::control {

// Upper bounds of the parameters (validate() and the Lua options share them).
constexpr double kSsmMaxTime = 10.0;      // s: reaction, resume and stale times
constexpr double kSsmMaxDistance = 5.0;   // m: C, Z_d, Z_r, margins
constexpr double kSsmMaxSpeed = 10.0;     // m/s: the ISO human speeds
constexpr double kSsmMaxRate = 1000.0;    // 1/s and rad/s^2: scale rate, joint decelerations

enum class HumanSpeed { Iso, Measured, Max };
const char* human_speed_name(HumanSpeed mode);
// "iso", "measured" or "max"; tg::Error listing them for anything else.
HumanSpeed parse_human_speed(const std::string& name);

struct SsmParams {
  // T_r: one 30 Hz frame (33 ms), perception and distance (about 50 ms) and a control cycle.
  double reaction_time_s = 0.1;
  double intrusion_m = 0.10;               // C: reach of a hand or arm past the perceived volume
  double perception_uncertainty_m = 0.05;  // Z_d: of the perceived person
  double robot_uncertainty_m = 0.01;       // Z_r: of the robot's position
  HumanSpeed human_speed = HumanSpeed::Max;
  double iso_speed_far = 1.6;   // m/s beyond iso_near_m (ISO 13855)
  double iso_speed_near = 2.0;  // m/s at a separation of at most iso_near_m
  double iso_near_m = 0.5;
  // a_i in rad/s^2 per generalized coordinate (empty: 5 for every joint). KUKA does not publish
  // the iiwa's braking decelerations; 5 rad/s^2 stops a joint from its speed limit (at most
  // 2.3 rad/s on the iiwa 14) in under 0.5 s.
  std::vector<double> joint_decel;
  double scale_rate_per_s = 2.0;  // fastest increase of the scale when resuming or relaxing
  double min_scale = 0.05;        // a needed scale below this is a protective stop
  double resume_margin_m = 0.05;  // the separation must exceed S_p(min_scale) by this ...
  double resume_after_s = 0.5;    // ... for this long (and perception be Fresh) to resume
  double stale_scale = 0.25;      // speed cap while perception is Stale
  double stale_stop_after_s = 0.3;  // Stale for longer than this: protective stop
  bool stop_on_infeasible = true;   // dampers that gave way (Controller::damper_given_way): stop
};
constexpr double kDefaultJointDecel = 5.0;  // rad/s^2
// tg::Error naming the field and its valid range for NaN, negative or out-of-range values.
void validate(const SsmParams& p);

struct SsmTerms {
  double S_h = 0.0, S_r = 0.0, S_s = 0.0, C = 0.0, Z_d = 0.0, Z_r = 0.0;
  double S_p = 0.0;  // their sum
};

// v_h of the parameters' mode for a separation and a measured speed (NaN or negative: unknown).
double human_speed(const SsmParams& p, double separation, double measured);
// S_p and its terms for speeds v_h, v_r (m/s) and a stopping time T_s (s); T_r is the
// parameters' reaction time plus extra_latency_s.
SsmTerms protective_distance(const SsmParams& p, double v_h, double v_r, double T_s, double extra_latency_s = 0.0);
// s* above: the largest s in [0, 1] with S_p(s) <= separation for the unscaled v_r1 and T_s1.
double max_safe_scale(const SsmParams& p, double v_h, double v_r1, double T_s1, double separation,
                      double extra_latency_s = 0.0);

enum class SsmState { Free, Scaled, Stopping, Stopped };
const char* ssm_state_name(SsmState state);  // "free", "scaled", "stopping", "stopped"
enum class StopReason { None, Separation, StalePerception, PerceptionLost, AvoidanceInfeasible };
// "", "separation", "stale perception", "perception lost", "avoidance infeasible"
const char* stop_reason_name(StopReason reason);

// One robot of the monitored model: its generalized coordinates [q_offset, q_offset + dof) and
// the links whose distances count (world::moving_links).
struct SsmRobot {
  std::string name;
  int q_offset = 0, dof = 0;
  std::vector<int> links;
};

// The monitor's view of one robot after a cycle.
struct SsmStatus {
  SsmTerms terms;  // at the applied scale; terms.S_p is the protective separation distance
  double separation = std::numeric_limits<double>::infinity();  // to the nearest obstacle
  int link = -1, obstacle = -1;  // where it is (-1: no obstacle perceived)
  Vec3 point = Vec3::Zero();     // x_a: the robot's point nearest the obstacle (world)
  double human_speed = 0.0;      // v_h
  double command_speed = 0.0;    // v_r1 of the unscaled command
  double command_stop_time = 0.0;  // T_s1 of the unscaled command
  double robot_speed = 0.0;      // v_r after scaling
  double stop_time = 0.0;        // T_s after scaling
  double target_scale = 1.0;     // s*, capped while Stale
  double scale = 1.0;            // applied
  SsmState state = SsmState::Free;
  StopReason stop_reason = StopReason::None;  // of the last protective stop
  // The last protective stop: when it began, the scale then and the S_s predicted for it.
  double stop_began_t = std::numeric_limits<double>::quiet_NaN();
  double stop_scale = 0.0, stop_distance = 0.0;
  double time_scaled_s = 0.0;   // s < 1 while Free/Scaled
  double time_stopped_s = 0.0;  // Stopping or Stopped
  double time_infeasible_s = 0.0;  // cycles whose dampers on this robot's links gave way
  long long stops = 0;          // protective stops begun
};

class SpeedSeparationMonitor {
 public:
  // tg::Error for invalid parameters, overlapping or out-of-range robot ranges, or a
  // joint_decel list of another length than `dof`.
  SpeedSeparationMonitor(const SsmParams& params, std::vector<SsmRobot> robots, int dof);

  // One control cycle at time t (length dt): scales each robot's part of u in place. `inputs`
  // are the distance inputs the controller used; obstacle_speeds[k] is the measured speed of
  // obstacle k of the inputs (empty or NaN: unknown); extra_latency_s adds to T_r; given_way
  // holds per tree link whether its velocity damper gave way this cycle
  // (Controller::damper_given_way; empty: none did).
  void apply(double t, double dt, const model::KinematicTree& tree, const model::KinematicsData& kin,
             std::span<const AvoidInput> inputs, std::span<const double> obstacle_speeds, PerceptionHealth health,
             double extra_latency_s, VecX& u, std::span<const char> given_way = {});
  // A new episode: every robot Free at scale 1, counters at 0.
  void reset();

  const SsmParams& params() const { return params_; }
  int robot_count() const { return static_cast<int>(robots_.size()); }
  const SsmRobot& robot(int r) const { return robots_[static_cast<std::size_t>(r)]; }
  const SsmStatus& status(int r) const { return status_[static_cast<std::size_t>(r)]; }
  int find_robot(const std::string& name) const;  // -1 when absent

 private:
  struct Track {
    double stale_for = 0.0;   // consecutive Stale time
    double clear_for = 0.0;   // time the resume condition has held
    double stop_rate = 0.0;   // ds/dt of the running stop (1/T_s1 when it began; inf: at once)
  };
  void stop(int r, double t, StopReason why, double T_s1, double v_r1);

  SsmParams params_;
  std::vector<SsmRobot> robots_;
  int dof_;
  VecX decel_;                 // a_i per generalized coordinate
  std::vector<int> link_robot_;  // per tree link: the robot whose distances it gives, -1 none
  std::vector<SsmStatus> status_;
  std::vector<Track> track_;
  Mat6X J_;
};

}  // namespace tg::control
