// The twin's step: typed object ids, the render snapshot, the stages and their timings, and the
// coexistence episode run in C++ alone, against the Lua scene with the same seed.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>

#include "coexistence_cell.h"
#include "core/cpu.h"
#include "core/hash.h"
#include "scene_support.h"
#include "tuning/episode.h"
#include "twin/object_id.h"
#include "twin/snapshot.h"

namespace tg {
namespace {

std::shared_ptr<twin::RenderDevice> device_or_skip(std::string* why) { return twin::RenderDevice::create(why); }

TEST(ObjectId, EncodesAndDecodesEveryKind) {
  for (const twin::ObjectId id : {twin::ObjectId{twin::ObjectKind::Link, 0, -1}, twin::ObjectId{twin::ObjectKind::Link, 37, -1},
                                  twin::ObjectId{twin::ObjectKind::Floor, -1, -1}, twin::ObjectId{twin::ObjectKind::Prop, 5, -1},
                                  twin::ObjectId{twin::ObjectKind::Human, 2, 11}}) {
    const std::int32_t code = twin::encode_object(id);
    EXPECT_GT(code, 0);
    EXPECT_EQ(twin::decode_object(code), id) << twin::object_kind_name(id.kind);
  }
  EXPECT_EQ(twin::encode_object({}), 0);
  EXPECT_EQ(twin::decode_object(0).kind, twin::ObjectKind::Background);
  EXPECT_EQ(twin::decode_object(-5).kind, twin::ObjectKind::Background);
  EXPECT_STREQ(twin::object_kind_name(twin::ObjectKind::Human), "human");
}

TEST(SceneSnapshot, EveryInstanceCarriesItsTypedId) {
  const auto model = test::coexistence_model();
  twin::SceneSnapshot snap(model);
  world::State s(model);
  const render::Snapshot& r = snap.posed(s);
  ASSERT_EQ(r.instances.size(), snap.ids().size());
  int links = 0, props = 0, humans = 0, floors = 0;
  for (std::size_t k = 0; k < r.instances.size(); ++k) {
    EXPECT_EQ(twin::decode_object(r.instances[k].object_id), snap.ids()[k]);
    switch (snap.ids()[k].kind) {
      case twin::ObjectKind::Link: ++links; break;
      case twin::ObjectKind::Prop: ++props; break;
      case twin::ObjectKind::Human: ++humans; break;
      case twin::ObjectKind::Floor: ++floors; break;
      case twin::ObjectKind::Background: ADD_FAILURE() << "an instance without an id"; break;
    }
  }
  EXPECT_GT(links, 14);
  EXPECT_EQ(props, 2);
  EXPECT_EQ(humans, world::kHumanSegments);  // one stretched capsule mesh per segment
  EXPECT_EQ(floors, 1);
  // Background frames hide the movers; the next posed() brings them back.
  const render::Snapshot& bg = snap.posed_without_movers(s, {});
  for (std::size_t k = 0; k < bg.instances.size(); ++k) {
    const bool mover = snap.ids()[k].kind == twin::ObjectKind::Link || snap.ids()[k].kind == twin::ObjectKind::Human;
    EXPECT_EQ(bg.instances[k].X_WM.translation().x() > 1e5, mover) << k;
  }
  // Back in place, except the humans not present (the coexistence cell's worker arrives later).
  const render::Snapshot& again = snap.posed(s);
  for (std::size_t k = 0; k < again.instances.size(); ++k) {
    if (snap.ids()[k].kind == twin::ObjectKind::Human && !s.human_pose(0).present) continue;
    EXPECT_LT(again.instances[k].X_WM.translation().norm(), 1e5) << k;
  }
}

TEST(CapsuleCore, SpansItsAxis) {
  Pose X;
  Eigen::Vector3f scale;
  twin::capsule_core_pose(Vec3(1, 0, 0), Vec3(1, 0, 2), X, scale);
  EXPECT_NEAR((X.translation() - Vec3(1, 0, 1)).norm(), 0, 1e-12);
  EXPECT_FLOAT_EQ(scale.z(), 2.0f);
  EXPECT_NEAR((X.linear() * Vec3::UnitZ() - Vec3::UnitZ()).norm(), 0, 1e-12);
}

// Every stage of the chain runs in the step and is timed by it, once per step (the sensing
// ones once per frame set); the script stage excludes what the callback ran itself.
TEST(TwinStep, StagesRunInOrderAndTimeThemselves) {
  std::string why;
  auto device = device_or_skip(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  test::CoexistenceEpisode e = test::coexistence_episode(device, 1.0);
  struct Script : twin::StepHooks {
    int calls = 0;
    bool script(twin::Twin& d) override {
      ++calls;
      // A stage run inside the callback is counted as that stage, not as script time.
      ScopedStage inner(d.state().timings(), Stage::Distance);
      return true;
    }
  } script;
  const tuning::EpisodeRun run = tuning::run_episode(*e.twin, 0.5, &script);
  EXPECT_EQ(run.steps, 500);
  EXPECT_EQ(script.calls, 500);
  const StageTimings& t = e.twin->state().timings();
  auto count = [&](Stage s) { return t[static_cast<std::size_t>(s)].count; };
  // 30 Hz over 0.5 s: ticks at 1/30 ... 14/30 (t = 0 was rendered when the cameras were attached).
  EXPECT_EQ(count(Stage::Sense), 15);  // 1 on attaching + 14 frame sets
  EXPECT_EQ(count(Stage::Perceive), 14);
  EXPECT_EQ(count(Stage::Volumes), 14);
  EXPECT_EQ(count(Stage::Distance), 1000);  // the step's and the callback's own
  EXPECT_EQ(count(Stage::Control), 500);
  EXPECT_EQ(count(Stage::Record), 500);
  EXPECT_EQ(count(Stage::Script), 500);
  EXPECT_EQ(count(Stage::Act), 500);
  EXPECT_EQ(count(Stage::View), 0);  // no frames or video asked for
  EXPECT_EQ(e.perception->updates(), 14);
  // The perception chain's own sub-stages add up to the perceive and volumes stages.
  const auto& pt = e.perception->chain().timings();
  EXPECT_EQ(pt.volumes.count, 14);
  EXPECT_LE(pt.volumes.total_s, t[static_cast<std::size_t>(Stage::Volumes)].total_s + 1e-9);
  EXPECT_LE(pt.clustering.total_s + pt.background.total_s + pt.cloud.total_s + pt.self_filter.total_s,
            t[static_cast<std::size_t>(Stage::Perceive)].total_s + 1e-9);
}

// A step whose script hook says stop does not act.
TEST(TwinStep, ScriptCanEndTheRunBeforeActing) {
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  twin::Twin t(model);
  struct Stop : twin::StepHooks {
    bool script(twin::Twin& d) override { return d.state().steps() < 3; }
  } stop;
  const tuning::EpisodeRun r = tuning::run_episode(t, 1.0, &stop);
  EXPECT_TRUE(r.stopped);
  EXPECT_EQ(r.steps, 3);
  EXPECT_EQ(t.state().steps(), 3);
}

TEST(TwinStep, ErrorsSayWhat) {
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  twin::Twin t(model);
  sensors::CameraSpec spec;
  spec.link = "left_link_9";
  auto cam = std::make_shared<sensors::Camera>(spec);
  EXPECT_NE(test::error_of([&] { t.attach_camera(cam); }).find("unknown link 'left_link_9'"), std::string::npos);
  spec.link.clear();
  auto cam2 = std::make_shared<sensors::Camera>(spec);
  EXPECT_EQ(test::error_of([&] { t.attach_camera(cam2); }), "rendering is not available for this simulation");
  twin::ControlSetup cs;
  cs.source = twin::ControlSetup::Source::Perceived;
  EXPECT_NE(test::error_of([&] { t.attach_controller(nullptr, cs); }).find("need a tg.perception"), std::string::npos);
  cs.source = twin::ControlSetup::Source::Known;
  cs.delay = -1;
  EXPECT_NE(test::error_of([&] { t.attach_controller(nullptr, cs); }).find("delay must be between 0 and 10000"), std::string::npos);
  twin::PerceptionSetup ps;
  ps.background_frames = 0;
  EXPECT_NE(test::error_of([&] { twin::validate(ps); }).find("background_frames must be 1..1000"), std::string::npos);
  auto other = test::dual_arm_model(world::SimMode::Kinematic);
  auto channel = std::make_shared<twin::ControlChannel>(other, control::ControllerParams{});
  EXPECT_NE(test::error_of([&] { t.attach_controller(channel, {}); }).find("belongs to another model"), std::string::npos);
  EXPECT_NE(test::error_of([&] { tuning::run_episode(t, -1.0); }).find("duration must be"), std::string::npos);
}

// Contacts as ISO/TS 15066 counts them: a person standing inside the left arm touches it; an
// arm held still is a contact with a stopped robot, one driven through the person a contact
// while moving (the link point's speed at the contact above 0.01 m/s).
TEST(Metrics, ContactsWhileMovingAndWhileStopped) {
  EXPECT_EQ(test::run_scene(R"(
local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
tg.add_human{ name = "w", xyz = { 0.55, 0.35, 0 }, heading_deg = 180 }
local model = tg.compile()
local function episode(move)
  local sim = model:new_state()
  sim:set_q(dual.home, "left"); sim:set_q(dual.home, "right")
  local ctl = tg.controller(model)
  local p = sim:link_pose("left_tool")
  local target = move and { p.pos[1] - 0.2, p.pos[2], p.pos[3] } or p.pos
  ctl:pose_task{ name = "t", link = "left_tool", reference = { kind = "fixed", xyz = target, quat = p.quat } }
  sim:attach_controller(ctl)
  local m = tg.metrics(sim, ctl, { track = "t", human_every = 5 })
  return m:figures(sim:run(0.5))
end
local held, moved = episode(false), episode(true)
assert(held.min_true_distance_m < 0 and held.contacts == 1, "the person should touch the held arm")
assert(held.contacts_while_moving == 0 and held.contacts_while_stopped == 1, "held: " .. held.contacts_while_moving)
assert(held.contact_speed_max_mps < 0.01 and held.min_true_distance_at_s >= 0)
assert(moved.contacts == 1 and moved.contacts_while_moving == 1 and moved.contacts_while_stopped == 0)
assert(moved.contact_speed_max_mps > 0.05, moved.contact_speed_max_mps)
assert(moved.first_moving_contact_at_s == moved.first_contact_at_s)
)"),
            "");
}

// Every sample of the true distance counts: the trace's rows between the human samples
// (trace_every 3, human_every 5) join the minimum and the contacts, so that the figures never
// say less than the trace shows; and the perception margin is taken at the samples, not at
// the trace rows, so that a sparser trace does not flatter it.
TEST(Metrics, EverySampleOfTheTrueDistanceCounts) {
  EXPECT_EQ(test::run_scene(R"(
local dual = require("dual_arm")
local cell = dual.build{ mode = "kinematic" }
tg.add_human{ name = "w", xyz = { 3.0, 3.0, 0 }, heading_deg = -90 }
local model = tg.compile()
local function episode(trace_every)
  local sim = model:new_state()
  sim:set_q(dual.home, "left"); sim:set_q(dual.home, "right")
  local start = sim:link_pose(cell.left_tool)
  local p = start.pos
  local ctl = tg.controller(model)
  ctl:pose_task{ name = "t", link = cell.left_tool, reference = start }
  ctl:avoidance{ name = "a", robot = "left" }
  sim:attach_controller(ctl)
  local m = tg.metrics(sim, ctl, { track = "t", avoid = { "a" }, human_every = 5, trace_every = trace_every })
  local w = sim:human("w")
  w:place({ p[1] + 0.14, p[2] + 3.0 }, -90)
  w:walk_to({ p[1] + 0.14, p[2] - 3.0 }, 2.5)
  local f = m:figures(sim:run(4.0))
  local low = math.huge
  for _, d in ipairs(m:trace().true_distance) do if d == d and d < low then low = d end end
  sim:close()
  return f, low
end
local f3, low3 = episode(3)
assert(f3.min_true_distance_m <= low3, string.format("figure %.6f above the trace's %.6f", f3.min_true_distance_m, low3))
assert(f3.contacts >= 1, "the walk goes through the arm")
local f1, low1 = episode(1)
assert(f1.min_true_distance_m == low1, "every step sampled: the figure is the trace's minimum")
local f5 = episode(5)
local f50 = episode(50)
-- Nothing is perceived here (no cameras, no known obstacles) while the worker walks through
-- the arm: unseen, so not conservative, and the same whatever the trace keeps.
assert(f5.perception_unseen_s > 0 and not f5.perception_conservative, f5.perception_unseen_s)
assert(f5.perception_unseen_s == f50.perception_unseen_s and f5.perception_blind_s == f50.perception_blind_s,
       "the margin depends on the trace's rows")
assert(f5.contacts == f50.contacts and f5.contact_time_s == f50.contact_time_s)
)"),
            "");
}

// human:point(name, t): a keypoint at a time of the timeline queued so far, as the simulation
// shows it when it gets there; a reach beyond the arm's length stops short of its target.
TEST(HumanBinding, PointAtATimeOfTheTimelineShowsAReachFallingShort) {
  EXPECT_EQ(test::run_scene(R"(
require("dual_arm").build{ mode = "kinematic" }
tg.add_human{ name = "w", xyz = { 2.5, 0.0, 0 }, heading_deg = 180 }
local sim = tg.compile():new_state()
local w = sim:human("w")
local function dist(a, b) return math.sqrt((a[1] - b[1]) ^ 2 + (a[2] - b[2]) ^ 2 + (a[3] - b[3]) ^ 2) end
local s0 = w:point("shoulder_r")
local near, far = { s0[1] - 0.45, s0[2], s0[3] - 0.1 }, { s0[1] - 1.5, s0[2], s0[3] }
local t1 = w:reach("right", near, 0.5)
local t2 = w:lower("right", 0.5)
local t3 = w:reach("right", far, 0.5)
assert(dist(w:point("hand_r", t1), near) < 1e-6, "a target within reach is reached: " .. dist(w:point("hand_r", t1), near))
local short = dist(w:point("hand_r", t3), far)
assert(short > 0.7 and short < 1.0, "the far target: " .. short)
assert(w:points(t3).hand_r[1] == w:point("hand_r", t3)[1])
sim:run(t3)
assert(dist(w:point("hand_r"), w:point("hand_r", t3)) < 1e-9, "the timeline's pose is not the simulation's")
local ok, e = pcall(w.point, w, "hand_r", 0 / 0)
assert(not ok and e:find("finite"), e)
)"),
            "");
}

// The optimizers count a generation's failures among the episodes evaluated in it: elitism
// puts the hall of fame in place of the worst offspring, which a failure (f = 0) always is, so
// counting the population afterwards lost them (and counted carried-over ones again).
TEST(Optimizers, CountEveryFailedEpisodeOfAGeneration) {
  EXPECT_EQ(test::run_scene(R"(
tg.param("a", { default = 0.5, min = 0, max = 1, tune = true })
tg.param("b", { default = 0.5, min = 0, max = 1, tune = true })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p)
  if (p.a * 1000) % 2 < 0.6 then error("diverged") end
  return { f = 1 - (p.a - 0.3) ^ 2 - (p.b - 0.6) ^ 2 }
end)
if tg.tuning() then return end
local genes = { { name = "a", lo = 0, hi = 1 }, { name = "b", lo = 0, hi = 1 } }
for _, method in ipairs { "ga", "cmaes" } do
  local failed, reported = 0, 0
  require(method).run { genes = genes, population = 20, generations = 8, seed = 3,
    evaluate = function(pop)
      local r = tg.evaluate(pop, { threads = 1 })
      for _, x in ipairs(r) do if x.failure then failed = failed + 1 end end
      return r
    end,
    on_generation = function(state) reported = reported + state.failures end }
  assert(failed > 3, method .. ": the scene should fail now and then, failed " .. failed)
  assert(reported == failed, string.format("%s: %d failed episodes, %d reported", method, failed, reported))
end
)"),
            "");
}

// A run's real-time factor is its own simulated time over its own wall time: the seconds a
// state ran before (a settling phase, an earlier run) are not lent to it.
TEST(Metrics, RealTimeFactorCountsOnlyTheRunsOwnTime) {
  EXPECT_EQ(test::run_scene(R"(
local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
local model = tg.compile()
local sim = model:new_state()
local ctl = tg.controller(model)
local p = sim:link_pose("left_tool")
ctl:pose_task{ name = "t", link = "left_tool", reference = { kind = "fixed", xyz = p.pos, quat = p.quat } }
sim:attach_controller(ctl)
local m = tg.metrics(sim, ctl, { track = "t" })
sim:run(0.3)
local run = sim:run(0.1)
assert(run.steps == 100, run.steps)
assert(math.abs(run.sim_s - 0.1) < 1e-9, "sim_s " .. run.sim_s)
assert(math.abs(run.t_end - 0.4) < 1e-9, "t_end " .. run.t_end)
assert(run.wall_s > 0, run.wall_s)
local f = m:figures(run)
assert(math.abs(f.sim_time_s - 0.1) < 1e-9, "sim_time_s " .. f.sim_time_s)
assert(math.abs(f.real_time_factor - run.sim_s / run.wall_s) <= 1e-9 * f.real_time_factor, f.real_time_factor)
)"),
            "");
}

// A box in a person's hand is the person's: the held arm touched by the box alone (the hand
// itself stays clear) is a contact, named as the box's, and Bullet sees the same contact.
TEST(Metrics, ACarriedBoxTouchesAsThePerson) {
  EXPECT_EQ(test::run_scene(R"(
local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
tg.add_human{ name = "w", xyz = { 1.45, 0.35, 0 }, heading_deg = 180, box = { 0.4, 0.2, 0.25 } }
local model = tg.compile()
local function episode(carry)
  local sim = model:new_state()
  sim:set_q(dual.home, "left"); sim:set_q(dual.home, "right")
  local ctl = tg.controller(model)
  local p = sim:link_pose("left_tool")
  ctl:pose_task{ name = "t", link = "left_tool", reference = { kind = "fixed", xyz = p.pos, quat = p.quat } }
  sim:attach_controller(ctl)
  local w = sim:human("w")
  w:carry(carry)
  w:reach("right", { p.pos[1] + 0.2, p.pos[2], p.pos[3] - 0.1 }, 0.5)
  local m = tg.metrics(sim, ctl, { track = "t", human_every = 5 })
  local f = m:figures(sim:run(1.0))
  local touching = {}
  for _, c in ipairs(sim:contacts()) do touching[c.a] = true; touching[c.b] = true end
  sim:close()
  return f, touching
end
local with, bullet = episode(true)
local without = episode(false)
assert(with.contacts == 1 and with.contacts_while_stopped == 1 and with.contacts_while_moving == 0, "contacts " .. with.contacts)
assert(with.min_true_distance_m < -0.03 and with.min_true_distance_part == "w/box", with.min_true_distance_part)
assert(with.first_contact_part == "w/box", with.first_contact_part)
assert(bullet["w/box"], "Bullet has no contact with the box")
assert(without.contacts == 0 and without.min_true_distance_m > 0.1, "without the box: " .. without.min_true_distance_m)
assert(without.first_contact_part == "" and without.min_true_distance_part:find("^w/"), without.min_true_distance_part)
)"),
            "");
}

// ctl:run drives the simulation with its controller for its run only; the controller attached
// before (and its obstacles) drive it again afterwards.
TEST(TwinStep, CtlRunRestoresTheAttachedController) {
  EXPECT_EQ(test::run_scene(R"(
require("dual_arm").build{ mode = "kinematic" }
local model = tg.compile()
local sim = model:new_state()
local function controller(name)
  local c = tg.controller(model)
  c:pose_task{ name = name, link = "left_tool", reference = sim:link_pose("left_tool") }
  return c
end
local attached, runner = controller("hold"), controller("run")
sim:attach_controller(attached)
sim:set_obstacles({ { points = { { 0.8, 0.3, 1.1 } }, radius = 0.05 } })
local rec = runner:run(sim, 0.01)
assert(rec.steps == 10 and runner:solver().rows > 0)
assert(attached:solver().rows == 0, "the attached controller ran during ctl:run")
sim:step()
assert(attached:solver().rows > 0, "the attached controller was not attached again")
local ok, e = pcall(tg.metrics, sim, runner, { track = "nope" })
assert(not ok and e:find("track task 'nope' is not a task"), e)
)"),
            "");
}

// The acceptance of the twin's step: the default scene's episode, assembled in C++ with no Lua
// state, gives the same figures as `twinguard run` of scenes/coexistence.lua with the same seed.
TEST(CoexistenceEpisode, CppEpisodeEqualsTheLuaScene) {
  std::string why;
  auto device = device_or_skip(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  const double duration = 8.0;
  test::CoexistenceEpisode e = test::coexistence_episode(device, duration);
  const tuning::EpisodeRun run = tuning::run_episode(*e.twin, duration);
  ASSERT_EQ(run.steps, 8000);
  const std::vector<tuning::Figure> figures = e.metrics->figures(run.wall_s, run.sim_s);

  test::TempDir d;
  const test::CliResult r = test::run_twinguard("run --set duration=8 --set compare=false --set video=false --set screens=0 --seed 1 --out " +
                                                    d.path("co"), "ASAN_OPTIONS=detect_leaks=0");
  ASSERT_EQ(r.code, 0) << r.out;
  const JsonValue lua = *read_json_file(d.path("co/metrics.json")).find("metrics");
  // The scene's names for the engine's figures.
  const std::vector<std::pair<const char*, const char*>> names = {
      {"min_true_distance_m", "min_true_distance_m"},
      {"min_perceived_distance_m", "min_perceived_distance_m"},
      {"tracking_rms_outside_m", "tracking_rms_left_outside_m"},
      {"tracking_rms_avoiding_m", "tracking_rms_left_avoiding_m"},
      {"follow_rms_outside_m", "tracking_rms_right_outside_m"},
      {"follow_rms_avoiding_m", "tracking_rms_right_avoiding_m"},
      {"avoidance_time_s", "avoidance_time_s"},
      {"recurrence", "recurrence"},
      {"avoidance_off_at_s", "avoidance_off_at_s"},
      {"tracking_band_m", "tracking_band_m"},
      {"max_joint_speed_ratio", "max_joint_speed_ratio"},
      {"perception_blind_s", "perception_blind_s"},
      {"acceleration_rms_avoiding_mps2", "left_acceleration_rms_avoiding"},
  };
  int compared = 0;
  for (const auto& f : figures)
    for (const auto& [ours, theirs] : names)
      if (f.name == ours) {
        const JsonValue* v = lua.find(theirs);
        ASSERT_TRUE(v) << theirs << " missing from the scene's metrics";
        if (std::isnan(f.number)) {  // none (e.g. the avoidance still on at the end): null in JSON
          EXPECT_EQ(v->type(), JsonValue::Type::Null) << theirs;
        } else {
          ASSERT_TRUE(v->is_number()) << theirs << " is not a number in the scene's metrics";
          EXPECT_EQ(f.number, v->number()) << ours << " (C++) against " << theirs << " (Lua)";
        }
        ++compared;
      }
  EXPECT_EQ(compared, static_cast<int>(names.size()));
  EXPECT_EQ(lua.find("min_true_distance_link")->string(), figures[1].text);
  EXPECT_EQ(lua.find("camera_frames")->number(), static_cast<double>(e.cameras[0]->frame_count()));
  // Something happened: the worker was perceived and came near within 8 s.
  EXPECT_LT(figures[0].number, 3.0);
}

// Box2D's test_determinism: the final state of a fixed episode hashes to a pinned value, on one
// thread and on two at once. When a change alters the simulation on purpose, run
// `build/tests/twin_test --gtest_filter='Determinism.*'`, check that the new behaviour is
// intended, and write the hash it prints here.
// (Text figures carry no number and are left out.)
constexpr std::uint64_t kCoexistenceHash = 0x63f389f8c7bb3382ull;

std::uint64_t episode_hash(const std::shared_ptr<twin::RenderDevice>& device) {
  test::CoexistenceEpisode e = test::coexistence_episode(device, 3.5, 1, 10, 0.0);
  tuning::run_episode(*e.twin, 3.5);
  Hasher h;
  const std::uint64_t state = e.twin->state().hash();
  h.add_bytes(&state, sizeof state);
  for (const auto& v : e.perception->chain().obstacles()) {
    for (const Vec3& p : v.points) h.add(std::span<const double>(p.data(), 3));
    h.add(v.radius);
  }
  for (const auto& f : e.metrics->figures(1.0, 1.0))
    if (f.kind != tuning::Figure::Kind::Text && f.name != "wall_time_s" && f.name != "real_time_factor") h.add(f.number);
  return h.value();
}

TEST(Determinism, CoexistenceEpisodeHashIsPinnedOnOneAndTwoThreads) {
  std::string why;
  auto device = device_or_skip(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  const std::uint64_t one = episode_hash(device);
  std::uint64_t two[2] = {0, 0};
  std::string errors[2];
  std::vector<std::thread> pool;
  for (int k = 0; k < 2; ++k)
    pool.emplace_back([&, k] {
      std::string w;
      auto dev = twin::RenderDevice::create(&w);  // a GL context per thread
      if (!dev) errors[k] = w;
      else two[k] = episode_hash(dev);
    });
  for (auto& t : pool) t.join();
  ASSERT_EQ(errors[0] + errors[1], "");
  EXPECT_EQ(two[0], one) << "thread 1 of 2 differs from the single-threaded run";
  EXPECT_EQ(two[1], one) << "thread 2 of 2 differs from the single-threaded run";
  char hex[24];
  std::snprintf(hex, sizeof hex, "0x%016llxull", static_cast<unsigned long long>(one));
  EXPECT_EQ(one, kCoexistenceHash) << "the coexistence episode changed: its hash is now " << hex
                                   << "; if the change is intended, write it into kCoexistenceHash";
}

// The hot loops' baseline build (core/cpu.h: rasterizer, depth noise, the cloud's rows and
// the background mask) gives the same episode as the AVX2 build the test above runs where the
// CPU has it: the pinned hash on either.
TEST(Determinism, CoexistenceEpisodeHashIsPinnedOnTheBaselineBuild) {
  std::string why;
  auto device = device_or_skip(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  const bool had = cpu::avx2();
  cpu::set_avx2(false);
  const std::uint64_t baseline = episode_hash(device);
  cpu::set_avx2(had);
  char hex[24];
  std::snprintf(hex, sizeof hex, "0x%016llxull", static_cast<unsigned long long>(baseline));
  EXPECT_EQ(baseline, kCoexistenceHash) << "the baseline build gives another episode: its hash is " << hex
                                        << (had ? " (the AVX2 build ran the test above)" : "");
}

// A GA generation (scenes/step_pole.lua, 6 individuals evaluated, selected and bred once, seed
// 5): its ga.csv, on one worker thread and on two, hashes to a pinned value. Update it as above.
constexpr std::uint64_t kGaGenerationHash = 0x10052c8e55b4e313ull;

// ga.csv of `twinguard optimize SCENE --generations 1 ... --threads T` (the test fails on a
// non-zero exit).
std::string one_generation(const test::TempDir& d, const std::string& scene, const std::string& args, int threads) {
  const std::string out = d.path("ga" + std::to_string(threads));
  const test::CliResult r = test::run_twinguard("optimize " + test::root_path(scene) + " --generations 1 --quiet " + args +
                                                " --threads " + std::to_string(threads) + " --out " + out);
  EXPECT_EQ(r.code, 0) << r.out;
  std::ifstream in(out + "/ga.csv");
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(Determinism, GaGenerationHashIsPinnedOnOneAndTwoThreads) {
  test::TempDir d;
  std::string csv[2];
  for (int threads : {1, 2}) csv[threads - 1] = one_generation(d, "scenes/step_pole.lua", "--population 6 --seed 5", threads);
  ASSERT_FALSE(csv[0].empty());
  EXPECT_EQ(csv[1], csv[0]) << "two worker threads gave another generation than one";
  Hasher h;
  h.add_bytes(csv[0].data(), csv[0].size());
  char hex[24];
  std::snprintf(hex, sizeof hex, "0x%016llxull", static_cast<unsigned long long>(h.value()));
  EXPECT_EQ(h.value(), kGaGenerationHash) << "the GA generation changed: its hash is now " << hex
                                          << "; if the change is intended, write it into kGaGenerationHash\n" << csv[0];
}

// The GA on the whole chain (scenes/coexistence.lua as a tuning scene): every individual a
// perceived-obstacle episode rendered by its worker's own device. One worker thread and two
// give the same generation, byte for byte.
TEST(Determinism, FullChainGaIsTheSameOnOneAndTwoThreads) {
  std::string why;
  if (!device_or_skip(&why)) GTEST_SKIP() << "no EGL display: " << why;
  test::TempDir d;
  std::string csv[2];
  for (int threads : {1, 2})
    csv[threads - 1] = one_generation(d, "scenes/coexistence.lua", "--population 3 --seed 3 --set duration=2.5 --set arrive=0", threads);
  ASSERT_FALSE(csv[0].empty());
  EXPECT_EQ(csv[1], csv[0]) << "two worker threads gave another generation than one";
}

}  // namespace
}  // namespace tg
