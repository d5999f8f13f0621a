#pragma once
// Humans of the twin: an articulated body of 12 capsules between 18 keypoints (head, torso,
// upper and lower arms, hands, thighs, shanks), adult proportions scaled with the height, and
// their motion: a timeline of actions (walk to, turn, reach, lower an arm, stand, leave, play a
// BVH clip) evaluated at any time without allocation. Bullet never appears here: the State
// poses kinematic bodies from these keypoints.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/types.h"
#include "model/bvh.h"

namespace tg::world {

enum HumanPoint : int {
  Pelvis, Neck, HeadBase, HeadTop,
  ShoulderL, ElbowL, WristL, HandL,
  ShoulderR, ElbowR, WristR, HandR,
  HipL, KneeL, AnkleL, HipR, KneeR, AnkleR,
};
constexpr int kHumanPoints = 18;
constexpr int kHumanSegments = 12;

struct HumanSegmentDef {
  const char* name;
  int a, b;       // keypoints: the capsule's axis runs from a to b
  double radius;  // m, for a 1.75 m adult (scaled with the height)
};
const std::array<HumanSegmentDef, kHumanSegments>& human_segments();
const char* human_point_name(int point);
int find_human_point(const std::string& name);  // -1 when unknown
// An arm by name: 0 for "left", 1 for "right"; tg::Error for anything else.
int parse_arm(const std::string& name);

struct HumanSpec {
  std::string name;
  double height = 1.75;       // m; every length and radius scales with it
  Vec3 start = Vec3::Zero();  // floor position (z is ignored)
  double heading = 0.0;       // rad: yaw of the body's forward (x) axis
  Eigen::Vector4d rgba{0.86, 0.6, 0.45, 1.0};
  bool present = true;        // in the world from t = 0 (otherwise from its first move)
  // A box the human can carry (HumanMotion::carry): its sides in m — along the forearm of the
  // hand that holds it, across, and the third — or zero: none. The hand grips one end, so the
  // box reaches box.x() - kBoxGrip beyond the hand's tip.
  Vec3 box = Vec3::Zero();
  int box_hand = 1;  // 0 left, 1 right
  Eigen::Vector4d box_rgba{0.72, 0.55, 0.32, 1.0};
  double radius(int segment) const;
  bool has_box() const { return box.minCoeff() > 0.0; }
};

// How far the box's near end lies behind the hand's tip (the grip), m.
inline constexpr double kBoxGrip = 0.05;
// The segment index that names a carried box where segments are listed (human_volumes,
// nearest_human): one past the capsules.
inline constexpr int kHumanBoxSegment = kHumanSegments;
// A segment's name: the capsules' names, and "box" for kHumanBoxSegment.
const char* human_part_name(int segment);

struct HumanPose {
  std::array<Vec3, kHumanPoints> p_W{};
  bool present = true;
  bool carrying = false;         // holds its box (HumanSpec::box)
  Pose X_WB = Pose::Identity();  // the box's centre frame: x along the holding forearm
};

// Where and how a BVH clip plays: p_W = xyz + Rz(yaw) * scale * (R_up * p_bvh - anchor), with
// R_up turning a Y-up file into the world's Z-up, and anchor the root's first floor position
// (so the clip starts at xyz) unless anchor_start is false.
struct BvhPlacement {
  Vec3 xyz = Vec3::Zero();
  double yaw = 0.0;
  double scale = 1.0;
  double time_scale = 1.0;  // 2 = twice as fast
  double start = 0.0;       // s into the clip
  double stop = -1.0;       // s into the clip; < 0: its end
  bool y_up = true;
  bool anchor_start = true;
  std::array<std::string, kHumanPoints> joints = cmu_joints();  // BVH joint of each keypoint

  static std::array<std::string, kHumanPoints> cmu_joints();
};

class HumanMotion {
 public:
  explicit HumanMotion(const HumanSpec& spec);

  // Each action starts when the previous one ends, or at `now` when the timeline ran out
  // before; each returns the time it ends. Bad arguments throw tg::Error naming the action.
  double walk_to(double now, const Vec3& target, double speed);  // turn toward it, then walk
  double turn_to(double now, double heading, double duration);
  double reach(double now, int arm, const Vec3& p_W, double duration);  // arm: 0 left, 1 right
  double lower(double now, int arm, double duration);
  double stand(double now, double duration);
  double leave(double now, const Vec3& target, double speed);  // walk there, then be gone
  double play(double now, std::shared_ptr<const model::BvhClip> clip, const BvhPlacement& placement);
  // Where the human is before its first action (floor xy, heading in rad); tg::Error once it
  // has actions.
  void place(const Vec3& xy, double heading);
  // From the end of the timeline on, the human carries its box (or puts it away): an instant
  // action; tg::Error when the spec declares no box.
  double carry(double now, bool on);
  // Drops the actions not yet finished; the human holds the pose it has at `now`.
  void stop(double now);

  double end_time() const;
  bool present_at(double t) const;
  // Keypoints at time t (no allocation).
  void pose_at(double t, HumanPose& out) const;
  const HumanSpec& spec() const { return spec_; }

  // Walking and turning rates (m/s^2, rad/s), and the stride of one gait cycle (m at 1.75 m).
  static constexpr double kAccel = 1.2, kTurnRate = 2.5, kStride = 1.4;

 private:
  struct Posture {
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();
    double yaw = 0.0;
    double phase = 0.0;  // gait phase (rad)
    double gait = 0.0;   // 0 standing .. 1 walking at full swing
    std::array<Vec3, 2> target{Vec3::Zero(), Vec3::Zero()};  // reach targets (world)
    std::array<double, 2> reach{0.0, 0.0};                   // 0 rest .. 1 at the target
    bool present = true;
    bool carrying = false;
  };
  enum class Kind { Walk, Turn, Reach, Stand, Bvh };
  struct Action {
    Kind kind = Kind::Stand;
    double t0 = 0.0, t1 = 0.0;
    Posture from, to;
    // walk
    double turn_time = 0.0, accel_time = 0.0, cruise_time = 0.0, vpeak = 0.0, distance = 0.0;
    double yaw_goal = 0.0;
    Eigen::Vector2d dir = Eigen::Vector2d::UnitX();
    bool vanish = false;
    // reach
    int arm = 0;
    // bvh
    std::shared_ptr<const model::BvhClip> clip;
    BvhPlacement placement;
    std::array<int, kHumanPoints> joint_of{};
    Pose X_WF = Pose::Identity();  // file frame -> world, scale applied separately
    Vec3 anchor = Vec3::Zero();
    mutable std::vector<Vec3> positions;
    mutable std::vector<Pose> scratch;
  };

  std::vector<Action>::const_iterator last_started(double t) const;
  Posture posture_end() const;
  double begin(double now) const;
  Posture posture_in(const Action& a, double t) const;
  void keypoints(const Posture& p, HumanPose& out) const;
  void bvh_keypoints(const Action& a, double t, HumanPose& out) const;
  void place_box(HumanPose& out) const;
  Posture bvh_end_posture(const Action& a) const;

  HumanSpec spec_;
  Posture initial_;
  std::vector<Action> actions_;
};

}  // namespace tg::world
