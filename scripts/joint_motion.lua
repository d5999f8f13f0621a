-- Joint-space waypoint following with velocity commands, as a KUKA FRI client sends them:
-- u = kp (q_goal - q), scaled so that no joint exceeds `vmax` times its velocity limit.
local M = {}

local function scaled(u, limits, fraction)
  local scale = 1.0
  for i, v in ipairs(u) do
    local cap = limits[i] * fraction
    if math.abs(v) > cap then scale = math.min(scale, cap / math.abs(v)) end
  end
  for i = 1, #u do u[i] = u[i] * scale end
  return u
end

-- A follower for one robot: waypoints is a list of joint vectors, visited in order.
-- opts: kp (1/s), vmax (fraction of the joint speed limits), tolerance (rad), dwell (s)
function M.follower(sim, robot, waypoints, opts)
  opts = opts or {}
  local kp = opts.kp or 2.0
  local vmax = opts.vmax or 0.5
  local tol = opts.tolerance or 0.01
  local dwell = opts.dwell or 0.2
  local limits = sim:model():limits(robot).velocity
  local f = { index = 1, reached_at = nil, done = false, robot = robot, waypoints = waypoints }

  -- Commands the next velocity; returns true once the last waypoint has been held for `dwell`.
  function f.update()
    local q = sim:q(robot)
    local goal = waypoints[f.index]
    local u, err = {}, 0.0
    for i = 1, #q do
      u[i] = kp * (goal[i] - q[i])
      err = math.max(err, math.abs(goal[i] - q[i]))
    end
    sim:command(scaled(u, limits, vmax), robot)
    if err < tol then
      f.reached_at = f.reached_at or sim:time()
      if sim:time() - f.reached_at >= dwell then
        if f.index == #waypoints then
          f.done = true
        else
          f.index = f.index + 1
          f.reached_at = nil
        end
      end
    else
      f.reached_at = nil
    end
    return f.done, err
  end

  return f
end

return M
