// The perception chain in the rendered cell: what it reports for an empty cell with the arms
// moving, a human walking in, and two humans; perceived against true human-robot distance.
// Needs EGL (skips without it).
#include <gtest/gtest.h>

#include "scene_support.h"

namespace tg::script {
namespace {

using test::run_scene;


const char* kCell = R"lua(
local dual_arm = require("dual_arm")
local motion = require("joint_motion")
dual_arm.build { mode = "kinematic" }
for _, h in ipairs(HUMANS or {}) do tg.add_human(h) end
SIM = tg.compile():new_state()
SIM:set_q(dual_arm.home, "left")
SIM:set_q(dual_arm.home, "right")
PERC = tg.perception(SIM, require("cameras").three{ seed = 7 })
local left = motion.follower(SIM, "left", { { 0.60, 0.90, 0.00, -1.00, 0.00, 1.20, 0.00 },
                                            { -0.30, 1.10, 0.30, -0.80, -0.30, 1.10, 0.50 }, dual_arm.home }, { kp = 3, vmax = 0.5 })
local right = motion.follower(SIM, "right", { { -0.60, 0.90, 0.00, -1.00, 0.00, 1.20, 0.00 }, dual_arm.home }, { kp = 3, vmax = 0.5 })
function MOVE() left.update(); right.update() end
-- The perceived distance: robot link volumes against the perceived obstacles.
function PERCEIVED(s)
  local d = math.huge
  for _, r in ipairs(s:obstacle_distances(PERC:obstacles())) do if r.obstacle and r.distance < d then d = r.distance end end
  return d
end
)lua";


TEST(PerceptionScene, EmptyCellWithMovingArmsReportsNothing) {
  TG_REQUIRE_GL();
  EXPECT_EQ(run_scene(std::string(kCell) + R"lua(
local frames, worst = 0, 0
SIM:run(4.0, function(s)
  MOVE()
  if s:steps() % 33 == 0 and PERC:stats().updates > 0 then
    local st = PERC:stats()
    assert(#PERC:obstacles() == 0, "an obstacle in the empty cell at t = " .. s:time())
    assert(st.points > 500, "the arms are foreground (the background was learned without them)")
    worst = math.max(worst, st.filtered_points / st.points)
    frames = frames + 1
  end
end)
-- At least 99 % of the robot's points are removed by the self-filter, in every frame.
assert(worst <= 0.01, "robot points kept: " .. worst)
assert(frames >= 100 and PERC:stats().updates >= 100, "frames " .. PERC:stats().updates)
-- The frame set of t = 0 (rendered on attaching) is older than the chain; 4 s of steps perceive
-- the sets of 1/30 ... 119/30 s. sim:sense() renders a set now and perceives it at once.
assert(PERC:stats().updates == 119, "updates " .. PERC:stats().updates)
SIM:sense()
assert(PERC:stats().updates == 120, "sim:sense() did not perceive: " .. PERC:stats().updates)
)lua"),
            "");
}

TEST(PerceptionScene, AWalkingHumanIsOneConservativeObstacle) {
  TG_REQUIRE_GL();
  EXPECT_EQ(run_scene(std::string("HUMANS = {{ name = 'worker', xyz = { 2.4, -1.2, 0 }, heading_deg = 150 }}\n") + kCell + R"lua(
local w = SIM:human("worker")
w:walk_to({ 1.55, -0.45 }, 1.6)
w:turn(180, 0.5)
w:reach("right", { 1.05, -0.25, 0.95 }, 1.0)
local checked, worst_over, worst_under = 0, -math.huge, -math.huge
SIM:run(4.5, function(s)
  MOVE()
  -- From 1.05 s: in the frame set of 1.02 s the worker is just entering a side camera's view,
  -- and depending on the noise's realization (about half the seeds) an arm shows as a second
  -- cluster there.
  if s:steps() % 33 == 0 and s:time() > 1.05 then
    local st = PERC:stats()
    assert(st.clusters == 1, "clusters at t = " .. s:time() .. ": " .. st.clusters)
    local d_true, d_seen = s:human_distance().distance, PERCEIVED(s)
    -- Conservative within the sensor's tolerance, and not absurdly so.
    worst_over = math.max(worst_over, d_seen - d_true)
    worst_under = math.max(worst_under, d_true - d_seen)
    checked = checked + 1
  end
end)
assert(checked > 80)
assert(worst_over <= 0.03, "perceived exceeds true by " .. worst_over)
assert(worst_under <= 0.25, "perceived is " .. worst_under .. " m below true")
)lua"),
            "");
}

TEST(PerceptionScene, TwoHumansTwoObstacles) {
  TG_REQUIRE_GL();
  EXPECT_EQ(run_scene(std::string("HUMANS = {{ name = 'a', xyz = { 1.6, -0.6, 0 }, heading_deg = 180 },"
                                  "          { name = 'b', xyz = { 1.6, 0.7, 0 }, heading_deg = 180 }}\n") +
                          kCell + R"lua(
SIM:run(0.5)
assert(PERC:stats().clusters == 2, "clusters " .. PERC:stats().clusters)
assert(#PERC:obstacles() == 2)
)lua"),
            "");
}

TEST(PerceptionScene, BadArgumentsAreClearErrors) {
  const std::string e = run_scene(R"lua(
require("dual_arm").build { mode = "kinematic" }
local sim = tg.compile():new_state()
local ok, err = pcall(tg.perception, sim, {})
assert(not ok and err:find("needs a list of at least one camera"), err)
ok, err = pcall(tg.perception, sim, { tg.camera{} }, { tolerance = -1 })
assert(not ok and err:find("tolerance must be in"), err)
ok, err = pcall(tg.perception, sim, { tg.camera{} }, { voxel = -0.1 })
assert(not ok and err:find("voxel must be a number >= 0"), err)
)lua");
  EXPECT_EQ(e, "");
}

}  // namespace
}  // namespace tg::script
