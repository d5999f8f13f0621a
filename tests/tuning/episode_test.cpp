// Episodes, parallel batch evaluation and the GA, through the Lua runtime.
#include <gtest/gtest.h>

#include "script/runtime.h"
#include "test_support.h"

namespace tg::script {
namespace {

struct Tuning {
  test::TempDir dir;
  std::unique_ptr<Runtime> rt;
  std::string error;
  Tuning(const std::string& scene, std::vector<std::string> sets = {}) {
    RunOptions o;
    o.scene_path = dir.file("scene.lua", scene);
    o.sets = std::move(sets);
    o.root = TWINGUARD_ROOT_DIR;
    o.tuning = true;
    rt = std::make_unique<Runtime>(o);
    rt->run();
  }
  std::string run(const std::string& code) {
    try {
      rt->run_string(code, "=test");
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
};

const char* kToy = R"(
local names = {}
for i = 1, 9 do names[i] = "x" .. i; tg.param(names[i], { default = 0.0, min = -2, max = 2, tune = true }) end
tg.physics{ mode = "kinematic" }
tg.add_prop{ name = "p", size = { 1, 1, 1 } }
local model = tg.compile()
-- A 9-D test function with its maximum 1 at x_i = i / 10.
tg.episode(function(p)
  local s = 0
  for i = 1, 9 do s = s + (p["x" .. i] - i / 10) ^ 2 end
  if p.x1 > 1.9 then error("x1 too large") end
  if p.x2 > 1.9 then return { f = 0 / 0 } end
  if p.x3 > 1.9 then while true do end end
  return { f = math.exp(-s), sub = { a = s } }
end)
)";

TEST(Episodes, FailuresScoreZeroWithAReason) {
  Tuning t(kToy);
  EXPECT_EQ(t.run(R"(
local r = tg.evaluate({ { x1 = 0.1 }, { x1 = 1.95 }, { x2 = 1.95 }, { x3 = 1.95 }, { x4 = 5 }, { nope = 1 } },
                      { threads = 2, timeout = 0.5 })
assert(r[1].failure == nil and math.abs(r[1].f - math.exp(-2.84)) < 1e-12 and r[1].sub.a > 0, tostring(r[1].f))
assert(r[2].f == 0 and r[2].failure:find("x1 too large"), r[2].failure)
assert(r[3].f == 0 and r[3].failure:find("not finite"), r[3].failure)
assert(r[4].f == 0 and r[4].failure:find("timed out"), r[4].failure)
assert(r[5].f == 0 and r[5].failure:find("out of range"), r[5].failure)
assert(r[6].f == 0 and r[6].failure:find("unknown parameter 'nope'"), r[6].failure)
)"), "");
}

// OPTIONS, MIN_F and TOL of `code` replaced.
std::string substitute(std::string code, const std::string& options, const std::string& min_f, const std::string& tol) {
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"OPTIONS", options}, {"MIN_F", min_f}, {"TOL", tol}})
    for (std::size_t at = code.find(key); at != std::string::npos; at = code.find(key, at + value.size()))
      code.replace(at, key.size(), value);
  return code;
}

// Lua that runs `module`.run (ga or cmaes) on the toy's 9-D function with `options`, with 1
// and 2 threads: the best above `min_f`, every gene within `tol` of i / 10, and the same history
// for both thread counts. `st` is the 1-thread result for what follows.
std::string optimizer_on_toy(const std::string& module, const std::string& options, const std::string& min_f,
                             const std::string& tol) {
  return substitute("local opt = require(\"" + module + "\")\n" + R"(
local genes = {}
for i = 1, 9 do genes[i] = { name = "x" .. i, lo = -1, hi = 1 } end
local function run(threads)
  local history = {}
  local o = { genes = genes, evaluate = function(pop) return tg.evaluate(pop, { threads = threads }) end,
              on_generation = function(s) history[#history + 1] = s.hall.result.f end }
  for k, v in pairs(OPTIONS) do o[k] = v end
  return opt.run(o), history
end
local st, h1 = run(1)
assert(st.hall.result.f > MIN_F, "best " .. st.hall.result.f)
for i = 1, 9 do assert(math.abs(st.hall.genes[i] - i / 10) < TOL, "gene " .. i .. " = " .. st.hall.genes[i]) end
-- Same seed, same history, whatever the number of threads.
local st2, h2 = run(2)
assert(#h1 == #h2)
for i = 1, #h1 do assert(h1[i] == h2[i], "generation " .. i .. ": " .. h1[i] .. " vs " .. h2[i]) end
)", options, min_f, tol);
}

TEST(Episodes, GaFindsTheOptimumOfA9DFunction) {
  Tuning t(kToy);
  EXPECT_EQ(t.run(optimizer_on_toy("ga", "{ population = 60, generations = 40, seed = 7 }", "0.95", "0.15")), "");
}

// CMA-ES (scripts/cmaes.lua) on the same 9-D function, and on a plain sphere within a bounded
// number of evaluations (a fixed seed); the same history for 1 and 2 threads.
TEST(Episodes, CmaEsFindsTheOptimumOfA9DFunction) {
  Tuning t(kToy);
  EXPECT_EQ(t.run(optimizer_on_toy("cmaes", "{ population = 12, generations = 150, seed = 7 }", "0.99999", "0.005") + R"(
local cmaes = opt
assert(st.evaluations == 12 * 151, "evaluations " .. st.evaluations)
-- The sphere in 9 D, without episodes: 1e-8 within 2000 evaluations (1300 to 1500 over seeds 1-10).
local evals, reached = 0, nil
cmaes.run{ genes = genes, population = 10, generations = 400, seed = 1, evaluate = function(pop)
  local out = {}
  for i, p in ipairs(pop) do
    local s = 0
    for k = 1, 9 do s = s + (p["x" .. k] - 0.3) ^ 2 end
    evals = evals + 1
    if not reached and s < 1e-8 then reached = evals end
    out[i] = { f = -s, interrupted = reached ~= nil }
  end
  return out
end }
assert(reached and reached < 2000, "sphere: " .. tostring(reached))
-- The fold keeps every gene in its box, and the eigen decomposition is one.
assert(cmaes.fold(-0.25) == 0.25 and cmaes.fold(1.5) == 0.5 and cmaes.fold(2.25) == 0.25)
local A = { { 4, 1, 0.5 }, { 1, 3, 0.2 }, { 0.5, 0.2, 2 } }
local d, B = cmaes.eigen(A, 3)
for r = 1, 3 do for c = 1, 3 do
  local v = 0
  for k = 1, 3 do v = v + B[r][k] * d[k] * B[c][k] end
  assert(math.abs(v - A[r][c]) < 1e-12, "B D B^T differs from A at " .. r .. "," .. c)
end end
)"), "");
}

TEST(Episodes, StepPoleIsIdenticalForOneAndTwoThreads) {
  RunOptions o;
  o.scene_path = test::root_path("scenes/step_pole.lua");
  o.sets = {"duration=1.5"};
  o.root = TWINGUARD_ROOT_DIR;
  o.tuning = true;
  Runtime rt(o);
  rt.run();
  rt.run_string(R"(
local pop = {}
for i = 1, 6 do pop[i] = { kp_s = 0.5 + 0.5 * i, kp_a = 0.05 * i, d0_a = 0.2 + 0.05 * i } end
local a = tg.evaluate(pop, { threads = 1 })
local b = tg.evaluate(pop, { threads = 2 })
for i = 1, #pop do
  assert(a[i].failure == nil, a[i].failure)
  assert(a[i].f == b[i].f, "individual " .. i .. ": " .. a[i].f .. " vs " .. b[i].f)
  assert(a[i].subtasks.step == b[i].subtasks.step and a[i].criteria.min_distance == b[i].criteria.min_distance)
end
)", "=test");
  SUCCEED();
}

}  // namespace
}  // namespace tg::script
