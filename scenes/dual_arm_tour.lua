-- Default scene: both arms of the dual-arm cell (two iiwa 14 unless --set robot=) move through joint waypoints over the
-- shared table and back home, logging their flange poses. Metrics: how closely each arm
-- returned home, the largest joint speed against its limit, and contacts seen.
local dual_arm = require("dual_arm")
local motion = require("joint_motion")

local mode = tg.param("mode", { default = "dynamic", choices = { "dynamic", "kinematic" },
                                 doc = "physics: full dynamics with velocity motors, or ideal velocity tracking" })
local rate = tg.param("rate", { default = 1000.0, min = 100, max = 10000, doc = "physics rate (Hz)" })
local speed = tg.param("speed", { default = 0.5, min = 0.05, max = 1.0,
                                  doc = "fraction of the joint speed limits used" })
local kp = tg.param("kp", { default = 3.0, min = 0.1, max = 50, doc = "joint-space gain (1/s)" })
local timeout = tg.param("timeout", { default = 20.0, min = 1, max = 600, doc = "longest run (s)" })
local log_every = tg.param("log_every", { default = 10, min = 1, max = 100000,
                                          doc = "write a trace row every N physics steps" })

local cell = dual_arm.build { mode = mode, rate = rate, robot = dual_arm.robot_param() }
local model = tg.compile()
local sim = model:new_state()

local home = cell.home
sim:set_q(home, "left")
sim:set_q(home, "right")

-- Left reaches over the table to its side and inward (the arm's tour in robots/NAME.json); right
-- mirrors it; both end at home. A waypoint outside an arm's joint limits could never be reached
-- (the joint stops at its limit and the tour times out): each is clamped into them, and the
-- console says so once per arm. The mirror image leaves the right arm's limits where they are not
-- symmetric about 0 (joint 1 from -0.2 to 1.5: the left's 0.3 becomes -0.3).
local clamped = { left = {}, right = {} }
local function note(side, wp, moved)
  for _, m in ipairs(moved) do
    local c = clamped[side]
    c[#c + 1] = string.format("waypoint %d joint %d: %.3f outside [%.3f, %.3f]", wp, m.joint, m.value, m.lower, m.upper)
  end
end
local left_wps, right_wps = {}, {}
for i, q in ipairs(cell.arm.tour) do
  local moved
  left_wps[i], moved = dual_arm.clamp(q, model:limits("left"))
  note("left", i, moved)
  right_wps[i], moved = dual_arm.mirror(cell.arm, left_wps[i], model:limits("right"))
  note("right", i, moved)
end
left_wps[#left_wps + 1] = home
right_wps[#right_wps + 1] = home
for _, side in ipairs { "left", "right" } do
  local c = clamped[side]
  if #c > 0 then
    print(string.format("dual_arm_tour: the %s arm's %s leaves its joint limits (%s%s); clamped into them%s", side,
                        side == "right" and "mirrored tour" or "tour", c[1], #c > 1 and string.format(", and %d more", #c - 1) or "",
                        side == "right" and ", so the arms' tours are no longer mirror images there" or ""))
  end
end

local opts = { kp = kp, vmax = speed, tolerance = 0.005, dwell = 0.2 }
local left = motion.follower(sim, "left", left_wps, opts)
local right = motion.follower(sim, "right", right_wps, opts)

local start_tool = { left = sim:link_pose(cell.left_tool).pos, right = sim:link_pose(cell.right_tool).pos }
local max_speed_ratio = 0.0
local limits = model:limits().velocity
local contacts_seen = 0

sim:run(timeout, function(s)
  local l_done = left.update()
  local r_done = right.update()
  local qd = s:qd()
  for i = 1, #qd do max_speed_ratio = math.max(max_speed_ratio, math.abs(qd[i]) / limits[i]) end
  if s:steps() % log_every == 0 then
    s:log(cell.left_tool, s:link_pose(cell.left_tool).pos)
    s:log(cell.right_tool, s:link_pose(cell.right_tool).pos)
    s:log("left_waypoint", left.index)
    s:log("right_waypoint", right.index)
  end
  if s:steps() % 100 == 0 then
    for _, c in ipairs(s:contacts()) do
      if c.a ~= "floor" and c.b ~= "floor" then contacts_seen = contacts_seen + 1 end
    end
  end
  return not (l_done and r_done)
end)

local function dist(a, b)
  return math.sqrt((a[1] - b[1]) ^ 2 + (a[2] - b[2]) ^ 2 + (a[3] - b[3]) ^ 2)
end
-- A tour that did not finish within `timeout` ends the run well (a short timeout is how a
-- screenshot or a video of the first seconds is taken) but is flagged: finished false, the
-- waypoints each arm completed, and a `warning` in metrics.json and on the console. Its home
-- errors are where the arms were when time ran out, not how closely they returned home.
local finished = left.done and right.done
local function completed(f) return f.done and #f.waypoints or f.index - 1 end
tg.metric("finished", finished)
tg.metric("duration_s", sim:time())
tg.metric("waypoints", #left_wps)
tg.metric("left_waypoints_done", completed(left))
tg.metric("right_waypoints_done", completed(right))
tg.metric("left_tour_clamped", #clamped.left > 0)
tg.metric("right_tour_clamped", #clamped.right > 0)
tg.metric("left_home_error_m", dist(sim:link_pose(cell.left_tool).pos, start_tool.left))
tg.metric("right_home_error_m", dist(sim:link_pose(cell.right_tool).pos, start_tool.right))
tg.metric("max_joint_speed_ratio", max_speed_ratio)
tg.metric("contact_samples", contacts_seen)
print(string.format("dual_arm_tour: %s after %.2f s simulated; home error left %.2f mm, right %.2f mm; " ..
                    "peak joint speed %.0f%% of limit",
                    finished and "finished" or "timed out", sim:time(),
                    1000 * dist(sim:link_pose(cell.left_tool).pos, start_tool.left),
                    1000 * dist(sim:link_pose(cell.right_tool).pos, start_tool.right), 100 * max_speed_ratio))
if not finished then
  local parts = {}
  for _, f in ipairs { left, right } do
    if not f.done then
      parts[#parts + 1] = string.format("the %s arm completed %d of %d waypoints", f.robot, completed(f), #left_wps)
    end
  end
  local warning = string.format("the tour did not finish within timeout = %g s (%s): its home errors are where the arms " ..
                                "stopped, not a return home", timeout, table.concat(parts, ", "))
  tg.metric("warning", warning)
  print("dual_arm_tour: warning: " .. warning)
end
