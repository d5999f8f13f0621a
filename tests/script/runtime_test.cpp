#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "core/json.h"
#include "script/runtime.h"
#include "test_support.h"

namespace tg::script {
namespace {

using test::TempDir;

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct SceneRun {
  TempDir dir;
  std::unique_ptr<Runtime> rt;
  std::string error;

  explicit SceneRun(const std::string& code, std::vector<std::string> sets = {}) {
    RunOptions o;
    o.scene_path = dir.file("scene.lua", code);
    o.sets = std::move(sets);
    o.root = TWINGUARD_ROOT_DIR;
    rt = std::make_unique<Runtime>(o);
    try {
      rt->run();
    } catch (const Error& e) {
      error = e.what();
    }
  }
};

const char* kCell = R"(
local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
local model = tg.compile()
local sim = model:new_state()
)";

TEST(Runtime, BuildsTheDualArmCellAndReadsState) {
  SceneRun r(std::string(kCell) + R"(
assert(model:dof() == 14)
assert(model:joints()[1] == "left_joint_1" and model:joints()[14] == "right_joint_7")
sim:set_q({0, 1.5707963267948966, 0, 0, 0, 0, 0}, "left")
local p = sim:link_pose("left_link_7").pos
-- base at (0, 0.3, 0.9): link 7 at (0.901, 0.3, 0.9 + 0.36)
assert(math.abs(p[1] - 0.901) < 1e-3 and math.abs(p[2] - 0.3) < 1e-9 and math.abs(p[3] - 1.26) < 1e-3)
local J = sim:jacobian("left_tool")
assert(#J == 6 and #J[1] == 14)
for c = 8, 14 do for r = 1, 6 do assert(J[r][c] == 0) end end
sim:command({0.1, 0, 0, 0, 0, 0, 0}, "left")
sim:step(100)
assert(math.abs(sim:q("left")[1] - 0.01) < 1e-12)
assert(math.abs(sim:time() - 0.1) < 1e-12)
tg.metric("q1", sim:q()[1])
)");
  EXPECT_EQ(r.error, "");
  ASSERT_EQ(r.rt->metrics().items().size(), 1u);
}

TEST(Runtime, RunCallsBackEveryStepAndStopsOnFalse) {
  SceneRun r(std::string(kCell) + R"(
local n = 0
sim:run(1.0, function(s) n = n + 1; s:log("n", n); if n == 250 then return false end end)
assert(n == 250, n)
assert(sim:steps() == 249)
)");
  EXPECT_EQ(r.error, "");
  EXPECT_EQ(r.rt->trace().rows(), 250u);
}

TEST(Runtime, ScriptErrorHasFileLineAndTraceback) {
  SceneRun r("local x = 1\nlocal function f() error('boom') end\nf()\n");
  EXPECT_NE(r.error.find("scene.lua:2: boom"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("stack traceback"), std::string::npos) << r.error;
}

// optimize and sweep start this way: a typed options table, no Lua source generated.
TEST(Runtime, CallModuleHandsATypedOptionsTable) {
  SceneRun r("");
  ASSERT_EQ(r.error, "");
  r.dir.file("opts.lua", R"(
local M = {}
function M.main(o)
  assert(math.type(o.threads) == "integer" and o.threads == 2)
  assert(o.resume == true and o.name == "it's \"quoted\"" and o.lo == 0.1)
  assert(#o.grids == 2 and o.grids[2].name == "b" and o.grids[2].n == 9 and o.grids[1].log == false)
  seen = #o.grids
  if o.fail then error("asked to fail") end
end
return M
)");
  LuaTable o;
  std::vector<LuaTable> grids;
  grids.push_back(LuaTable{}.set("name", std::string("a")).set("log", false));
  grids.push_back(LuaTable{}.set("name", std::string("b")).set("n", 9ll));
  o.set("threads", 2ll).set("resume", true).set("name", std::string("it's \"quoted\"")).set("lo", 0.1).set("grids", grids);
  r.rt->call_module("opts", "main", o);
  EXPECT_EQ(r.rt->eval_string("return seen"), "2");
  o.set("fail", true);
  try {
    r.rt->call_module("opts", "main", o);
    ADD_FAILURE() << "no error";
  } catch (const ScriptError& e) {
    EXPECT_NE(std::string(e.what()).find("opts.lua:8: asked to fail"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("stack traceback"), std::string::npos) << e.what();
  }
  try {
    r.rt->call_module("opts", "nothing", o);
    ADD_FAILURE() << "no error";
  } catch (const ScriptError& e) {
    EXPECT_NE(std::string(e.what()).find("module 'opts' has no function 'nothing'"), std::string::npos) << e.what();
  }
}

TEST(Runtime, SyntaxErrorNamesTheLine) {
  SceneRun r("local x = = 1\n");
  EXPECT_NE(r.error.find("scene.lua:1:"), std::string::npos) << r.error;
}

TEST(Runtime, EngineErrorsCarryTheCallersLine) {
  SceneRun r("tg.physics{ rate = 1 }\n");
  EXPECT_NE(r.error.find("scene.lua:1: physics rate must be between 10 and 100000 Hz"), std::string::npos) << r.error;
}

TEST(Runtime, MissingUrdfListsWhereItLooked) {
  SceneRun r("tg.add_robot{ name = 'a', urdf = 'robots/nothere.urdf' }\n");
  EXPECT_NE(r.error.find("scene.lua:1: file not found: robots/nothere.urdf (looked in:"), std::string::npos) << r.error;
}

TEST(Runtime, BadUrdfErrorReachesTheUser) {
  TempDir d;
  const std::string urdf = d.file("bad.urdf", "<robot name='x'><link name='a'>\n</robot>");
  SceneRun r("tg.add_robot{ name = 'a', urdf = '" + urdf + "' }\n");
  EXPECT_NE(r.error.find(urdf + ":"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("malformed XML"), std::string::npos) << r.error;
}

// A link that is drawn but has no collision geometry would be invisible to the avoidance: an
// error unless the scene accepts it by name, and then a warning.
TEST(Runtime, LinkWithoutCollisionGeometryMustBeAccepted) {
  TempDir d;
  const std::string urdf = d.file("vis.urdf", R"(<?xml version="1.0"?>
<robot name="v">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="arm"><visual><geometry><cylinder radius="0.05" length="0.3"/></geometry></visual></link>
  <link name="flange"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="f" type="fixed"><parent link="arm"/><child link="flange"/></joint>
</robot>
)");
  SceneRun refused("tg.add_robot{ name = 'a', urdf = '" + urdf + "' }\n");
  EXPECT_NE(refused.error.find("link(s) with visual but no collision geometry: a_arm (the distances and the avoidance would not "
                               "see them; accept them with links_without_collision = { ... })"),
            std::string::npos)
      << refused.error;
  SceneRun wrong("tg.add_robot{ name = 'a', urdf = '" + urdf + "', links_without_collision = { 'a_flange' } }\n");
  EXPECT_NE(wrong.error.find("names 'a_flange', which is not a link of"), std::string::npos) << wrong.error;
  EXPECT_NE(wrong.error.find("(those are: a_arm)"), std::string::npos) << wrong.error;
  SceneRun accepted("tg.add_robot{ name = 'a', urdf = '" + urdf + "', links_without_collision = { 'a_arm' } }\n");
  EXPECT_EQ(accepted.error, "");
}

// tg.robot_info's lowest_z is the shapes' lowest point at q = 0, not their collision volumes'
// (a cylinder's capsule reaches its radius lower): what scripts/dual_arm.lua stands an arm on.
// A cylinder from z = 0 to 0.1, a tilted one, a box and a sphere; then the shipped iiwa, upright
// at q = 0 on its base, which stands at z = 0 in its URDF.
TEST(Runtime, RobotInfoGivesTheLowestPointOfTheShapes) {
  TempDir d;
  auto urdf = [&](const std::string& name, const std::string& base) {
    return d.file(name, R"(<?xml version="1.0"?>
<robot name="r">
  <link name="base"><collision>)" + base + R"(</collision></link>
  <link name="arm"><collision><origin xyz="0 0 0.5"/><geometry><box size="0.1 0.1 0.2"/></geometry></collision></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
</robot>
)");
  };
  const std::string cyl = urdf("cyl.urdf", R"(<origin xyz="0 0 0.05"/><geometry><cylinder radius="0.05" length="0.1"/></geometry>)");
  // Axis tilted 90 degrees (along x): its lowest point is its side, 0.2 - 0.05.
  const std::string tilted = urdf("tilted.urdf", R"(<origin xyz="0 0 0.2" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.4"/></geometry>)");
  const std::string box = urdf("box.urdf", R"(<origin xyz="0 0 0.1" rpy="0 0 0.7"/><geometry><box size="0.2 0.3 0.2"/></geometry>)");
  const std::string sphere = urdf("sphere.urdf", R"(<origin xyz="0 0 0.3"/><geometry><sphere radius="0.1"/></geometry>)");
  SceneRun r("local function z(f) return tg.robot_info(f).lowest_z end\n"
             "tg.metric('cyl', z('" + cyl + "'))\ntg.metric('tilted', z('" + tilted + "'))\n"
             "tg.metric('box', z('" + box + "'))\ntg.metric('sphere', z('" + sphere + "'))\n"
             "tg.metric('iiwa', z('robots/iiwa14.urdf'))\n");
  ASSERT_EQ(r.error, "");
  const auto& m = r.rt->metrics().items();
  ASSERT_EQ(m.size(), 5u);
  const double expected[] = {0.0, 0.15, 0.0, 0.2, 0.0};
  for (std::size_t i = 0; i < m.size(); ++i) EXPECT_NEAR(std::get<double>(m[i].second), expected[i], 1e-9) << m[i].first;
}

// An episode that starts a batch of its own fails with its reason (it crashed before).
TEST(Runtime, NestedEvaluateIsAnErrorOfThatEpisode) {
  SceneRun r(R"(
require("dual_arm").build{ mode = "kinematic" }
tg.compile()
tg.episode(function(p) tg.evaluate({ {} }); return { f = 1 } end)
if not tg.tuning() then  -- the workers run this file too
  local r = tg.evaluate({ {} })
  assert(r[1].f == 0, "f " .. tostring(r[1].f))
  assert(r[1].failure:find("tg.evaluate: called inside an evaluated episode; batches do not nest", 1, true), r[1].failure)
end
)");
  EXPECT_EQ(r.error, "");
}

// An episode's parameter table behaves as a plain one (values, writes, pairs), and its result
// names the declared parameters it read: the ones a sweep may vary.
TEST(Runtime, EpisodeParameterTableNotesWhatTheEpisodeReads) {
  SceneRun r(R"(
local a = tg.param("a", { default = 0.5, min = 0, max = 1 })
tg.param("b", { default = 0.25, min = 0, max = 1 })
tg.param("c", { default = 2, min = 0, max = 5 })
tg.param("on", { default = false })
require("dual_arm").build{ mode = "kinematic" }
tg.compile()
tg.episode(function(p)
  if p.on then
    local n = 0
    for k, v in pairs(p) do n = n + 1; assert(p[k] == v) end
    return { f = n }
  end
  p.c = p.b * 4                  -- a write reads back
  p.extra = 7                    -- so does a key that is no parameter
  return { f = p.b + p.c + p.extra + a, unknown = p.nothing == nil and 1 or 0 }
end)
if not tg.tuning() then
  local r = tg.evaluate({ { b = 0.5 }, { on = true } })
  assert(r[1].f == 0.5 + 2 + 7 + 0.5, "f " .. tostring(r[1].f))
  assert(r[1].unknown == 1)
  assert(table.concat(r[1].params_read, ",") == "b,c,on", table.concat(r[1].params_read, ","))
  assert(r[2].f == 4, "pairs gives every parameter: " .. tostring(r[2].f))
  assert(table.concat(r[2].params_read, ",") == "a,b,c,on", table.concat(r[2].params_read, ","))
end
)");
  EXPECT_EQ(r.error, "");
}

// A declaration's error names its place once (the binding's error and the declaration's own
// message both carried it).
TEST(Runtime, ParameterDeclarationErrorsNameTheirPlaceOnce) {
  SceneRun bad("tg.param('1abc', { default = 1.0 })\n");
  EXPECT_NE(bad.error.find(":1: parameter name '1abc' must be"), std::string::npos) << bad.error;
  const std::string head = bad.error.substr(0, bad.error.find("parameter name"));
  EXPECT_EQ(head.find(":1: "), head.rfind(":1: ")) << "the place twice: " << bad.error;
  SceneRun twice("tg.param('a', { default = 1.0 })\ntg.param('a', { default = 2.0 })\n");
  EXPECT_NE(twice.error.find(":2: parameter 'a' is already declared at "), std::string::npos) << twice.error;
}

TEST(Runtime, RemovedPropHandleIsAnErrorNotACrash) {
  SceneRun r(std::string(kCell) + R"(
local t = sim:prop("table")
t:remove()
assert(t:removed())
t:pose()
)");
  EXPECT_NE(r.error.find("prop 'table' was removed"), std::string::npos) << r.error;
}

TEST(Runtime, ClosedSimulationHandleIsAnError) {
  SceneRun r(std::string(kCell) + R"(
local t = sim:prop("table")
sim:close()
local ok, err = pcall(function() return t:pose() end)
assert(not ok and err:find("its simulation was closed"), err)
sim:step()
)");
  EXPECT_NE(r.error.find("this simulation was closed"), std::string::npos) << r.error;
}

TEST(Runtime, CloseInsideRunCallbackIsAnError) {
  SceneRun r(std::string(kCell) + "sim:run(1.0, function(s) s:close() end)\n");
  EXPECT_NE(r.error.find("closed inside its own callback"), std::string::npos) << r.error;
}

TEST(Runtime, WrongArgumentsAreErrors) {
  SceneRun a(std::string(kCell) + "sim:set_q({1, 2, 3})\n");
  EXPECT_NE(a.error.find("sim:set_q: expected 14 numbers, got 3"), std::string::npos) << a.error;
  SceneRun b(std::string(kCell) + "sim:q('middle')\n");
  EXPECT_NE(b.error.find("unknown robot 'middle'; robots are: left, right"), std::string::npos) << b.error;
  SceneRun c(std::string(kCell) + "sim:link_pose('nope')\n");
  EXPECT_NE(c.error.find("unknown link 'nope'"), std::string::npos) << c.error;
  SceneRun d("tg.add_prop{ name = 'b', shape = 'cone' }\n");
  EXPECT_NE(d.error.find("shape 'cone' is not one of box, cylinder, sphere"), std::string::npos) << d.error;
  SceneRun e("tg.add_prop{ name = 'b', size = {1, 'x', 1} }\n");
  EXPECT_NE(e.error.find("element 2 must be a number"), std::string::npos) << e.error;
}

TEST(Runtime, AddingToACompiledModelIsAnError) {
  SceneRun r(std::string(kCell) + "tg.add_prop{ name = 'late', size = {1, 1, 1} }\n");
  EXPECT_NE(r.error.find("already compiled"), std::string::npos) << r.error;
}

TEST(Runtime, ParametersAndOverrides) {
  SceneRun ok("local v = tg.param('speed', { default = 0.5, min = 0, max = 2 })\nassert(v == 1.5)\n", {"speed=1.5"});
  EXPECT_EQ(ok.error, "");
  SceneRun range("tg.param('speed', { default = 0.5, min = 0, max = 2 })\n", {"speed=3"});
  EXPECT_NE(range.error.find("--set speed=3: parameter 'speed' (declared at"), std::string::npos) << range.error;
  EXPECT_NE(range.error.find("scene.lua:1): value 3 is out of range [0, 2]"), std::string::npos) << range.error;
  SceneRun unknown("tg.param('speed', { default = 0.5 })\n", {"sped=3"});
  EXPECT_NE(unknown.error.find("the scene declares no parameter 'sped'; it declares: speed"), std::string::npos)
      << unknown.error;
}

// Declarations that could not mean what they say, a trace value at no time, an error raised with
// a table, a second video asked for before the first: errors that say so.
TEST(Runtime, MisusedCallsSayWhatIsWrong) {
  SceneRun empty("tg.param('mode', { default = 'a', choices = {} })\n");
  EXPECT_NE(empty.error.find("tg.param('mode'): choices is empty"), std::string::npos) << empty.error;
  SceneRun twice("tg.param('mode', { default = 'a', choices = { 'a', 'b', 'a' } })\n");
  EXPECT_NE(twice.error.find("choice 'a' is listed twice"), std::string::npos) << twice.error;
  SceneRun numeric("tg.param('n', { default = 1, choices = { '1', '2' } })\n");
  EXPECT_NE(numeric.error.find("choices apply to a parameter whose default is a string"), std::string::npos) << numeric.error;
  SceneRun name("tg.param('a=b', { default = 1 })\n");
  EXPECT_NE(name.error.find("parameter name 'a=b' must be 1 to 64 letters"), std::string::npos) << name.error;
  SceneRun log("tg.log(0/0, 'x', 1)\n");
  EXPECT_NE(log.error.find("tg.log('x'): the time must be a finite number"), std::string::npos) << log.error;
  SceneRun table("error({})\n");
  EXPECT_NE(table.error.find("an error was raised with a table value, not a message"), std::string::npos) << table.error;
  SceneRun video("tg.video('a.mp4')\ntg.video('b.mp4')\n");
  EXPECT_NE(video.error.find("a.mp4' is already asked for; call tg.video_stop() before another video"), std::string::npos)
      << video.error;
}

TEST(Runtime, OutputsAreWrittenAndReplaced) {
  TempDir out;
  const std::string code = "local k = tg.param('k', { default = 2 })\n" + std::string(kCell) + R"(
sim:run(0.01, function(s) s:log("x", s:time() * k); s:log("v", {1, 2, 3}) end)
tg.metric("answer", 42)
)";
  {
    SceneRun r(code);
    ASSERT_EQ(r.error, "");
    r.rt->write_outputs(out.path("res"));
  }
  // A stale file from an earlier run is replaced, not appended to.
  {
    std::ofstream(out.path("res/trace.csv"), std::ios::app) << "garbage\n";
    SceneRun r(code, {"k=3"});
    ASSERT_EQ(r.error, "");
    r.rt->write_outputs(out.path("res"));
  }
  const std::string trace = read(out.path("res/trace.csv"));
  EXPECT_EQ(trace.substr(0, trace.find('\n')), "time,x,v_x,v_y,v_z");
  EXPECT_EQ(trace.find("garbage"), std::string::npos);
  EXPECT_NE(trace.find("\n0.001,0.003,1,2,3\n"), std::string::npos) << trace;
  EXPECT_EQ(std::count(trace.begin(), trace.end(), '\n'), 11);
  const std::string metrics = read(out.path("res/metrics.json"));
  EXPECT_NE(metrics.find("\"answer\": 42"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\"status\": \"ok\""), std::string::npos);
  EXPECT_NE(metrics.find("\"mode\": \"kinematic\""), std::string::npos);
  const std::string params = read(out.path("res/params.json"));
  EXPECT_NE(params.find("\"value\": 3"), std::string::npos) << params;
  EXPECT_NE(params.find("\"source\": \"--set\""), std::string::npos) << params;
}

// Strings with control characters, quotes and invalid UTF-8 — in metrics.json (C++) and in
// what scripts/serialize.lua writes (best.json, table2.json, summaries) — stay valid JSON.
TEST(Runtime, JsonOutputsStayValidWithAnyString) {
  TempDir out;
  const std::string code = "local bad = " + std::string("\"tab\\there \\\"quoted\\\" \\\\ ctl\\1 bad\\255 utf8 \\195\\169\"") + R"(
tg.metric(bad, bad)
require("serialize").write(OUT .. "/ser.json", require("serialize").json({ [bad] = bad, list = { bad, 1.5 } }))
)";
  SceneRun r("OUT = '" + out.path("") + "'\n" + code);
  ASSERT_EQ(r.error, "");
  r.rt->write_outputs(out.path("res"));
  for (const std::string& file : {out.path("res/metrics.json"), out.path("ser.json")}) {
    JsonValue doc;
    ASSERT_NO_THROW(doc = read_json_file(file)) << file << ":\n" << read(file);
    const std::string text = read(file);
    EXPECT_NE(text.find("\\t"), std::string::npos) << file;
    EXPECT_NE(text.find("\\u0001"), std::string::npos) << file;
    EXPECT_NE(text.find("\xc3\xa9"), std::string::npos) << file;  // valid UTF-8 kept
    EXPECT_NE(text.find("\xef\xbf\xbd"), std::string::npos) << file;  // the invalid byte replaced by U+FFFD
  }
}

TEST(Runtime, ParametersComeBeforeCompile) {
  SceneRun r(std::string(kCell) + "tg.param('late', { default = 1 })\n", {"late=2"});
  EXPECT_NE(r.error.find("--set late=2: the scene declares no parameter 'late' before tg.compile(); it declares: none"),
            std::string::npos)
      << r.error;
}

TEST(Runtime, VolumesDistancesAndFits) {
  TempDir d;
  SceneRun r(R"(
local a = { points = { { 0, 0, 0 } }, radius = 0.5 }
local b = { points = { { 2, 0, 0 }, { 2, 1, 0 } }, radius = 0.25 }
local o = tg.distance(a, b)
assert(math.abs(o.distance - 1.25) < 1e-12 and o.status == "separated", o.distance)
assert(math.abs(o.point_b[1] - 1.75) < 1e-12)
local pts = {}
for i = 1, 200 do pts[i] = { math.random(), math.random() * 0.5, math.random() * 2 } end
local h = tg.hull(pts)
assert(h.kind == "solid" and #h.vertices >= 4 and h.facets == 2 * #h.vertices - 4)
local v = tg.fit_volume(pts, { n_max = 8, r_step = 0.01 })
assert(#v.points <= 8)
for _, p in ipairs(pts) do
  assert(tg.distance({ points = { p } }, v).distance <= 1e-9)
end
local flat = tg.fit_volume({ { 0, 0, 1 }, { 1, 0, 1 }, { 0, 1, 1 }, { 1, 1, 1 }, { 0.5, 0.5, 1 } })
assert(flat.hull_kind == "planar" and #flat.points == 4)
local tr = tg.tracker{ max_missed = 1 }
local tracks = tr:update({ pts })
assert(#tracks == 1 and tracks[1].id == 1 and tracks[1].cluster == 1)
tr:update({})
tr:update({})
assert(#tr:tracks() == 0)
)");
  EXPECT_EQ(r.error, "");
}

TEST(Runtime, GeometryErrorsAreClear) {
  SceneRun a("tg.fit_volume({ { 0, 0, 0 }, { 0, 0 / 0, 1 } })\n");
  EXPECT_NE(a.error.find("scene.lua:1: volume fit: point 2 of 2 has a non-finite coordinate"), std::string::npos) << a.error;
  SceneRun b("tg.fit_volume({ { 0, 0, 0 } }, { r_step = -1 })\n");
  EXPECT_NE(b.error.find("r_step must be a finite number > 0"), std::string::npos) << b.error;
  SceneRun c("tg.distance({ points = {} }, { points = { { 0, 0, 0 } } })\n");
  EXPECT_NE(c.error.find("a volume needs at least one point"), std::string::npos) << c.error;
  SceneRun e("tg.hull({ { 1, 2 } })\n");
  EXPECT_NE(e.error.find("tg.hull point 1: expected 3 numbers, got 2"), std::string::npos) << e.error;
  // Coordinates whose squares overflow read as touching (two points 2e200 apart gave -0,
  // "degenerate"): beyond +-1e9 m they are an error.
  SceneRun f("tg.distance({ points = { { 1e200, 0, 0 } } }, { points = { { -1e200, 0, 0 } } })\n");
  EXPECT_NE(f.error.find("tg.distance point 1: coordinate 1e+200 m is beyond the +-1e9 m"), std::string::npos) << f.error;
  SceneRun g("tg.distance({ points = { { 0, 0, 0 } }, radius = 1e12 }, { points = { { 1, 0, 0 } } })\n");
  EXPECT_NE(g.error.find("radius beyond the +-1e9 m"), std::string::npos) << g.error;
  // A Jacobian at a point that is not one: an error, not a matrix of NaN.
  SceneRun h(std::string(kCell) + "model:new_state():jacobian('left_tool', { 0 / 0, 0, 0 })\n");
  EXPECT_NE(h.error.find("scene.lua:6: sim:jacobian point: ("), std::string::npos) << h.error;
  EXPECT_NE(h.error.find(") must be finite and within +-1e9 m"), std::string::npos) << h.error;
  SceneRun k(std::string(kCell) + "model:new_state():jacobian('left_tool', { 1e300, 0, 0 })\n");
  EXPECT_NE(k.error.find("must be finite and within +-1e9 m"), std::string::npos) << k.error;
}

TEST(Runtime, ControllerOptionsAreChecked) {
  SceneRun ok(std::string(kCell) + "local c = tg.controller(model, { damping = 'each', eps = 0.02 })\n");
  EXPECT_EQ(ok.error, "");
  SceneRun a(std::string(kCell) + "tg.controller(model, { dampnig = 'each' })\n");
  EXPECT_NE(a.error.find("scene.lua:6: tg.controller: unknown option 'dampnig' (known: eps, lambda_max, damping"),
            std::string::npos)
      << a.error;
  SceneRun b(std::string(kCell) + "tg.controller(model, { damping = 'all' })\n");
  EXPECT_NE(b.error.find("tg.controller: damping must be \"smallest\""), std::string::npos) << b.error;
  SceneRun c(std::string(kCell) + "tg.controller(model, { damping = 3 })\n");
  EXPECT_NE(c.error.find("tg.controller: field 'damping' must be a string, got number"), std::string::npos) << c.error;
  // The same check guards tg.perceive's options.
  SceneRun e("tg.perceive{ inputs = { 'a.png' }, toleranse = 0.02 }\n");
  EXPECT_NE(e.error.find("scene.lua:1: tg.perceive: unknown option 'toleranse' (known: inputs, out,"), std::string::npos)
      << e.error;
  SceneRun f("tg.perceive{ inputs = { 'a.png' }, [1] = 'b.png' }\n");
  EXPECT_NE(f.error.find("tg.perceive: unknown option '(not a name)'"), std::string::npos) << f.error;
}

TEST(Runtime, RobotDistancesFromLua) {
  SceneRun r(std::string(kCell) + R"(
sim:set_q(require("dual_arm").home, "left")
local vols = sim:link_volumes()
assert(#vols == 16 and vols[1].link == "left_link_0" and #vols[1].points == 2)
local table_volume = sim:prop("table"):volume()
assert(#table_volume.points == 8)
local near = sim:obstacle_distances({ table_volume, { points = { { 5, 5, 5 } }, radius = 0.1 } })
assert(#near == 16)
for _, n in ipairs(near) do assert(n.obstacle == 1 and n.distance > 0, n.link) end
local cut = sim:obstacle_distances({ { points = { { 5, 5, 5 } }, radius = 0.1 } }, 0.5)
for _, n in ipairs(cut) do assert(n.obstacle == nil and n.distance == math.huge) end
local pairs_ = sim:link_pair_distances()
assert(#pairs_ > 50)
for _, p in ipairs(pairs_) do assert(p.distance > 0, p.link_a .. " " .. p.link_b) end
)");
  EXPECT_EQ(r.error, "");
}

TEST(Runtime, PlotWritesAPng) {
  TempDir d;
  const std::string png = d.path("p.png");
  SceneRun r("tg.plot{ file = '" + png + "', title = 't', series = { { name = 'a', x = { 0, 1, 2 }, y = { 1, 0, 1 } } } }\n");
  EXPECT_EQ(r.error, "");
  EXPECT_TRUE(std::filesystem::exists(png));
  SceneRun bad("tg.plot{ file = 'x.png', series = { { x = { 0, 1 }, y = { 1 } } } }\n");
  EXPECT_NE(bad.error.find("has 2 x and 1 y values"), std::string::npos) << bad.error;
}

TEST(Runtime, SameSeedSameRandomNumbers) {
  const std::string code = "tg.metric('r', math.random())\n";
  SceneRun a(code), b(code);
  EXPECT_EQ(std::get<double>(a.rt->metrics().items()[0].second), std::get<double>(b.rt->metrics().items()[0].second));
}

}  // namespace
}  // namespace tg::script
