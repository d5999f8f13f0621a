// Self-collision pair tables (MoveIt's rules), their use in Bullet and in the distance queries,
// and dynamic-mode tracking on every arm we ship or test with.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "core/json.h"
#include "model/urdf_loader.h"
#include "test_support.h"
#include "world/model.h"
#include "world/proximity.h"
#include "world/self_collision.h"
#include "world/state.h"

namespace tg::world {
namespace {

std::string pair_name(const model::RobotModel& r, const LinkPair& p) {
  return r.links[static_cast<std::size_t>(p.link_a)].name + "/" + r.links[static_cast<std::size_t>(p.link_b)].name;
}

const LinkPair* find(const SelfCollisionTable& t, const model::RobotModel& r, const std::string& a, const std::string& b) {
  for (const LinkPair& p : t.disabled)
    if (pair_name(r, p) == a + "/" + b || pair_name(r, p) == b + "/" + a) return &p;
  return nullptr;
}

TEST(SelfCollision, IiwaTableFollowsMoveItsRules) {
  const model::RobotModel r = test::iiwa();
  const SelfCollisionTable t = compute_self_collision(r);
  EXPECT_EQ(t.links_with_geometry, 8);
  EXPECT_EQ(t.pairs_considered, 28);
  EXPECT_EQ(t.samples, 10000);
  for (int k = 0; k < 7; ++k) {
    const LinkPair* p = find(t, r, "link_" + std::to_string(k), "link_" + std::to_string(k + 1));
    ASSERT_TRUE(p) << k;
    EXPECT_EQ(p->reason, PairReason::Adjacent);
  }
  // link_5's cylinder and link_7's overlap at q = 0 (the wrist is compact): disabled, as in the SRDFs.
  const LinkPair* wrist = find(t, r, "link_5", "link_7");
  ASSERT_TRUE(wrist);
  EXPECT_EQ(wrist->reason, PairReason::Default);
  int checked = 0;
  for (const LinkPair& p : t.disabled) EXPECT_TRUE(t.is_disabled(p.link_b, p.link_a));
  for (int a = 0; a < 8; ++a)
    for (int b = a + 1; b < 8; ++b) checked += t.is_disabled(a, b) ? 0 : 1;
  EXPECT_EQ(checked + static_cast<int>(t.disabled.size()), 28);
  EXPECT_GT(checked, 0);
  // The same every time, and from the cache the second time.
  const SelfCollisionTable again = compute_self_collision(test::iiwa("other_"));
  EXPECT_TRUE(again.from_cache);
  ASSERT_EQ(again.disabled.size(), t.disabled.size());
  for (std::size_t k = 0; k < t.disabled.size(); ++k) {
    EXPECT_EQ(again.disabled[k].link_a, t.disabled[k].link_a);
    EXPECT_EQ(again.disabled[k].reason, t.disabled[k].reason);
  }
  SelfCollisionParams none;
  none.samples = 0;
  const SelfCollisionTable minimal = compute_self_collision(r, none);
  EXPECT_EQ(minimal.disabled.size(), 8u);  // adjacent and default only
}

// The link-pair distances leave out exactly the disabled pairs of one arm, and keep the arm-arm pairs.
TEST(SelfCollision, DistanceQueriesUseTheTable) {
  auto model = test::dual_arm_model(SimMode::Kinematic);
  Proximity prox(model);
  int same = 0, across = 0;
  for (const auto& [i, j] : prox.pair_list()) {
    const int a = model->link_volumes[static_cast<std::size_t>(i)].link, b = model->link_volumes[static_cast<std::size_t>(j)].link;
    EXPECT_FALSE(model->self_collision_disabled(a, b)) << model->tree.link(a).name << " " << model->tree.link(b).name;
    (model->tree.link(a).robot == model->tree.link(b).robot ? same : across) += 1;
  }
  EXPECT_GT(same, 0);
  EXPECT_GT(across, 0);
}

TEST(SelfCollision, SceneOverridesAndTheJsonRoundTrip) {
  test::TempDir dir;
  SelfCollisionOverride o;
  o.source = "scene";
  o.disable = {{"link_0", "link_6"}, {"left_link_1", "link_6"}};
  o.enable = {{"link_5", "link_7"}};
  ModelBuilder b;
  b.add_robot("left", test::iiwa("left_"), Pose::Identity(), o);
  auto m = b.compile();
  const auto& r = m->robots[0].robot;
  const SelfCollisionTable& t = m->self_collision[0];
  ASSERT_TRUE(find(t, r, "left_link_0", "left_link_6"));
  EXPECT_EQ(find(t, r, "left_link_0", "left_link_6")->reason, PairReason::Scene);
  EXPECT_FALSE(find(t, r, "left_link_5", "left_link_7"));
  // Written and read back, it gives the same table with the file as its source.
  const std::string file = dir.file("self_collision.json", self_collision_json(*m));
  SelfCollisionOverride back = read_self_collision_json(file, "left");
  EXPECT_TRUE(back.replace);
  EXPECT_EQ(back.disable.size(), t.disabled.size());
  ModelBuilder b2;
  b2.add_robot("left", test::iiwa("left_"), Pose::Identity(), back);
  auto m2 = b2.compile();
  ASSERT_EQ(m2->self_collision[0].disabled.size(), t.disabled.size());
  for (std::size_t k = 0; k < t.disabled.size(); ++k) {
    EXPECT_EQ(m2->self_collision[0].disabled[k].link_a, t.disabled[k].link_a);
    EXPECT_EQ(m2->self_collision[0].disabled[k].link_b, t.disabled[k].link_b);
    EXPECT_EQ(m2->self_collision[0].disabled[k].reason, PairReason::File);  // not "scene": the file's
  }
  // What it reports says so: the same links and pairs, nothing sampled, the file named.
  const SelfCollisionTable& t2 = m2->self_collision[0];
  EXPECT_EQ(t2.links_with_geometry, t.links_with_geometry);
  EXPECT_EQ(t2.pairs_considered, t.pairs_considered);
  EXPECT_EQ(t2.samples, 0);
  EXPECT_EQ(t2.from_file, back.source);
  EXPECT_NE(self_collision_json(*m2).find("\"from_file\""), std::string::npos);
  // Bad overrides name what is wrong.
  auto compile_error = [](SelfCollisionOverride bad) {
    ModelBuilder mb;
    mb.add_robot("left", test::iiwa("left_"), Pose::Identity(), std::move(bad));
    return test::error_of([&] { mb.compile(); });
  };
  SelfCollisionOverride unknown;
  unknown.source = "s.json";
  unknown.disable = {{"link_9", "link_1"}};
  const std::string e = compile_error(unknown);
  EXPECT_NE(e.find("s.json: robot 'left': self-collision pair names link 'link_9', which it does not have (links: link_0, link_1"),
            std::string::npos)
      << e;
  SelfCollisionOverride geometryless;
  geometryless.disable = {{"tool", "link_1"}};
  EXPECT_NE(compile_error(geometryless).find("'tool', which has no collision geometry"), std::string::npos);
  EXPECT_NE(test::error_of([&] { read_self_collision_json(dir.file("bad.json", "{\"robots\": []}"), "left"); })
                .find("bad.json: not a self-collision table"),
            std::string::npos);
  // A file's only entry serves any robot; with several, the robot's name picks one.
  EXPECT_TRUE(read_self_collision_json(file, "right").replace);
  const std::string two = dir.file("two.json", R"({"robots": [{"robot": "a", "disabled": []}, {"robot": "b", "disabled": []}]})");
  EXPECT_NE(test::error_of([&] { read_self_collision_json(two, "right"); }).find("two.json: no entry for robot 'right' (it has 'a', 'b')"),
            std::string::npos);
}

// Dynamic mode tracks: joint 1 at 0.2 rad/s for 1 s moves 0.2 rad within 1 %, the others drift
// less than 1 mrad (before the table, Bullet pushed apart links that overlap at every pose).
void expect_tracks(const std::string& urdf, const std::string& name) {
  model::UrdfOptions uo;
  uo.load_visual_meshes = false;
  ModelBuilder b;
  PhysicsSettings s;
  s.mode = SimMode::Dynamic;
  b.set_settings(s);
  b.add_robot("r", model::load_urdf_file(urdf, uo), make_pose(Vec3(0, 0, 1.0), Mat3::Identity()));
  auto m = b.compile();
  State st(m);
  const VecX q0 = st.q();
  VecX u = VecX::Zero(m->dof());
  u[0] = 0.2;
  for (int k = 0; k < 1000; ++k) {
    st.command(u);
    st.step();
  }
  const VecX dq = st.q() - q0;
  EXPECT_NEAR(dq[0], 0.2, 0.002) << name;
  EXPECT_LT(dq.tail(m->dof() - 1).cwiseAbs().maxCoeff(), 1e-3) << name;
  EXPECT_EQ(st.warnings().joint_overspeed, 0) << name;
}

TEST(SelfCollision, DynamicModeTracksOnShippedArms) {
  for (const char* f : {"robots/iiwa14.urdf", "robots/ur10.urdf"}) expect_tracks(test::root_path(f), f);
}

TEST(SelfCollision, DynamicModeTracksOnSharedArms) {
  TG_REQUIRE_SHARED(root, "");
  for (const auto& r : test::kSharedRobots) expect_tracks(root + r.urdf, r.name);
}

}  // namespace
}  // namespace tg::world
