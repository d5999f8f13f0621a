-- Paper section 4.3: the left arm's flange follows a circle over the table while an obstacle
-- is put into its path for a while; potential-field avoidance (Eq. 2-4, weights Eq. 8) pushes
-- the arm around it and the arm returns to the circle afterwards. The obstacle is a known
-- volume (or, with perceive=true, what the three cameras see). A steep field (a high kp_avoid
-- over a short d0) fed with distances that are a few frames old overshoots and makes the
-- avoidance task switch on and off repeatedly ("recurrence"); a gentler gain does not
-- (docs/controller.md, scripts/recurrence_map.sh). metrics.json also reports the flange's peak
-- acceleration on entering d0, where Eq. 7's damping (damping=smallest) switches on at once.
local dual_arm = require("dual_arm")

local mode = tg.param("mode", { default = "kinematic", choices = { "dynamic", "kinematic" } })
local duration = tg.param("duration", { default = 30.0, min = 1, max = 600, doc = "run length (s)" })
local kp_track = tg.param("kp_track", { default = 1.5, min = 0, max = 20, doc = "tracking gain (1/s), all axes" })
local ybar_track = tg.param("ybar_track", { default = 0.5, min = 0, max = 5, doc = "tracking saturation" })
local kp_avoid = tg.param("kp_avoid", { default = 0.05, min = 0, max = 20, doc = "avoidance gain (m/s)" })
local ybar_avoid = tg.param("ybar_avoid", { default = 0.5, min = 0, max = 5, doc = "avoidance saturation (m/s)" })
local d0 = tg.param("d0", { default = 0.5, min = 0.01, max = 2, doc = "avoidance influence distance (m)" })
local radius = tg.param("radius", { default = 0.15, min = 0.01, max = 0.4, doc = "circle radius (m)" })
local period = tg.param("period", { default = 12.0, min = 1, max = 120, doc = "circle period (s)" })
local obstacle_r = tg.param("obstacle_radius", { default = 0.06, min = 0.01, max = 0.5, doc = "obstacle sphere radius (m)" })
local hold = tg.param("obstacle_hold", { default = 8.0, min = 0.5, max = 100, doc = "time the obstacle stays (s)" })
local lead = tg.param("obstacle_lead", { default = 0.4, min = 0, max = 1,
  doc = "how far ahead on the circle the obstacle is put, as a fraction of a revolution" })
local distance_rate = tg.param("distance_rate", { default = 30.0, min = 1, max = 100000,
  doc = "rate (Hz) at which robot-obstacle distances are refreshed, held in between (the paper's sensor PC delivers them at camera rate)" })
local approach = tg.param("obstacle_approach", { default = 1.0, min = 0, max = 3,
  doc = "distance (m, along +x) from which the obstacle moves into its place" })
local speed = tg.param("obstacle_speed", { default = 0.5, min = 0.01, max = 3, doc = "obstacle speed (m/s)" })
local latency = tg.param("latency", { default = 0.0, min = 0, max = 1,
  doc = "age (s) of the distance information when the controller uses it" })
local eq5 = tg.param("eq5", { default = "weighted", choices = { "printed", "weighted" },
  doc = "Eq. 5 as printed in the paper (W J u = y) or as weighted least squares (W (J u - y))" })
local damping = tg.param("damping", { default = "smallest", choices = { "smallest", "each" },
  doc = "Eq. 7 damping: one delta from the smallest singular value (the paper), or each singular value below eps on its own" })
local eps = tg.param("eps", { default = 0.05, min = 1e-4, max = 1,
  doc = "Eq. 7: singular value below which damping starts" })
local lambda_max = tg.param("lambda_max", { default = 0.1, min = 0, max = 10, doc = "largest damping of Eq. 7" })
local av = require("avoidance_options").declare()
local log_every = tg.param("log_every", { default = 10, min = 1, max = 1000, doc = "trace row every N steps" })
local perceive = tg.param("perceive", { default = false,
  doc = "see the obstacle through the three noisy cameras and the perception chain instead of knowing it" })
local plots = tg.param("plots", { default = true, doc = "write plots/trajectory.png into the output folder" })

local cell = dual_arm.build { mode = mode, robot = dual_arm.robot_param() }
-- Parked far away until it is put into the path.
tg.add_prop { name = "obstacle", shape = "sphere", radius = obstacle_r, xyz = { 5, 5, 0.5 }, kind = "kinematic",
              color = { 0.85, 0.2, 0.2 } }
local model = tg.compile()
local sim = model:new_state()
sim:set_q(dual_arm.home, "left")
sim:set_q(dual_arm.home, "right")

local perc = nil
if perceive then
  perc = tg.perception(sim, require("cameras").three { seed = tg.seed() }, { hide = { "obstacle" } })
end

local start = sim:link_pose(cell.left_tool)
local ctl = tg.controller(model, { weight_outputs = eq5 == "weighted", eps = eps, lambda_max = lambda_max,
                          damping = damping, avoidance = av.method })
ctl:pose_task { name = "circle", link = cell.left_tool, kp = kp_track, ybar = ybar_track, w = 1,
                reference = { kind = "circle", start = start, normal = { 0, 0, 1 }, radius = radius, period = period } }
ctl:pose_task { name = "right_hold", link = cell.right_tool, kp = 1.5, ybar = 0.5, w = 1,
                reference = sim:link_pose(cell.right_tool) }
ctl:avoidance { name = "avoid", robot = "left", kp = kp_avoid, ybar = ybar_avoid, d0 = d0, ds = av.ds, xi = av.xi }

-- The circle's centre and the seeded moment and place where the obstacle enters the path.
local c = { start.pos[1] - radius, start.pos[2], start.pos[3] }
local t_in = 4.0 + 4.0 * math.random()                 -- between 4 and 8 s
local ahead = 2 * math.pi * (t_in / period + lead)      -- the reference gets there lead * period later
local place = { c[1] + radius * math.cos(ahead), c[2] + radius * math.sin(ahead), c[3] }
local t_out = t_in + hold
local obstacle = sim:prop("obstacle")

-- The engine's episode metrics (engine/tuning), sampled after each of this scene's own control
-- cycles: tracking RMS outside avoidance, recurrence, time avoiding, joint limits, and the
-- flange's acceleration from its last three positions over the run and in the 20 ms after each
-- activation and deactivation (entering and leaving d0).
local metrics = tg.metrics(sim, ctl, { track = "circle", avoid = { "avoid" }, link = cell.left_tool, trace_every = log_every,
                                       window = 20, attach = false })
-- min_d: the distance the controller used (held between its distance updates at
-- distance_rate, aged by `latency`, to the perceived volume with perceive=true); min_true: the
-- obstacle's own volume against the links, every step it is in the cell.
local min_d, min_true = math.huge, math.huge
local present = false

local run = sim:run(duration, function(s)
  local t = s:time()
  -- The obstacle comes in from `approach` metres in front of its place, at `speed`, holds, and
  -- goes back the same way (like a hand reaching into the path).
  local travel = approach / speed
  if t >= t_in - travel and t < t_out + travel then
    local f = 1.0
    if t < t_in then f = (t - (t_in - travel)) / travel elseif t > t_out then f = 1.0 - (t - t_out) / travel end
    obstacle:set_pose { xyz = { place[1] + (1 - f) * approach, place[2], place[3] } }
    present = true
  elseif present then
    obstacle:set_pose { xyz = { 5, 5, 0.5 } }
    present = false
  end
  local obstacles
  if perc then obstacles = perc:obstacles() else obstacles = present and { obstacle:volume() } or {} end
  local tick = math.floor(t * distance_rate + 1e-9) ~= math.floor((t - s:dt()) * distance_rate + 1e-9)
  ctl:update(s, obstacles, { refresh = tick or s:steps() == 0 or not present,
                            delay = math.floor(latency / s:dt() + 0.5) })
  metrics:sample(s)
  if present then
    min_d = math.min(min_d, ctl:report("avoid").distance)
    for _, r in ipairs(s:obstacle_distances({ obstacle:volume() })) do
      if r.obstacle then min_true = math.min(min_true, r.distance) end
    end
  end
end)

local f = metrics:figures(run)
local rms = f.tracking_rms_outside_m
tg.metric("tracking_rms_m", rms)
tg.metric("min_distance_m", min_d)
tg.metric("min_true_distance_m", min_true)
tg.metric("recurrence", f.recurrence)
tg.metric("acceleration_max_mps2", f.acceleration_max_mps2)
tg.metric("entry_acceleration_max_mps2", f.entry_acceleration_max_mps2)
tg.metric("exit_acceleration_max_mps2", f.exit_acceleration_max_mps2)
tg.metric("avoidance_time_s", f.avoidance_time_s)
tg.metric("damper_infeasible_s", f.damper_infeasible_s)
tg.metric("damper_qp_failed_s", f.damper_qp_failed_s)
if f.damper_qp_failed_s > 0 then
  print(string.format("warning: the dampers' QP gave no command for %.3f s (the arm was stopped then)", f.damper_qp_failed_s))
end
tg.metric("limits_ok", f.limits_ok)
tg.metric("max_joint_speed_ratio", f.max_joint_speed_ratio)
tg.metric("obstacle_in_s", t_in)
tg.metric("obstacle_out_s", t_out)
tg.metric("obstacle_position", place)
tg.metric("final_tracking_error_m", math.sqrt(ctl:report("circle").error[1] ^ 2 + ctl:report("circle").error[2] ^ 2 +
                                              ctl:report("circle").error[3] ^ 2))
metrics:log { { "desired", "ref_x", "ref_y", "ref_z" }, { "actual", "act_x", "act_y", "act_z" },
              { "avoid_weight", "weight_avoid" }, { "distance", "perceived_distance" }, { "acceleration", "acceleration" } }
local tr = metrics:trace()
local times, xd, xa, wts = tr.t, tr.ref_x, tr.act_x, tr.weight_avoid
local recurrences, active_time, entry_acc_max = f.recurrence, f.avoidance_time_s, f.entry_acceleration_max_mps2
print(string.format("circle_avoid: tracking RMS %.1f mm outside avoidance, min distance %.1f mm as the controller saw it " ..
                    "(true, every step: %.1f mm), %d activations, %.1f s avoiding, peak flange acceleration %.2f m/s^2 on " ..
                    "entering d0", 1000 * rms, 1000 * min_d, 1000 * min_true, recurrences, active_time, entry_acc_max))

local png = tg.output("plots/trajectory.png")
if plots and png then
  tg.plot { file = png, title = "Circle with an obstacle (paper Fig. 11)",
            xlabel = "time (s)", ylabel = "x (m)", ylabel_right = "avoidance weight",
            series = { { name = "desired x", x = times, y = xd }, { name = "actual x", x = times, y = xa },
                       { name = "avoidance weight", x = times, y = wts, right = true } } }
end
