#include "world/human.h"

#include <algorithm>
#include <iterator>
#include <cmath>

#include "core/error.h"

namespace tg::world {
namespace {

// Segment lengths and joint heights as fractions of the body height (Drillis & Contini's
// anthropometric ratios, rounded), for a person standing at the origin facing +x.
constexpr double kPelvisZ = 0.53, kNeckZ = 0.80, kHeadBaseZ = 0.885;
constexpr double kShoulderY = 0.105, kShoulderZ = 0.815;
constexpr double kUpperArm = 0.186, kForearm = 0.146, kHand = 0.07;
constexpr double kHipY = 0.05, kHipZ = 0.50, kThigh = 0.215, kShank = 0.246;
constexpr double kHeadRadius = 0.10;

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

double wrap_angle(double a) { return std::remainder(a, 2.0 * M_PI); }

void check_finite(const Vec3& p, const char* what) {
  if (!p.allFinite()) throw Error(std::string(what) + ": the target has a non-finite coordinate");
}

}  // namespace

const std::array<HumanSegmentDef, kHumanSegments>& human_segments() {
  static const std::array<HumanSegmentDef, kHumanSegments> defs = {{
      {"head", HeadBase, HeadTop, kHeadRadius},
      {"torso", Pelvis, Neck, 0.15},
      {"upper_arm_l", ShoulderL, ElbowL, 0.05},
      {"forearm_l", ElbowL, WristL, 0.045},
      {"hand_l", WristL, HandL, 0.045},
      {"upper_arm_r", ShoulderR, ElbowR, 0.05},
      {"forearm_r", ElbowR, WristR, 0.045},
      {"hand_r", WristR, HandR, 0.045},
      {"thigh_l", HipL, KneeL, 0.075},
      {"shank_l", KneeL, AnkleL, 0.055},
      {"thigh_r", HipR, KneeR, 0.075},
      {"shank_r", KneeR, AnkleR, 0.055},
  }};
  return defs;
}

const char* human_part_name(int segment) {
  if (segment == kHumanBoxSegment) return "box";
  return segment >= 0 && segment < kHumanSegments ? human_segments()[static_cast<std::size_t>(segment)].name : "?";
}

const char* human_point_name(int point) {
  static const char* names[kHumanPoints] = {"pelvis",     "neck",    "head_base", "head_top", "shoulder_l", "elbow_l",
                                            "wrist_l",    "hand_l",  "shoulder_r", "elbow_r", "wrist_r",    "hand_r",
                                            "hip_l",      "knee_l",  "ankle_l",   "hip_r",    "knee_r",     "ankle_r"};
  return point >= 0 && point < kHumanPoints ? names[point] : "?";
}

int find_human_point(const std::string& name) {
  for (int i = 0; i < kHumanPoints; ++i)
    if (name == human_point_name(i)) return i;
  return -1;
}

int parse_arm(const std::string& name) {
  if (name == "left") return 0;
  if (name == "right") return 1;
  throw Error("arm must be 'left' or 'right', got '" + name + "'");
}

double HumanSpec::radius(int segment) const {
  return human_segments()[static_cast<std::size_t>(segment)].radius * height / 1.75;
}

std::array<std::string, kHumanPoints> BvhPlacement::cmu_joints() {
  return {"Hips",          "Neck",      "Head",       "Head_end",   "LeftShoulder", "LeftElbow",
          "LeftWrist",     "LFingers_end", "RightShoulder", "RightElbow", "RightWrist", "RFingers_end",
          "LeftHip",       "LeftKnee",  "LeftAnkle",  "RightHip",   "RightKnee",    "RightAnkle"};
}

HumanMotion::HumanMotion(const HumanSpec& spec) : spec_(spec) {
  initial_.xy = spec.start.head<2>();
  initial_.yaw = spec.heading;
  initial_.present = spec.present;
}

void HumanMotion::place(const Vec3& xy, double heading) {
  check_finite(xy, "place");
  if (!std::isfinite(heading)) throw Error("place: the heading must be finite");
  if (!actions_.empty()) throw Error("place: only before the human's first action (its timeline already has " +
                                     std::to_string(actions_.size()) + ")");
  initial_.xy = xy.head<2>();
  initial_.yaw = heading;
}

double HumanMotion::end_time() const { return actions_.empty() ? 0.0 : actions_.back().t1; }

double HumanMotion::begin(double now) const { return std::max(now, end_time()); }

HumanMotion::Posture HumanMotion::posture_end() const { return actions_.empty() ? initial_ : actions_.back().to; }

double HumanMotion::walk_to(double now, const Vec3& target, double speed) {
  check_finite(target, "walk_to");
  if (!(speed > 0.0 && speed <= 3.0)) throw Error("walk_to: speed must be in (0, 3] m/s (ISO 13855 assumes 1.6 m/s)");
  Action a;
  a.kind = Kind::Walk;
  a.t0 = begin(now);
  a.from = posture_end();
  a.from.present = true;
  const Eigen::Vector2d d = target.head<2>() - a.from.xy;
  a.distance = d.norm();
  a.dir = a.distance > 1e-9 ? Eigen::Vector2d(d / a.distance) : Eigen::Vector2d(std::cos(a.from.yaw), std::sin(a.from.yaw));
  a.yaw_goal = a.distance > 1e-9 ? std::atan2(a.dir.y(), a.dir.x()) : a.from.yaw;
  a.turn_time = std::abs(wrap_angle(a.yaw_goal - a.from.yaw)) / kTurnRate;
  // Trapezoidal speed profile (a triangle when the distance is short).
  a.vpeak = std::min(speed, std::sqrt(a.distance * kAccel));
  a.accel_time = a.vpeak / kAccel;
  a.cruise_time = a.vpeak > 0.0 ? std::max(0.0, (a.distance - a.vpeak * a.accel_time) / a.vpeak) : 0.0;
  a.t1 = a.t0 + a.turn_time + 2.0 * a.accel_time + a.cruise_time;
  a.to = a.from;
  a.to.xy = target.head<2>();
  a.to.yaw = a.yaw_goal;
  a.to.gait = 0.0;
  a.to.phase = a.from.phase + 2.0 * M_PI * a.distance / (kStride * spec_.height / 1.75);
  actions_.push_back(a);
  return a.t1;
}

double HumanMotion::leave(double now, const Vec3& target, double speed) {
  walk_to(now, target, speed);
  actions_.back().vanish = true;
  actions_.back().to.present = false;
  return actions_.back().t1;
}

double HumanMotion::turn_to(double now, double heading, double duration) {
  if (!std::isfinite(heading)) throw Error("turn: the heading is not finite");
  if (!(duration >= 0.0 && duration < 1e6)) throw Error("turn: duration must be >= 0 s");
  Action a;
  a.kind = Kind::Turn;
  a.t0 = begin(now);
  a.from = posture_end();
  a.from.present = true;
  a.yaw_goal = a.from.yaw + wrap_angle(heading - a.from.yaw);
  a.t1 = a.t0 + duration;
  a.to = a.from;
  a.to.yaw = a.yaw_goal;
  actions_.push_back(a);
  return a.t1;
}

double HumanMotion::reach(double now, int arm, const Vec3& p_W, double duration) {
  check_finite(p_W, "reach");
  if (arm != 0 && arm != 1) throw Error("reach: arm must be 'left' or 'right'");
  if (!(duration >= 0.0 && duration < 1e6)) throw Error("reach: duration must be >= 0 s");
  Action a;
  a.kind = Kind::Reach;
  a.arm = arm;
  a.t0 = begin(now);
  a.from = posture_end();
  a.from.present = true;
  if (a.from.reach[static_cast<std::size_t>(arm)] <= 0.0) a.from.target[static_cast<std::size_t>(arm)] = p_W;
  a.t1 = a.t0 + duration;
  a.to = a.from;
  a.to.target[static_cast<std::size_t>(arm)] = p_W;
  a.to.reach[static_cast<std::size_t>(arm)] = 1.0;
  actions_.push_back(a);
  return a.t1;
}

double HumanMotion::lower(double now, int arm, double duration) {
  if (arm != 0 && arm != 1) throw Error("lower: arm must be 'left' or 'right'");
  if (!(duration >= 0.0 && duration < 1e6)) throw Error("lower: duration must be >= 0 s");
  Action a;
  a.kind = Kind::Reach;
  a.arm = arm;
  a.t0 = begin(now);
  a.from = posture_end();
  a.t1 = a.t0 + duration;
  a.to = a.from;
  a.to.reach[static_cast<std::size_t>(arm)] = 0.0;
  actions_.push_back(a);
  return a.t1;
}

double HumanMotion::stand(double now, double duration) {
  if (!(duration >= 0.0 && duration < 1e9)) throw Error("stand: duration must be >= 0 s");
  Action a;
  a.kind = Kind::Stand;
  a.t0 = begin(now);
  a.from = posture_end();
  a.t1 = a.t0 + duration;
  a.to = a.from;
  actions_.push_back(a);
  return a.t1;
}

double HumanMotion::play(double now, std::shared_ptr<const model::BvhClip> clip, const BvhPlacement& pl) {
  TG_ASSERT(clip != nullptr, "play: no clip");
  const std::string& src = clip->source;
  if (!(pl.scale > 0.0 && pl.scale < 100.0)) throw Error("play_bvh: scale must be in (0, 100)");
  if (!(pl.time_scale > 0.0 && pl.time_scale < 100.0)) throw Error("play_bvh: time_scale must be in (0, 100)");
  if (!pl.xyz.allFinite() || !std::isfinite(pl.yaw)) throw Error("play_bvh: the placement has a non-finite value");
  const double stop = pl.stop < 0.0 ? clip->duration() : pl.stop;
  if (!(pl.start >= 0.0 && pl.start <= stop && stop <= clip->duration() + 1e-9))
    throw Error("play_bvh: start and stop must satisfy 0 <= start <= stop <= " + std::to_string(clip->duration()) +
                " s (the length of '" + src + "')");
  Action a;
  a.kind = Kind::Bvh;
  a.t0 = begin(now);
  a.from = posture_end();
  a.from.present = true;
  a.clip = clip;
  a.placement = pl;
  a.placement.stop = stop;
  for (int k = 0; k < kHumanPoints; ++k) {
    const std::string& j = pl.joints[static_cast<std::size_t>(k)];
    a.joint_of[static_cast<std::size_t>(k)] = clip->find(j);
    if (a.joint_of[static_cast<std::size_t>(k)] < 0) {
      std::string names;
      for (const auto& bj : clip->joints) names += (names.empty() ? "" : ", ") + bj.name;
      throw Error("play_bvh: '" + src + "' has no joint '" + j + "' for the keypoint " + human_point_name(k) +
                  " (map it with joints = {" + human_point_name(k) + " = ...}); its joints are: " + names);
    }
  }
  a.positions.resize(clip->joints.size());
  a.scratch.resize(clip->joints.size());
  const Mat3 R_up = pl.y_up ? Mat3(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX())) : Mat3::Identity();
  a.X_WF = make_pose(pl.xyz, Eigen::AngleAxisd(pl.yaw, Vec3::UnitZ()).toRotationMatrix() * R_up);
  if (pl.anchor_start) {
    model::bvh_positions(*clip, pl.start, a.positions, a.scratch);
    Vec3 root = R_up * a.positions[static_cast<std::size_t>(a.joint_of[Pelvis])];
    root.z() = 0.0;
    a.anchor = R_up.transpose() * root;  // in file coordinates
  }
  a.t1 = a.t0 + (stop - pl.start) / pl.time_scale;
  actions_.push_back(std::move(a));
  actions_.back().to = bvh_end_posture(actions_.back());
  return actions_.back().t1;
}

double HumanMotion::carry(double now, bool on) {
  if (!spec_.has_box())
    throw Error("carry: human '" + spec_.name + "' has no box (declare one: tg.add_human{box = {length, width, height}})");
  Action a;
  a.kind = Kind::Stand;
  a.t0 = a.t1 = begin(now);
  a.from = posture_end();
  a.to = a.from;
  a.to.carrying = on;
  actions_.push_back(a);
  return a.t1;
}

void HumanMotion::stop(double now) {
  while (!actions_.empty() && actions_.back().t0 >= now) actions_.pop_back();
  if (actions_.empty() || actions_.back().t1 <= now) return;
  // The running action ends now, where it is; what came before it stays as it was.
  Action& a = actions_.back();
  if (a.kind == Kind::Bvh) {
    a.placement.stop = a.placement.start + (now - a.t0) * a.placement.time_scale;
    a.t1 = now;
    a.to = bvh_end_posture(a);
    return;
  }
  Posture hold = posture_in(a, now);
  hold.gait = 0.0;
  hold.present = true;
  a.t1 = now;
  a.to = hold;
}

// The last action that has started by t (the actions begin in order, each when the one before
// ends): a binary search, so that a long queue costs each step log n, not n. Needs t at or
// after the first action's start.
std::vector<HumanMotion::Action>::const_iterator HumanMotion::last_started(double t) const {
  return std::prev(std::upper_bound(actions_.begin(), actions_.end(), t, [](double x, const Action& a) { return x < a.t0; }));
}

bool HumanMotion::present_at(double t) const {
  if (actions_.empty() || t < actions_.front().t0) return initial_.present;
  const Action& a = *last_started(t);
  return t < a.t1 ? a.from.present || a.to.present : a.to.present;
}

HumanMotion::Posture HumanMotion::posture_in(const Action& a, double t) const {
  const double local = t - a.t0;
  Posture p = a.from;
  switch (a.kind) {
    case Kind::Stand: return a.from;
    case Kind::Bvh: return a.to;
    case Kind::Turn: {
      const double s = a.t1 > a.t0 ? smoothstep(local / (a.t1 - a.t0)) : 1.0;
      p.yaw = a.from.yaw + s * (a.yaw_goal - a.from.yaw);
      return p;
    }
    case Kind::Reach: {
      const std::size_t k = static_cast<std::size_t>(a.arm);
      const double s = a.t1 > a.t0 ? smoothstep(local / (a.t1 - a.t0)) : 1.0;
      p.reach[k] = a.from.reach[k] + s * (a.to.reach[k] - a.from.reach[k]);
      p.target[k] = a.from.target[k] + s * (a.to.target[k] - a.from.target[k]);
      return p;
    }
    case Kind::Walk: {
      if (local < a.turn_time) {
        const double s = smoothstep(local / a.turn_time);
        p.yaw = a.from.yaw + s * wrap_angle(a.yaw_goal - a.from.yaw);
        return p;
      }
      p.yaw = a.yaw_goal;
      const double tw = local - a.turn_time;
      const double ta = a.accel_time, tc = a.cruise_time;
      double s = 0.0, v = 0.0;
      if (tw < ta) {
        v = kAccel * tw;
        s = 0.5 * kAccel * tw * tw;
      } else if (tw < ta + tc) {
        v = a.vpeak;
        s = 0.5 * a.vpeak * ta + a.vpeak * (tw - ta);
      } else {
        const double td = std::min(tw - ta - tc, ta);
        v = std::max(0.0, a.vpeak - kAccel * td);
        s = 0.5 * a.vpeak * ta + a.vpeak * tc + a.vpeak * td - 0.5 * kAccel * td * td;
      }
      s = std::min(s, a.distance);
      p.xy = a.from.xy + s * a.dir;
      p.gait = std::min(1.0, v / 1.4);
      p.phase = a.from.phase + 2.0 * M_PI * s / (kStride * spec_.height / 1.75);
      return p;
    }
  }
  return p;
}

void HumanMotion::keypoints(const Posture& P, HumanPose& out) const {
  const double H = spec_.height;
  const Mat3 R = Eigen::AngleAxisd(P.yaw, Vec3::UnitZ()).toRotationMatrix();
  const Vec3 o(P.xy.x(), P.xy.y(), 0.0);
  auto world = [&](const Vec3& b) -> Vec3 { return o + R * b; };
  auto& k = out.p_W;
  const double g = P.gait, ph = P.phase;
  k[Pelvis] = world(Vec3(0, 0, kPelvisZ * H));
  k[Neck] = world(Vec3(0, 0, kNeckZ * H));
  k[HeadBase] = world(Vec3(0, 0, kHeadBaseZ * H));
  k[HeadTop] = world(Vec3(0, 0, H - kHeadRadius * H / 1.75));
  // Legs swing in the sagittal plane; the knee of the swinging leg flexes.
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? 1.0 : -1.0;
    const double phi = ph + side * M_PI;
    const double theta = 0.42 * g * std::sin(phi);
    const double kappa = 0.8 * g * std::max(0.0, std::cos(phi));
    const Vec3 hip(0, sign * kHipY * H, kHipZ * H);
    const Vec3 knee = hip + kThigh * H * Vec3(std::sin(theta), 0, -std::cos(theta));
    const Vec3 ankle = knee + kShank * H * Vec3(std::sin(theta - kappa), 0, -std::cos(theta - kappa));
    const int base = side == 0 ? HipL : HipR;
    k[static_cast<std::size_t>(base)] = world(hip);
    k[static_cast<std::size_t>(base + 1)] = world(knee);
    k[static_cast<std::size_t>(base + 2)] = world(ankle);
  }
  // Arms: hang and swing against the legs; a reaching arm bends toward its target (two-link
  // inverse kinematics in the plane that the resting arm bends in, so reach 0 is the rest pose).
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? 1.0 : -1.0;
    const double psi = -0.35 * g * std::sin(ph + side * M_PI);
    const double beta = 0.08;
    const Vec3 S(0, sign * kShoulderY * H, kShoulderZ * H);
    const Vec3 d_upper(std::sin(psi) * std::cos(beta), sign * std::sin(beta), -std::cos(psi) * std::cos(beta));
    const double flex = psi + 0.1 + 0.25 * g;
    const Vec3 d_fore(std::sin(flex) * std::cos(beta), sign * std::sin(beta), -std::cos(flex) * std::cos(beta));
    const double L1 = kUpperArm * H, Lf = kForearm * H, L2 = (kForearm + kHand) * H;
    Vec3 E = S + L1 * d_upper;
    Vec3 W = E + Lf * d_fore;
    Vec3 T = W + kHand * H * d_fore;
    const double r = P.reach[static_cast<std::size_t>(side)];
    if (r > 0.0) {
      const Vec3 goal_b = R.transpose() * (P.target[static_cast<std::size_t>(side)] - o);
      const Vec3 aim = T + r * (goal_b - T);
      Vec3 u = aim - S;
      const double len = u.norm();
      u = len > 1e-9 ? Vec3(u / len) : Vec3(-Vec3::UnitZ());
      const double D = std::clamp(len, std::abs(L1 - L2) + 1e-3, L1 + L2 - 1e-6);
      Vec3 pole = (E - S) - (E - S).dot(u) * u;
      if (pole.norm() < 1e-6) pole = -Vec3::UnitZ() - (-Vec3::UnitZ()).dot(u) * u;
      if (pole.norm() < 1e-6) pole = Vec3::UnitX() - u.x() * u;
      pole.normalize();
      const double ca = std::clamp((L1 * L1 + D * D - L2 * L2) / (2.0 * L1 * D), -1.0, 1.0);
      E = S + L1 * (ca * u + std::sqrt(1.0 - ca * ca) * pole);
      T = S + D * u;
      W = E + (T - E) * (Lf / L2);
    }
    const int base = side == 0 ? ShoulderL : ShoulderR;
    k[static_cast<std::size_t>(base)] = world(S);
    k[static_cast<std::size_t>(base + 1)] = world(E);
    k[static_cast<std::size_t>(base + 2)] = world(W);
    k[static_cast<std::size_t>(base + 3)] = world(T);
  }
  out.present = P.present;
  out.carrying = P.carrying;
  place_box(out);
}

// The box in the holding hand: its x axis along the wrist -> hand-tip line, its y axis as near
// the body's left (hip to hip) as that allows, the near end kBoxGrip behind the tip.
void HumanMotion::place_box(HumanPose& out) const {
  if (!out.carrying || !spec_.has_box()) {
    out.carrying = false;
    return;
  }
  const bool left = spec_.box_hand == 0;
  const Vec3& W = out.p_W[left ? WristL : WristR];
  const Vec3& T = out.p_W[left ? HandL : HandR];
  Vec3 x = T - W;
  x = x.norm() > 1e-9 ? Vec3(x.normalized()) : Vec3(-Vec3::UnitZ());
  Vec3 y = out.p_W[HipL] - out.p_W[HipR];
  y -= y.dot(x) * x;
  if (y.norm() < 1e-6) y = Vec3::UnitZ() - x.z() * x;
  if (y.norm() < 1e-6) y = Vec3::UnitY() - x.y() * x;
  y.normalize();
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
  out.X_WB = make_pose(T + (0.5 * spec_.box.x() - kBoxGrip) * x, R);
}

void HumanMotion::bvh_keypoints(const Action& a, double t, HumanPose& out) const {
  const double clip_t = a.placement.start + std::clamp(t - a.t0, 0.0, a.t1 - a.t0) * a.placement.time_scale;
  model::bvh_positions(*a.clip, clip_t, a.positions, a.scratch);
  for (int k = 0; k < kHumanPoints; ++k)
    out.p_W[static_cast<std::size_t>(k)] =
        a.X_WF * (a.placement.scale * (a.positions[static_cast<std::size_t>(a.joint_of[static_cast<std::size_t>(k)])] - a.anchor));
  out.present = true;
  out.carrying = a.from.carrying;
  place_box(out);
}

HumanMotion::Posture HumanMotion::bvh_end_posture(const Action& a) const {
  HumanPose end;
  bvh_keypoints(a, a.t1, end);
  Posture p = a.from;
  p.xy = end.p_W[Pelvis].head<2>();
  const Vec3 left = end.p_W[HipL] - end.p_W[HipR];
  const Vec3 fwd = left.cross(Vec3::UnitZ());
  if (fwd.head<2>().norm() > 1e-9) p.yaw = std::atan2(fwd.y(), fwd.x());
  p.gait = 0.0;
  p.reach = {0.0, 0.0};
  p.present = true;
  return p;
}

void HumanMotion::pose_at(double t, HumanPose& out) const {
  if (actions_.empty() || t < actions_.front().t0) {
    keypoints(initial_, out);
    return;
  }
  const Action& a = *last_started(t);
  if (t >= a.t1) {
    keypoints(a.to, out);
    return;
  }
  if (a.kind == Kind::Bvh) {
    bvh_keypoints(a, t, out);
    return;
  }
  keypoints(posture_in(a, t), out);
}

}  // namespace tg::world
