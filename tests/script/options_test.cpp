// The options tables of the Lua bindings: an unknown key names itself and every known one, a
// value of the wrong type names the function and the field, and the engine's rules reach Lua
// in the engine's own words.
#include <gtest/gtest.h>

#include "recorded/perceive.h"
#include "script/runtime.h"
#include "test_support.h"

namespace tg::script {
namespace {

// The error of running `code` as a scene ("" when it ran).
std::string error_of_scene(const std::string& code) {
  test::TempDir dir;
  RunOptions o;
  o.scene_path = dir.file("scene.lua", code);
  o.root = TWINGUARD_ROOT_DIR;
  Runtime rt(o);
  try {
    rt.run();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// The kinematic dual-arm cell, a controller and a simulation (lines 1-6 of each scene).
const std::string kCell = R"(local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
local model = tg.compile()
local sim = model:new_state()
local ctl = tg.controller(model)
local fixed = { kind = "fixed", xyz = { 0.6, 0.3, 1.2 } }
)";

// Expects `scene` to fail at line `line` with exactly `message` (after "scene.lua:LINE: ").
void expect_error(const std::string& scene, int line, const std::string& message) {
  const std::string e = error_of_scene(scene);
  const std::string at = "scene.lua:" + std::to_string(line) + ": ";
  const std::size_t p = e.find(at);
  ASSERT_NE(p, std::string::npos) << e;
  EXPECT_EQ(e.substr(p + at.size(), e.find('\n', p) - p - at.size()), message);
}

TEST(Options, UnknownKeysNameThemselvesAndTheKnownOnes) {
  expect_error("tg.add_prop{ name = 'box', knd = 'static', size = { 1, 1, 1 } }\n", 1,
               "tg.add_prop: unknown option 'knd' (known: name, shape, size, radius, length, kind, mass, color, xyz, pos, rpy, "
               "quat)");
  expect_error("tg.add_human{ name = 'w', hieght = 1.8 }\n", 1,
               "tg.add_human: unknown option 'hieght' (known: name, height, xyz, heading_deg, color, present, box, box_hand, box_color)");
  expect_error(kCell + "tg.controller(model, { lamda_max = 1 })\n", 7,
               "tg.controller: unknown option 'lamda_max' (known: eps, lambda_max, damping, weight_outputs, position_margin, "
               "velocity_scale, avoidance, acceleration, rho)");
  expect_error(kCell + "ctl:pose_task{ name = 'track', link = 'left_tool', reference = fixed, Kp = 99 }\n", 7,
               "ctl:pose_task('track'): unknown option 'Kp' (known: name, link, reference, kp, ybar, w)");
  expect_error(kCell + "ctl:keep_parallel{ name = 'keep', link = 'right_tool', other = 'left_tool', wieght = 1 }\n", 7,
               "ctl:keep_parallel('keep'): unknown option 'wieght' (known: name, link, other, kp, ybar, w)");
  expect_error(kCell + "ctl:avoidance{ name = 'avoid', robot = 'left', d_0 = 0.3 }\n", 7,
               "ctl:avoidance('avoid'): unknown option 'd_0' (known: name, robot, links, kp, ybar, d0, alpha, ds, xi)");
  expect_error("tg.camera{ widht = 320 }\n", 1,
               "tg.camera: unknown option 'widht' (known: width, height, fov_deg, fx, fy, cx, cy, near, far, eye, target, xyz, "
               "pos, rpy, quat, name, link, rate_hz, noise, seed, images, faults)");
  expect_error(kCell + "tg.metrics(sim, ctl, { trak = 'track' })\n", 7,
               "tg.metrics: unknown option 'trak' (known: track, follow, avoid, link, warmup, human_every, trace_every, "
               "calm_radius, window, attach)");
  expect_error(kCell + "ctl:run(sim, 0.01, { evry = 2 })\n", 7, "ctl:run: unknown option 'evry' (known: obstacles, record, every)");
  expect_error(kCell + "ctl:update(sim, {}, { refesh = false })\n", 7, "ctl:update: unknown option 'refesh' (known: refresh, delay)");
  expect_error(kCell + "sim:attach_controller(ctl, { dealy = 2 })\n", 7,
               "sim:attach_controller: unknown option 'dealy' (known: obstacles, delay, ssm)");
  expect_error("tg.physics{ rte = 500 }\n", 1, "tg.physics: unknown option 'rte' (known: rate, mode, gravity, floor, self_collision, self_collision_samples)");
  expect_error("tg.tracker{ max_mised = 2 }\n", 1,
               "tg.tracker: unknown option 'max_mised' (known: r_init, r_step, n_max, match_distance, drop_distance, max_missed)");
  expect_error("tg.plot{ file = 'p.png', series = {}, hieght = 700 }\n", 1,
               "tg.plot: unknown option 'hieght' (known: file, title, xlabel, ylabel, width, height, ylabel_right, series)");
  expect_error("tg.evaluate({}, { thread = 2 })\n", 1, "tg.evaluate: unknown option 'thread' (known: threads, timeout, seeds)");
  expect_error("tg.param('x', { default = 1, integer = true })\n", 1,
               "tg.param('x'): unknown option 'integer' (known: default, min, max, choices, doc, tune, live)");
}

TEST(Options, LiveTargetsNeedATunableParameterAndATaskField) {
  expect_error("tg.param('k', { default = 1.0, min = 0, max = 2, live = { 'avoid.kp' } })\n", 1,
               "tg.param('k'): live needs tune = true (the value is an episode parameter)");
  expect_error("tg.param('k', { default = 1.0, min = 0, max = 2, tune = true, live = { 'avoid' } })\n", 1,
               "tg.param('k'): live target 'avoid' must be TASK.FIELD with FIELD one of kp, ybar, w, d0, alpha, ds, xi");
  expect_error("tg.param('k', { default = 1.0, min = 0, max = 2, tune = true, live = { 'avoid.gain' } })\n", 1,
               "tg.param('k'): live target 'avoid.gain' must be TASK.FIELD with FIELD one of kp, ybar, w, d0, alpha, ds, xi");
  expect_error("tg.param('k', { default = 1.0, min = 0, max = 2, tune = true, live = { '.kp' } })\n", 1,
               "tg.param('k'): live target '.kp' must be TASK.FIELD with FIELD one of kp, ybar, w, d0, alpha, ds, xi");
  // A good one is kept in the declaration (what twinguard serve reads) and in tg.param_info().
  EXPECT_EQ(error_of_scene("tg.param('k', { default = 1.0, min = 0, max = 2, tune = true, live = { 'a.kp', 'b.d0' } })\n"
                           "local i = tg.param_info()[1]\n"
                           "assert(#i.live == 2 and i.live[1] == 'a.kp' and i.live[2] == 'b.d0')\n"),
            "");
}

// tg.param_info() gives a string parameter's choices (what the repl's params() shows and set()
// checks against), and an empty list for free text and for the other types.
TEST(Options, ParamInfoListsChoices) {
  EXPECT_EQ(error_of_scene("tg.param('m', { default = 'field', choices = { 'field', 'damper' } })\n"
                           "tg.param('f', { default = '' })\n"
                           "tg.param('k', { default = 1.0, min = 0, max = 2 })\n"
                           "local i = tg.param_info()\n"
                           "assert(#i[1].choices == 2 and i[1].choices[1] == 'field' and i[1].choices[2] == 'damper')\n"
                           "assert(#i[2].choices == 0 and #i[3].choices == 0)\n"),
            "");
}

TEST(Options, PerceptionListsItsOwnKeysAndTheChainsParameters) {
  std::string known = "background_frames, hide";
  for (const std::string& n : perception::param_names()) known += ", " + n;
  expect_error(kCell + "tg.perception(sim, { tg.camera{} }, { tolerence = 1 })\n", 7,
               "tg.perception: unknown option 'tolerence' (known: " + known + ")");
}

TEST(Options, ScreenshotOptionsAreCheckedBeforeAnythingIsDrawn) {
  expect_error(kCell + "tg.screenshot(sim, 'a.png', { overlya = true })\n", 7,
               "tg.screenshot: unknown option 'overlya' (known: width, height, fov_deg, fx, fy, cx, cy, near, far, eye, target, "
               "xyz, pos, rpy, quat, overlay)");
  expect_error("tg.video('a.mp4', { evry = 2 })\n", 1,
               "tg.video: unknown option 'evry' (known: width, height, fov_deg, fx, fy, cx, cy, near, far, eye, target, xyz, pos, "
               "rpy, quat, every)");
  expect_error("tg.view{ eye = { 1, 1, 1 }, taget = { 0, 0, 0 } }\n", 1,
               "tg.view: unknown option 'taget' (known: width, height, fov_deg, fx, fy, cx, cy, near, far, eye, target, xyz, pos, "
               "rpy, quat)");
}

TEST(Options, NestedTablesAcceptOnlyTheirOwnKeys) {
  // A reference accepts the keys of its kind only.
  expect_error(kCell + "ctl:pose_task{ name = 't', link = 'left_tool', reference = { kind = 'circle', start = fixed, raduis = 1 } }\n",
               7, "ctl:pose_task('t') reference: unknown option 'raduis' (known: kind, start, normal, radius, period, phase)");
  expect_error(kCell + "ctl:pose_task{ name = 't', link = 'left_tool', reference = { kind = 'fixed', radius = 0.1 } }\n", 7,
               "ctl:pose_task('t') reference: unknown option 'radius' (known: kind, xyz, pos, rpy, quat)");
  expect_error(kCell + "ctl:pose_task{ name = 't', link = 'left_tool', reference = { kind = 'step', before = { xyz = { 0, 0, 1 }, "
                       "yaw = 1 }, after = fixed } }\n",
               7, "ctl:pose_task('t') reference before: unknown option 'yaw' (known: xyz, pos, rpy, quat)");
  expect_error(kCell + "ctl:pose_task{ name = 't', link = 'left_tool', reference = { kind = 'waypoints', poses = { fixed }, "
                       "time = { 1 } } }\n",
               7, "ctl:pose_task('t') reference: unknown option 'time' (known: kind, poses, times)");
  // A fixed reference's own table is a pose, so its `kind` key is rejected as a waypoint.
  expect_error(kCell + "ctl:pose_task{ name = 't', link = 'left_tool', reference = { kind = 'waypoints', poses = { fixed }, "
                       "times = { 1 } } }\n",
               7, "ctl:pose_task('t') reference poses[1]: unknown option 'kind' (known: xyz, pos, rpy, quat)");
  expect_error("tg.plot{ file = 'p.png', series = { { name = 'a', x = { 1 }, y = { 2 }, colour = 'red' } } }\n", 1,
               "tg.plot series 1: unknown option 'colour' (known: name, x, y, markers, line, right)");
  expect_error("tg.fitness({}, { criteria = { { name = 'e', center = 1 } }, subtasks = {} })\n", 1,
               "tg.fitness spec criteria[1]: unknown option 'center' (known: name, centre, slope, higher)");
}

TEST(Options, WrongTypesAndRangesNameTheFunctionAndTheField) {
  expect_error("tg.add_prop{ name = 'b', size = 1 }\n", 1, "tg.add_prop: field 'size' must be a list of 3 numbers, got number");
  expect_error("tg.add_human{ name = 'w', present = 'yes' }\n", 1, "tg.add_human: field 'present' must be a boolean, got string");
  expect_error("tg.camera{ width = 320.5 }\n", 1, "tg.camera: field 'width' must be a whole number, got 320.5");
  expect_error("tg.camera{ fov_deg = 200 }\n", 1, "tg.camera: field 'fov_deg' must be between 1 and 179, got 200");
  expect_error("tg.camera{ images = 'rgb' }\n", 1, "tg.camera: images must be \"all\" or \"depth\", got \"rgb\"");
  expect_error("tg.evaluate({}, { threads = 0 })\n", 1, "tg.evaluate: field 'threads' must be between 1 and 256, got 0");
  expect_error(kCell + "ctl:run(sim, 0.01, { every = 0 })\n", 7, "ctl:run: field 'every' must be >= 1, got 0");
  expect_error(kCell + "ctl:pose_task{ name = 't', link = 'left_tool', reference = fixed, kp = 'high' }\n", 7,
               "ctl:pose_task('t'): field 'kp' must be a number or a list of numbers, got string");
  expect_error("tg.physics{ rate = 0 / 0 }\n", 1, "tg.physics: field 'rate' must be finite");
}

TEST(Options, EngineRulesReachLuaInTheEnginesWords) {
  // Checked once, by the engine: the camera's size (render::validate), the prop's kind and the
  // arm (world's parse functions), a delay (twin::validate), compiling twice (ModelBuilder).
  expect_error("tg.camera{ width = 0 }\n", 1, "camera: width and height must be 1..8192, got 0 x 240");
  expect_error("tg.camera{ rate_hz = 0 }\n", 1, "camera '': rate_hz must be in (0, 1000], got 0.000000");
  expect_error("tg.add_prop{ name = 'b', kind = 'heavy', size = { 1, 1, 1 } }\n", 1,
               "tg.add_prop: kind 'heavy' is not one of static, kinematic, dynamic");
  expect_error(kCell + "ctl:update(sim, {}, { delay = 20000 })\n", 7, "controller: delay must be between 0 and 10000 cycles");
  expect_error(kCell + "sim:attach_controller(ctl, { delay = -1 })\n", 7, "controller: delay must be between 0 and 10000 cycles");
  expect_error(kCell + "tg.compile()\n", 7, "cannot compile: the model is already compiled (build the scene before compile())");
  expect_error(kCell + "tg.add_robot{ name = 'x', urdf = 'robots/iiwa14.urdf' }\n", 7,
               "cannot add a robot: the model is already compiled (build the scene before compile())");
  expect_error("tg.add_human{ name = 'w', height = 3 }\n", 1, "human 'w': height must be between 0.5 and 2.5 m, got 3.000000");
}

// tg.perceive and `twinguard perceive` report recorded::validate's message (the command line's
// side is in tests/app/command_test.cpp).
TEST(Options, PerceiveRulesAreRecordedValidates) {
  recorded::PerceiveOptions o;
  o.inputs = {"f.png"};
  o.out_dir = "out";
  o.cameras = 17;
  const std::string cameras = test::error_of([&] { recorded::validate(o); });
  EXPECT_EQ(cameras, "perceive: cameras must be 1..16, got 17");
  expect_error("tg.perceive{ inputs = { 'f.png' }, out = 'out', cameras = 17 }\n", 1, cameras);
  o.cameras = 1;
  o.depth_scale = 0.0;
  const std::string scale = test::error_of([&] { recorded::validate(o); });
  EXPECT_EQ(scale, "perceive: depth_scale must be a number > 0 (units per metre, 1000 for millimetres), got 0");
  expect_error("tg.perceive{ inputs = { 'f.png' }, out = 'out', depth_scale = 0 }\n", 1, scale);
}

}  // namespace
}  // namespace tg::script
