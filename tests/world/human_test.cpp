#include "world/human.h"

#include <gtest/gtest.h>

#include "test_support.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg {
namespace {

using world::HumanMotion;
using world::HumanPose;
using world::HumanSpec;

HumanSpec worker(double height = 1.75) {
  HumanSpec s;
  s.name = "worker";
  s.height = height;
  s.start = Vec3(2.0, -1.0, 0.0);
  s.heading = M_PI / 2;
  return s;
}

// A kinematic cell: one iiwa on a 0.9 m pedestal at the origin, and the human.
std::shared_ptr<const world::Model> arm_and(const HumanSpec& h) {
  world::ModelBuilder b;
  world::PhysicsSettings s;
  s.mode = world::SimMode::Kinematic;
  b.set_settings(s);
  b.add_robot("left", test::iiwa("left_"), make_pose(Vec3(0, 0, 0.9), Mat3::Identity()));
  b.add_human(h);
  return b.compile();
}

HumanPose pose(const HumanMotion& m, double t) {
  HumanPose p;
  m.pose_at(t, p);
  return p;
}

TEST(Human, StandsWithAdultProportions) {
  const HumanSpec spec = worker();
  const HumanMotion m(spec);
  const HumanPose p = pose(m, 0.0);
  const double head_r = spec.radius(0);
  EXPECT_NEAR(p.p_W[world::HeadTop].z() + head_r, 1.75, 1e-12);
  EXPECT_NEAR(p.p_W[world::Pelvis].x(), 2.0, 1e-12);
  // Facing +y: the left shoulder is at -x, the right at +x, symmetric.
  EXPECT_LT(p.p_W[world::ShoulderL].x(), 2.0);
  EXPECT_NEAR(p.p_W[world::ShoulderL].x() + p.p_W[world::ShoulderR].x(), 4.0, 1e-12);
  // Shanks end at the floor, never below it.
  for (int k : {world::AnkleL, world::AnkleR}) {
    EXPECT_GT(p.p_W[static_cast<std::size_t>(k)].z() - spec.radius(9), -1e-9);
    EXPECT_LT(p.p_W[static_cast<std::size_t>(k)].z() - spec.radius(9), 0.03);
  }
  // Everything scales with the height.
  const HumanPose small = pose(HumanMotion(worker(1.5)), 0.0);
  EXPECT_NEAR(small.p_W[world::Neck].z() / p.p_W[world::Neck].z(), 1.5 / 1.75, 1e-12);
  EXPECT_NEAR(worker(1.5).radius(1) / spec.radius(1), 1.5 / 1.75, 1e-12);
}

TEST(Human, WalksToThePointAtTheGivenSpeed) {
  HumanMotion m(worker());
  const double end = m.walk_to(0.0, Vec3(2.0, 3.0, 0.0), 1.6);  // straight ahead, 4 m
  // 4 m at 1.6 m/s with 1.2 m/s^2 ramps: 2.5 s + 1.6 / 1.2 s, no turn.
  EXPECT_NEAR(end, 4.0 / 1.6 + 1.6 / HumanMotion::kAccel, 1e-9);
  EXPECT_NEAR((pose(m, end).p_W[world::Pelvis].head<2>() - Eigen::Vector2d(2.0, 3.0)).norm(), 0.0, 1e-9);
  // Never faster than asked; at cruise exactly that speed.
  double vmax = 0.0;
  for (double t = 0.0; t < end; t += 0.01) {
    const double v = (pose(m, t + 0.01).p_W[world::Pelvis] - pose(m, t).p_W[world::Pelvis]).head<2>().norm() / 0.01;
    vmax = std::max(vmax, v);
  }
  EXPECT_LE(vmax, 1.6 + 1e-6);
  EXPECT_GT(vmax, 1.59);
  // Legs swing while walking and are together again at the end.
  const HumanPose mid = pose(m, 1.5);
  EXPECT_GT(std::abs(mid.p_W[world::AnkleL].y() - mid.p_W[world::AnkleR].y()), 0.1);
  const HumanPose last = pose(m, end + 1.0);
  EXPECT_NEAR(last.p_W[world::AnkleL].y(), last.p_W[world::AnkleR].y(), 1e-9);
}

TEST(Human, TurnsTowardTheTargetFirst) {
  HumanMotion m(worker());
  // Behind it: half a turn at kTurnRate, then 1 m.
  const double end = m.walk_to(0.0, Vec3(2.0, -2.0, 0.0), 1.0);
  EXPECT_GT(end, M_PI / HumanMotion::kTurnRate);
  const HumanPose during = pose(m, 0.5 * M_PI / HumanMotion::kTurnRate);
  EXPECT_NEAR((during.p_W[world::Pelvis].head<2>() - Eigen::Vector2d(2.0, -1.0)).norm(), 0.0, 1e-12);
  const HumanPose done = pose(m, end);
  // Now facing -y: the left shoulder is at +x.
  EXPECT_GT(done.p_W[world::ShoulderL].x(), 2.0);
}

TEST(Human, ReachesTheTargetAndLowersTheArm) {
  const HumanSpec spec = worker();
  HumanMotion m(spec);
  const HumanPose rest = pose(m, 0.0);
  const Vec3 target(2.25, -0.6, 1.2);  // in front of the right shoulder (facing +y, right is +x)
  const double end = m.reach(0.0, 1, target, 1.0);
  EXPECT_DOUBLE_EQ(end, 1.0);
  const HumanPose reached = pose(m, end);
  EXPECT_NEAR((reached.p_W[world::HandR] - target).norm(), 0.0, 1e-6);
  // Segment lengths are kept by the inverse kinematics.
  for (auto [a, b] : {std::pair{world::ShoulderR, world::ElbowR}, std::pair{world::ElbowR, world::WristR},
                      std::pair{world::WristR, world::HandR}})
    EXPECT_NEAR((reached.p_W[b] - reached.p_W[a]).norm(), (rest.p_W[b] - rest.p_W[a]).norm(), 1e-9);
  // Half way the hand is between, and the left arm never moved.
  const HumanPose half = pose(m, 0.5);
  EXPECT_GT((half.p_W[world::HandR] - target).norm(), 0.05);
  EXPECT_LT((half.p_W[world::HandR] - target).norm(), (rest.p_W[world::HandR] - target).norm());
  EXPECT_TRUE(half.p_W[world::HandL].isApprox(rest.p_W[world::HandL]));
  // A target out of reach: the arm points at it, stretched.
  HumanMotion far(spec);
  far.reach(0.0, 1, Vec3(2.2, 3.0, 1.4), 0.5);
  const HumanPose f = pose(far, 0.5);
  const Vec3 dir = (Vec3(2.2, 3.0, 1.4) - f.p_W[world::ShoulderR]).normalized();
  EXPECT_NEAR((f.p_W[world::HandR] - f.p_W[world::ShoulderR]).normalized().dot(dir), 1.0, 1e-9);
  m.stand(end, 0.5);
  const double lowered = m.lower(end, 1, 0.8);
  EXPECT_NEAR(lowered, end + 0.5 + 0.8, 1e-12);
  EXPECT_TRUE(pose(m, lowered).p_W[world::HandR].isApprox(rest.p_W[world::HandR], 1e-9));
}

TEST(Human, LeavesAndIsGone) {
  HumanMotion m(worker());
  const double end = m.leave(0.0, Vec3(4.0, -1.0, 0.0), 1.6);
  EXPECT_TRUE(pose(m, 0.5 * end).present);
  EXPECT_FALSE(pose(m, end).present);
  // A later move brings the human back.
  m.walk_to(end, Vec3(3.0, -1.0, 0.0), 1.0);
  EXPECT_TRUE(pose(m, end + 0.1).present);
}

TEST(Human, StopHoldsWhereItIs) {
  HumanMotion m(worker());
  m.walk_to(0.0, Vec3(2.0, 3.0, 0.0), 1.6);
  m.reach(0.0, 0, Vec3(1.0, 3.0, 1.0), 1.0);
  const Vec3 at = pose(m, 1.0).p_W[world::Pelvis];
  m.stop(1.0);
  EXPECT_DOUBLE_EQ(m.end_time(), 1.0);
  EXPECT_NEAR((pose(m, 5.0).p_W[world::Pelvis] - at).norm(), 0.0, 1e-12);
}

TEST(Human, BadArgumentsAreErrors) {
  HumanMotion m(worker());
  const double nan = std::nan("");
  EXPECT_NE(test::error_of([&] { m.walk_to(0, Vec3(1, 1, 0), 0.0); }).find("speed must be in (0, 3] m/s"), std::string::npos);
  EXPECT_NE(test::error_of([&] { m.walk_to(0, Vec3(nan, 1, 0), 1.0); }).find("non-finite"), std::string::npos);
  EXPECT_NE(test::error_of([&] { m.reach(0, 2, Vec3(1, 1, 1), 1.0); }).find("arm must be"), std::string::npos);
  EXPECT_NE(test::error_of([&] { m.stand(0, -1.0); }).find("duration must be >= 0"), std::string::npos);
  world::ModelBuilder b;
  HumanSpec tall = worker(3.2);
  EXPECT_NE(test::error_of([&] { b.add_human(tall); }).find("height must be between 0.5 and 2.5 m"), std::string::npos);
  b.add_human(worker());
  EXPECT_EQ(test::error_of([&] { b.add_human(worker()); }), "human name 'worker' is used twice");
}

// The box is held by one end in the holding hand: along the wrist -> tip line, its near end
// kBoxGrip behind the tip, carried from the instant the timeline says so.
TEST(Human, CarriesItsBoxInTheHoldingHand) {
  HumanSpec spec = worker();
  spec.box = Vec3(0.4, 0.2, 0.25);
  HumanMotion m(spec);
  EXPECT_FALSE(pose(m, 0.0).carrying);
  EXPECT_DOUBLE_EQ(m.carry(0.0, true), 0.0);  // instant
  const Vec3 target(2.25, -0.6, 1.2);
  const double end = m.reach(0.0, 1, target, 1.0);
  for (double t : {0.0, 0.5, end}) {
    const HumanPose p = pose(m, t);
    ASSERT_TRUE(p.carrying) << t;
    const Vec3 x = (p.p_W[world::HandR] - p.p_W[world::WristR]).normalized();
    EXPECT_NEAR((p.X_WB.linear().col(0) - x).norm(), 0.0, 1e-12) << t;
    EXPECT_NEAR((p.X_WB.translation() - (p.p_W[world::HandR] + (0.2 - world::kBoxGrip) * x)).norm(), 0.0, 1e-12) << t;
    EXPECT_NEAR((p.X_WB.linear().transpose() * p.X_WB.linear() - Mat3::Identity()).norm(), 0.0, 1e-12);
    EXPECT_GT(p.X_WB.linear().determinant(), 0.0);
    // Its y axis lies across the body (facing +y, the left is -x).
    EXPECT_LT(p.X_WB.linear().col(1).x(), -0.5) << t;
  }
  // Held out at the target, its far end is 0.35 m beyond the hand.
  const HumanPose reached = pose(m, end);
  const Vec3 far = reached.X_WB * Vec3(0.2, 0, 0);
  EXPECT_NEAR((far - target).norm(), 0.4 - world::kBoxGrip, 1e-9);
  // Put away at the end of the timeline; the left hand holds it in a left-handed spec.
  m.carry(0.0, false);
  EXPECT_FALSE(pose(m, end + 0.1).carrying);
  EXPECT_TRUE(pose(m, end - 0.1).carrying);
  spec.box_hand = 0;
  HumanMotion lefty(spec);
  lefty.carry(0.0, true);
  const HumanPose l = pose(lefty, 0.0);
  EXPECT_NEAR((l.X_WB.translation() - l.p_W[world::HandL]).norm(), 0.2 - world::kBoxGrip, 1e-12);
  // No box declared, or a bad one: errors that say what.
  HumanMotion none(worker());
  EXPECT_NE(test::error_of([&] { none.carry(0.0, true); }).find("human 'worker' has no box"), std::string::npos);
  world::ModelBuilder b;
  HumanSpec bad = worker();
  bad.box = Vec3(0.4, 0.01, 0.2);
  EXPECT_NE(test::error_of([&] { b.add_human(bad); }).find("box sides must be between 0.02 and 2 m"), std::string::npos);
  bad.box = Vec3(0.04, 0.2, 0.2);
  EXPECT_NE(test::error_of([&] { b.add_human(bad); }).find("longer than the grip"), std::string::npos);
  bad.box = Vec3(0.4, 0.2, std::nan(""));
  EXPECT_NE(test::error_of([&] { b.add_human(bad); }).find("box sides"), std::string::npos);
}

// In the world the box is a kinematic body and one of the person's volumes.
TEST(HumanInWorld, TheCarriedBoxIsAVolumeAndABody) {
  HumanSpec h = worker();
  h.box = Vec3(0.4, 0.2, 0.25);
  world::State st(arm_and(h));
  std::vector<geometry::Volume> vols;
  std::vector<std::pair<int, int>> ids;
  world::human_volumes(st, vols, &ids);
  EXPECT_EQ(vols.size(), static_cast<std::size_t>(world::kHumanSegments));
  st.human_motion(0).carry(0.0, true);
  st.refresh_humans();
  vols.clear();
  ids.clear();
  world::human_volumes(st, vols, &ids);
  ASSERT_EQ(vols.size(), static_cast<std::size_t>(world::kHumanSegments + 1));
  EXPECT_EQ(ids.back().second, world::kHumanBoxSegment);
  EXPECT_EQ(vols.back().points.size(), 8u);
  EXPECT_STREQ(world::human_part_name(ids.back().second), "box");
  Pose X_WB;
  Vec3 half;
  ASSERT_TRUE(st.human_box(0, X_WB, half));
  EXPECT_TRUE(half.isApprox(Vec3(0.2, 0.1, 0.125)));
  for (const Vec3& c : vols.back().points) EXPECT_NEAR((X_WB.inverse() * c).cwiseAbs().cwiseQuotient(half).maxCoeff(), 1.0, 1e-9);
  // Gone with its person.
  st.human_motion(0).leave(0.0, Vec3(3.0, -1.0, 0.0), 1.6);
  st.refresh_humans();
  while (st.human_pose(0).present) st.step();
  EXPECT_FALSE(st.human_box(0, X_WB, half));
}

TEST(Human, PlaysBvhJointsWhereThePlacementPutsThem) {
  TG_REQUIRE_SHARED(path, "cmu-mocap-bvh/scaled_131_01.bvh");
  auto clip = std::make_shared<const model::BvhClip>(model::load_bvh(path));
  world::BvhPlacement pl;
  pl.xyz = Vec3(1.0, 2.0, 0.0);
  pl.yaw = 0.3;
  pl.time_scale = 2.0;
  HumanMotion m(worker());
  const double end = m.play(1.0, clip, pl);
  EXPECT_NEAR(end, 1.0 + clip->duration() / 2.0, 1e-9);
  // An independent placement: Y up -> Z up, yaw, anchored at the first root position.
  std::vector<Vec3> p(clip->joints.size());
  std::vector<Pose> scratch(clip->joints.size());
  auto placed = [&](double clip_t, const std::string& joint) {
    model::bvh_positions(*clip, 0.0, p, scratch);
    const Vec3 root0 = p[static_cast<std::size_t>(clip->find("Hips"))];
    model::bvh_positions(*clip, clip_t, p, scratch);
    const Vec3 q = p[static_cast<std::size_t>(clip->find(joint))] - Vec3(root0.x(), 0.0, root0.z());
    const Vec3 z_up(q.x(), -q.z(), q.y());
    return Vec3(Eigen::AngleAxisd(0.3, Vec3::UnitZ()) * z_up + pl.xyz);
  };
  for (double t : {1.0, 2.0, 3.5}) {
    const HumanPose h = pose(m, t);
    const double clip_t = (t - 1.0) * 2.0;
    EXPECT_NEAR((h.p_W[world::ElbowL] - placed(clip_t, "LeftElbow")).norm(), 0.0, 1e-9) << t;
    EXPECT_NEAR((h.p_W[world::AnkleR] - placed(clip_t, "RightAnkle")).norm(), 0.0, 1e-9) << t;
    EXPECT_NEAR((h.p_W[world::HeadTop] - placed(clip_t, "Head_end")).norm(), 0.0, 1e-9) << t;
  }
  EXPECT_NEAR((pose(m, 1.0).p_W[world::Pelvis] - Vec3(1.0, 2.0, p[0].y() * 0 + pose(m, 1.0).p_W[world::Pelvis].z())).norm(), 0.0, 1e-9);
  // A skeleton without the joints the capsules need says which one and how to map it.
  world::BvhPlacement other;
  other.joints[world::ElbowL] = "lelbow";
  const std::string e = test::error_of([&] { m.play(0.0, clip, other); });
  EXPECT_NE(e.find("has no joint 'lelbow' for the keypoint elbow_l"), std::string::npos) << e;
}

TEST(HumanInWorld, BodiesFollowTheMotionPushPropsAndTouchArms) {
  world::ModelBuilder b;
  world::PhysicsSettings s;
  b.set_settings(s);
  world::PropSpec box;
  box.name = "crate";
  box.kind = world::PropKind::Dynamic;
  box.mass = 2.0;
  box.size = Vec3(0.3, 0.3, 0.3);
  box.X_WP.translation() = Vec3(2.0, 0.5, 0.15);
  b.add_prop(box);
  b.add_human(worker());
  world::State st(b.compile());
  ASSERT_EQ(st.human_count(), 1);
  st.human_motion(0).walk_to(0.0, Vec3(2.0, 2.0, 0.0), 1.2);
  st.refresh_humans();
  for (int i = 0; i < 3000; ++i) st.step();
  // The capsules are where the motion says they are at the state's time.
  HumanPose expect;
  st.human_motion(0).pose_at(st.time(), expect);
  Vec3 a, c;
  double r;
  st.human_capsule(0, 1, a, c, r);
  EXPECT_TRUE(a.isApprox(expect.p_W[world::Pelvis]));
  EXPECT_TRUE(c.isApprox(expect.p_W[world::Neck]));
  // The crate in its path was pushed (dynamic props are; the human is not).
  const Vec3 moved = st.prop_pose(0).translation();
  EXPECT_GT((moved - Vec3(2.0, 0.5, 0.15)).norm(), 0.2);
  EXPECT_TRUE(st.human_pose(0).p_W[world::Pelvis].isApprox(expect.p_W[world::Pelvis]));
  // Static props reject mass-less dynamic props at build time.
  world::ModelBuilder b2;
  box.mass = 0.0;
  EXPECT_NE(test::error_of([&] { b2.add_prop(box); }).find("needs a mass"), std::string::npos);
}

// Physics faults are measured, not hidden: in dynamic mode a person standing inside the arm
// drives its joints far past their limits, and the warnings say so; the arm alone has none.
TEST(HumanInWorld, APersonInsideTheArmIsAPhysicsFaultWarning) {
  auto cell = [](bool with_human) {
    world::ModelBuilder b;
    b.set_settings(world::PhysicsSettings{});  // dynamic
    b.add_robot("left", test::iiwa("left_"), make_pose(Vec3(0, 0, 0.9), Mat3::Identity()));
    HumanSpec h = worker();
    h.start = Vec3(0.22, 0.0, 0.0);  // torso overlapping the arm's first links
    if (with_human) b.add_human(h);
    return b.compile();
  };
  world::State alone(cell(false)), pushed(cell(true));
  VecX q0 = VecX::Zero(7);
  q0[1] = 0.7;  // leaning forward, through the torso
  alone.set_q(q0);
  pushed.set_q(q0);
  VecX u = VecX::Zero(7);
  u[0] = 0.5;  // a slow turn of the first joint, within its limit
  for (int i = 0; i < 500; ++i) {
    alone.command(u);
    alone.step();
    pushed.command(u);
    pushed.step();
  }
  EXPECT_EQ(alone.warnings().joint_overspeed, 0);
  EXPECT_EQ(alone.warnings().joint_pushed, 0);
  EXPECT_LT(alone.warnings().overspeed_max_ratio, 1.0);
  EXPECT_GT(pushed.warnings().joint_overspeed, 0);
  EXPECT_GT(pushed.warnings().overspeed_max_ratio, 2.0);
  EXPECT_GT(pushed.warnings().joint_pushed, 0);
}

// A joint commanded into its position limit stops there, as in kinematic mode: the limit, not
// a contact, holds it off its command, and it is no push (it counted one every step before).
TEST(HumanInWorld, AJointHeldAtItsLimitIsNotPushed) {
  world::ModelBuilder b;
  b.set_settings(world::PhysicsSettings{});  // dynamic
  b.add_robot("left", test::iiwa("left_"), make_pose(Vec3(0, 0, 0.9), Mat3::Identity()));
  world::State st(b.compile());
  VecX q0 = VecX::Zero(7);
  q0[0] = st.model().q_upper[0] - 0.05;
  st.set_q(q0);
  VecX u = VecX::Zero(7);
  u[0] = 1.0;  // into the upper limit, reached after 50 ms
  for (int i = 0; i < 1000; ++i) {
    st.command(u);
    st.step();
  }
  EXPECT_NEAR(st.q()[0], st.model().q_upper[0], 2e-3);
  EXPECT_EQ(st.warnings().joint_pushed, 0);
}

TEST(HumanInWorld, ContactsWithArmsNameTheSegment) {
  HumanSpec h = worker();
  h.start = Vec3(0.22, 0.0, 0.0);  // torso overlapping the arm's first links
  world::State st(arm_and(h));
  bool touched = false;
  for (const auto& c : st.contacts())
    if (c.body_a.rfind("worker/", 0) == 0 || c.body_b.rfind("worker/", 0) == 0) touched = true;
  EXPECT_TRUE(touched);
  st.human_motion(0).leave(0.0, Vec3(3.0, 0.0, 0.0), 1.6);
  st.refresh_humans();
  while (st.human_pose(0).present) st.step();
  for (const auto& c : st.contacts()) EXPECT_EQ(c.body_a.find("worker/"), std::string::npos) << c.body_a;
}

}  // namespace
}  // namespace tg
