-- Human-robot coexistence (paper section 4.5), the twin end to end: the left arm's flange
-- follows a rectangle over the table, the right arm keeps parallel to it, and a worker walks
-- up to the table, puts a hand into the left arm's path for a while and leaves. Every step runs
-- the whole chain: the cameras (three 320 x 240 or one 640 x 480, 30 Hz, sensor noise) ->
-- background subtraction -> robot self-filter -> cloud -> clusters -> tracked volumes ->
-- link distances -> tasks and the damped pseudo-inverse at 1 kHz -> joint velocities ->
-- physics. The controller sees only the perceived volumes, never the simulated humans.
--
-- Parameters: the set that the genetic algorithm found on scenes/step_pole.lua
-- (docs/figures/ga_best_xi.json), transferred as the paper does: its step task drives the
-- leading arm's trajectory task, its keep-parallel the follower, its avoidance both arms.
-- `--set params=manual` uses the paper's manual set, `--set params_file=best.json` the result
-- of any `twinguard optimize` run; single gains can still be overridden (`--set kp_a=0.2`).
--
-- With --out DIR: metrics.json, trace.csv, plots/ (Fig. 14b trajectories of both parameter
-- sets, distances and weights, timings), screens/ (a Fig. 15-style sequence), coexistence.mp4
-- and report.md, which states the figures in words.
local dual_arm = require("dual_arm")
local cameras = require("cameras")

local mode = tg.param("mode", { default = "dynamic", choices = { "dynamic", "kinematic" }, doc = "physics mode" })
local damping = tg.param("damping", { default = "smallest", choices = { "smallest", "each" },
  doc = "Eq. 7 damping: one delta from the smallest singular value (the paper), or each singular value below eps on its own" })
local duration = tg.param("duration", { default = 24.0, min = 2, max = 600, doc = "simulated time (s)" })
local setup = tg.param("setup", { default = "three", choices = { "three", "single" },
                                  doc = "cameras: three 320 x 240 or one 640 x 480 (paper 4.2.2)" })
local noise = tg.param("noise", { default = true, doc = "sensor noise model on the cameras" })
local humans = tg.param("humans", { default = 1, min = 0, max = 3,
                                    doc = "people: the first blocks the left arm, the others walk past" })
local path = tg.param("path", { default = "front", choices = { "front", "left", "diagonal" },
                                doc = "where the worker comes from" })
local speed = tg.param("human_speed", { default = 1.2, min = 0.2, max = 2.5, doc = "walking speed (m/s)" })
local hold = tg.param("hold", { default = 4.0, min = 0, max = 60, doc = "time the hand stays in the path (s)" })
local arrive = tg.param("arrive", { default = 3.0, min = 0, max = 60, doc = "time the worker sets off (s)" })
local jitter = tg.param("jitter", { default = 0.0, min = 0, max = 1,
  doc = "seeded variation of start, stand and reach points (m), of the times (x 2 s) and of the speed (x 0.5)" })
local set_name = tg.param("params", { default = "ga", choices = { "ga", "manual" }, doc = "controller parameter set" })
local params_file = tg.param("params_file", { default = "", doc = "JSON with a 'parameters' table (twinguard optimize's best.json)" })
local compare = tg.param("compare", { default = true,
  doc = "also run the other parameter set (no video) for the Fig. 14b comparison" })
local video = tg.param("video", { default = true, doc = "write coexistence.mp4 (with --out)" })
local screens = tg.param("screens", { default = 6, min = 0, max = 100, doc = "screenshots in screens/" })
local inflate = tg.param("inflate", { default = 0.05, min = 0, max = 0.5,
  doc = "margin (m) added to every perceived volume: sensor noise plus a hand's travel over a frame and the tracking lag" })
local log_every = tg.param("log_every", { default = 10, min = 1, max = 1000, doc = "trace row every N steps" })

-- The parameter sets.
local MANUAL = { kp_s = 1.5, w_s = 1.0, ybar_s = 0.2, kp_k = 2.5, w_k = 1.0, ybar_k = 0.2, kp_a = 0.1, d0_a = 0.5, ybar_a = 0.5 }
local KEYS = { "kp_s", "w_s", "ybar_s", "kp_k", "w_k", "ybar_k", "kp_a", "d0_a", "ybar_a" }
local STEP_POLE_SET = tg.root() .. "/docs/figures/ga_best_xi.json"
-- A parameter set (a new table: the caller may change it): the manual one, or the one in
-- `file` (default: --set params_file, else the step_pole GA set).
local function load_set(name, file)
  if name == "manual" then
    local copy = {}
    for k, v in pairs(MANUAL) do copy[k] = v end
    return copy, "manual (paper)"
  end
  file = file or (params_file ~= "" and params_file or STEP_POLE_SET)
  local doc = tg.read_json(file)
  if type(doc) ~= "table" or type(doc.parameters) ~= "table" then
    error(file .. ": expected an object with a 'parameters' table (as twinguard optimize writes best.json)")
  end
  local set = {}
  for _, k in ipairs(KEYS) do
    set[k] = doc.parameters[k]
    if type(set[k]) ~= "number" then error(file .. ": parameters." .. k .. " is missing or not a number") end
  end
  return set, file ~= STEP_POLE_SET and ("from " .. file) or "GA optimized"
end
local main_set, main_label = load_set(set_name)
-- Single gains from the command line override the chosen set (declared with its values as defaults).
local bounds = { kp_s = { 0.001, 5 }, w_s = { 0, 1 }, ybar_s = { 0.01, 1 }, kp_k = { 0.001, 5 }, w_k = { 0, 1 },
                 ybar_k = { 0.01, 1 }, kp_a = { 0.001, 2 }, d0_a = { 0.05, 1 }, ybar_a = { 0.01, 1 } }
for _, k in ipairs(KEYS) do
  main_set[k] = tg.param(k, { default = main_set[k], min = bounds[k][1], max = bounds[k][2], tune = true,
                              doc = "controller parameter (default: from the chosen set)" })
end
local other_set, other_label = load_set(set_name == "manual" and "ga" or "manual")

-- The cell and the people.
dual_arm.build { mode = mode }
local rng_state = tg.seed()
local function rand()  -- a small LCG so that variants depend on --seed only
  rng_state = (rng_state * 1103515245 + 12345) % 2147483648
  return rng_state / 2147483648
end
local function j(scale) return (2 * rand() - 1) * jitter * scale end
local starts = { front = { 3.2, 0.6 }, left = { 1.5, 2.8 }, diagonal = { 2.8, -1.9 } }
local plan = {}
for i = 1, humans do
  local s = i == 1 and starts[path] or (i == 2 and { 2.4, -2.8 } or { 2.6, 2.8 })
  plan[i] = { name = i == 1 and "worker" or ("passer_" .. (i - 1)), start = { s[1] + j(0.3), s[2] + j(0.3) } }
  tg.add_human { name = plan[i].name, height = i == 1 and 1.75 or 1.68, xyz = { plan[i].start[1], plan[i].start[2], 0 },
                 heading_deg = 180, color = i == 1 and nil or { 0.3, 0.45, 0.7, 1 } }
end
local worker_plan = {
  stand = { 1.45 + j(0.08), 0.40 + j(0.1) },
  reach = { 0.86 + j(0.05), 0.32 + j(0.06), 1.15 + j(0.05) },
  away = { 3.0, -1.6 },
  set_off = arrive + math.abs(j(2.0)),
  speed = speed * (1 + j(0.5)),
  hold = hold + j(2.0),
}

local model = tg.compile()

-- The step's stages (DESIGN.md) as plotted: the sensing ones once per frame set, the others
-- per step (engine/twin/twin.h).
local STAGES = { "sense", "perceive", "volumes", "distance", "control", "record", "script", "act", "view" }
local PER_STEP = { distance = true, control = true, record = true, script = true, act = true, view = true }

-- One episode with one parameter set; returns its signals and figures. The chain runs in the
-- engine's step (cameras, perception, distances, control, physics) and its metrics are the
-- engine's (tg.metrics); this function sets the episode up and takes screenshots.
local function episode(p, opts)
  local sim = model:new_state()
  sim:set_q(dual_arm.home, "left")
  sim:set_q(dual_arm.home, "right")
  local cams = setup == "three" and cameras.three { noise = noise, seed = tg.seed() } or
                 { cameras.single { noise = noise, seed = tg.seed() } }
  local perc = tg.perception(sim, cams, { inflate = inflate })
  if opts.video then tg.video(tg.output("coexistence.mp4"), { width = 640, height = 480 }) end

  -- The leading arm's rectangle over the table (flange orientation held), 10 s a lap.
  local start = sim:link_pose("left_tool")
  local corners = { { 0.55, 0.15, 1.15 }, { 0.80, 0.15, 1.15 }, { 0.80, 0.45, 1.15 }, { 0.55, 0.45, 1.15 } }
  local poses, times = { start }, { 0.0 }
  local t, lap = 2.0, { 3.0, 2.0, 3.0, 2.0 }
  poses[2], times[2] = { xyz = corners[1], quat = start.quat }, t
  while t < duration + 10 do
    for k = 2, 5 do
      t = t + lap[k - 1]
      poses[#poses + 1], times[#times + 1] = { xyz = corners[(k - 1) % 4 + 1], quat = start.quat }, t
    end
  end
  -- 5 % below the iiwa's joint speed limits: in dynamic mode the joint servos overshoot a
  -- command at the limit by about 1 %.
  local ctl = tg.controller(model, { velocity_scale = 0.95, damping = damping })
  ctl:pose_task { name = "traj", link = "left_tool", kp = p.kp_s, w = p.w_s, ybar = p.ybar_s,
                  reference = { kind = "waypoints", poses = poses, times = times } }
  ctl:keep_parallel { name = "keep", link = "right_tool", other = "left_tool", kp = p.kp_k, w = p.w_k, ybar = p.ybar_k }
  ctl:avoidance { name = "avoid_left", robot = "left", kp = p.kp_a, d0 = p.d0_a, ybar = p.ybar_a }
  ctl:avoidance { name = "avoid_right", robot = "right", kp = p.kp_a, d0 = p.d0_a, ybar = p.ybar_a }
  -- The controller sees only the perceived volumes, refreshed at every frame set.
  sim:attach_controller(ctl, { obstacles = perc })
  -- Tracking outside avoidance counts after the first approach to the rectangle (3 s); the true
  -- distance to the people is sampled every 5 ms.
  local metrics = tg.metrics(sim, ctl, { track = "traj", follow = "keep", avoid = { "avoid_left", "avoid_right" },
                                         link = "left_tool", warmup = 3.0, human_every = 5, trace_every = log_every })

  -- The people's day.
  local leave_at = 0
  for i, h in ipairs(plan) do
    local human = sim:human(h.name)
    if i == 1 then
      human:stand(worker_plan.set_off)
      human:walk_to(worker_plan.stand, worker_plan.speed)
      human:turn(180, 0.6)
      human:reach("right", worker_plan.reach, 2.0)
      human:stand(math.max(0, worker_plan.hold))
      human:lower("right", 0.8)
      leave_at = human:leave(worker_plan.away, worker_plan.speed)
    else
      human:stand(2.0 + 3.0 * i)
      human:leave(i == 2 and { 2.2, 2.8 } or { 2.4, -2.8 }, 1.0)
    end
  end

  local shots, next_shot = 0, 2.0
  local run = sim:run(duration, opts.screens and screens > 0 and tg.out_dir() and function(s)
    if s:time() >= next_shot then
      shots = shots + 1
      tg.screenshot(s, tg.output(string.format("screens/screen_%02d.png", shots)), { overlay = true })
      next_shot = next_shot + math.max(1.0, (duration - 2.0) / screens)
      if shots >= screens then next_shot = math.huge end
    end
  end or nil)

  local f = metrics:figures(run)
  local tr = metrics:trace()
  local r = { t = tr.t, ref_x = tr.ref_x, ref_y = tr.ref_y, act_x = tr.act_x, act_y = tr.act_y, d_true = tr.true_distance,
              d_perc = tr.perceived_distance, w_left = tr.weight_avoid_left, w_right = tr.weight_avoid_right }
  if opts.trace then
    metrics:log { { "left_ref", "ref_x", "ref_y", "ref_z" }, { "left_actual", "act_x", "act_y", "act_z" },
                  { "left_error", "track_error" }, { "right_keep_error", "follow_error" },
                  { "true_distance", "true_distance" }, { "perceived_distance", "perceived_distance" },
                  { "avoid_weight_left", "weight_avoid_left" }, { "avoid_weight_right", "weight_avoid_right" },
                  { "avoiding", "avoiding" }, { "obstacles", "obstacles" } }
  end
  local st = metrics:stage_trace()
  r.perc_t, r.stage = st.t, {}
  for _, name in ipairs(STAGES) do r.stage[name] = st[name] end
  -- The engine's figures under this scene's names (the left arm leads, the right one follows).
  r.figures = {
    min_true_distance_m = f.min_true_distance_m, min_true_distance_link = f.min_true_distance_link,
    min_perceived_distance_m = f.min_perceived_distance_m,
    tracking_rms_left_outside_m = f.tracking_rms_outside_m, tracking_rms_right_outside_m = f.follow_rms_outside_m,
    tracking_rms_left_avoiding_m = f.tracking_rms_avoiding_m, tracking_rms_right_avoiding_m = f.follow_rms_avoiding_m,
    avoidance_time_s = f.avoidance_time_s, recurrence = f.recurrence, avoidance_off_at_s = f.avoidance_off_at_s,
    worker_left_at_s = leave_at, back_on_trajectory_at_s = f.back_on_trajectory_at_s, return_time_s = f.return_time_s,
    tracking_band_m = f.tracking_band_m, limits_ok = f.limits_ok, max_joint_speed_ratio = f.max_joint_speed_ratio,
    real_time_factor = f.real_time_factor, wall_time_s = f.wall_time_s, sim_time_s = f.sim_time_s,
    camera_frames = cams[1]:frame_count(), perception_excess_max_m = f.perception_excess_max_m,
    perception_blind_s = f.perception_blind_s, perception_conservative = f.perception_conservative,
    left_acceleration_rms_avoiding = f.acceleration_rms_avoiding_mps2,
  }
  r.perc_timings, r.stage_timings = perc:timings(), sim:timings()
  sim:close()
  return r
end

-- Tuning on the whole chain (`twinguard optimize scenes/coexistence.lua`): each individual is
-- one perceived-obstacle episode, without video, screenshots or trace. The fitness follows
-- Eq. 9-13 with this scenario's criteria: the leading arm's tracking RMS outside avoidance (the
-- trajectory takes the place of the paper's step response), the follower's keep-parallel RMS,
-- and the minimum true distance to a person, which the controller never sees (it has only the
-- perceived volumes). Subtask weights as the paper's alpha (0.2, 0.3, 0.5).
local TUNE_SPEC = {
  regularize = true,
  criteria = {
    { name = "tracking_rms", centre = 0.04, slope = 0.01 },                        -- m
    { name = "keep_rms", centre = 0.02, slope = 0.007 },                           -- m
    { name = "min_true_distance", centre = 0.08, slope = 0.02, higher = true },    -- m
  },
  subtasks = {
    { name = "traj", weight = 0.2, criteria = { "tracking_rms" } },
    { name = "keep", weight = 0.3, criteria = { "keep_rms" } },
    { name = "avoid", weight = 0.5, criteria = { "min_true_distance" } },
  },
}
local function tune_result(p)
  local f = episode(p, {}).figures
  local raw = { tracking_rms = f.tracking_rms_left_outside_m, keep_rms = f.tracking_rms_right_outside_m,
                min_true_distance = f.min_true_distance_m }
  local fit = tg.fitness(raw, TUNE_SPEC)
  raw.recurrence, raw.avoidance_time_s = f.recurrence, f.avoidance_time_s  -- reported, not in the fitness
  return { f = fit.f, xi = fit.xi, subtasks = fit.subtasks, criteria = raw }
end
-- The paper's two sets (Table 2) and the set the GA found on scenes/step_pole.lua, which
-- `twinguard optimize` evaluates in this scenario beside its own best.
REFERENCE_SETS = {
  { name = "manual (paper)", params = (load_set("manual")) },
  { name = "optimized (paper)", params = { kp_s = 2.651, w_s = 1.000, ybar_s = 0.361, kp_k = 1.578, w_k = 0.919,
                                           ybar_k = 0.371, kp_a = 0.001, d0_a = 0.654, ybar_a = 0.768 } },
  { name = "step_pole GA (docs/figures/ga_best_xi.json)", params = (load_set("ga", STEP_POLE_SET)) },
}
tg.episode(tune_result)
if tg.tuning() then return end

local main = episode(main_set, { video = video and tg.out_dir() ~= nil, trace = true, screens = true })
tg.video_stop()  -- the comparison episode is not filmed
local other = compare and episode(other_set, {}) or nil
local f = main.figures

for k, v in pairs(f) do tg.metric(k, v) end
tg.metric("parameter_set", main_label)
for _, k in ipairs(KEYS) do tg.metric("param_" .. k, main_set[k]) end
if other then
  for _, k in ipairs { "min_true_distance_m", "min_perceived_distance_m", "tracking_rms_left_outside_m",
                       "tracking_rms_left_avoiding_m", "avoidance_time_s", "recurrence", "return_time_s",
                       "left_acceleration_rms_avoiding" } do
    tg.metric("other_" .. k, other.figures[k])
  end
  tg.metric("other_parameter_set", other_label)
end
-- Table 1 rows (perception sub-stages) and the step's stages: mean, std, worst.
local rows = {}
for _, name in ipairs { "background", "self_filter", "cloud", "clustering", "volumes", "total" } do
  local st = main.perc_timings[name]
  tg.metric("perception_" .. name .. "_ms", { st.mean_ms, st.std_ms, st.max_ms })
  rows[#rows + 1] = { "perception: " .. name, st }
end
for _, name in ipairs(STAGES) do
  local st = main.stage_timings[name]
  if st then
    tg.metric("stage_" .. name .. "_ms", { st.mean_ms, st.std_ms, st.max_ms })
    rows[#rows + 1] = { "step stage: " .. name, st }
  end
end

local verdict = f.min_true_distance_m > 0 and f.limits_ok
local function cm(d) return d < math.huge and string.format("%.1f cm", 100 * d) or "nobody near" end
-- An RMS over no samples (no avoidance phase) is NaN: said in words instead.
local function mm(x) return x == x and string.format("%.1f mm", 1000 * x) or "none" end
local avoiding = f.recurrence == 0 and "never avoiding" or
                   string.format("%s while avoiding (%.1f s, %d activations); %s", mm(f.tracking_rms_left_avoiding_m),
                                 f.avoidance_time_s, f.recurrence,
                                 f.return_time_s == f.return_time_s and
                                   string.format("back on the trajectory %.1f s after the avoidance ended", f.return_time_s)
                                   or "not back on the trajectory by the end (still avoiding, or still outside its band)")
print(string.format("coexistence (%s): nearest true distance %s%s, nearest perceived %s; " ..
                    "left tracking RMS %s outside avoidance, %s; limits %s; %.2fx real time%s",
                    main_label, cm(f.min_true_distance_m), f.min_true_distance_link ~= "" and " (" .. f.min_true_distance_link .. ")" or "",
                    cm(f.min_perceived_distance_m), mm(f.tracking_rms_left_outside_m), avoiding,
                    f.limits_ok and "kept" or "EXCEEDED", f.real_time_factor,
                    f.perception_conservative and "" or string.format("; PERCEPTION NOT CONSERVATIVE (perceived up to %.0f cm " ..
                      "farther than true; %.1f s blind to a person within 0.5 m)", 100 * f.perception_excess_max_m, f.perception_blind_s)))

if not tg.out_dir() then return end

-- Plots.
local function series(name, x, y, extra)
  local s = { name = name, x = x, y = y }
  for k, v in pairs(extra or {}) do s[k] = v end
  return s
end
local fig = {}
for _, axis in ipairs { "x", "y" } do
  local s = { series("reference " .. axis, main.t, main["ref_" .. axis]),
              series(main_label .. ": actual " .. axis, main.t, main["act_" .. axis]) }
  if other then s[#s + 1] = series(other_label .. ": actual " .. axis, other.t, other["act_" .. axis]) end
  s[#s + 1] = series("avoidance weight (left)", main.t, main.w_left, { right = true })
  local file = "plots/fig14b_" .. axis .. ".png"
  tg.plot { file = tg.output(file), title = "Left end effector, " .. axis .. " (paper Fig. 14b)", xlabel = "time (s)",
            ylabel = axis .. " (m)", ylabel_right = "weight", series = s }
  fig[#fig + 1] = file
end
tg.plot { file = tg.output("plots/distances.png"), title = "Human-robot distance and avoidance weights",
          xlabel = "time (s)", ylabel = "distance (m)", ylabel_right = "weight",
          series = { series("true (simulated humans)", main.t, main.d_true), series("perceived (what the controller sees)", main.t, main.d_perc),
                     series("weight left", main.t, main.w_left, { right = true }),
                     series("weight right", main.t, main.w_right, { right = true }) } }
local timing_series = {}
for _, name in ipairs(STAGES) do
  timing_series[#timing_series + 1] = series(name .. (PER_STEP[name] and " (per step)" or " (per frame set)"), main.perc_t,
                                             main.stage[name], { right = PER_STEP[name] or false })
end
tg.plot { file = tg.output("plots/timings.png"), title = "Time of each stage of the step", xlabel = "time (s)",
          ylabel = "ms per frame set", ylabel_right = "ms per step", series = timing_series }

-- report.md: the figures in words, through the report layer (tg.markdown).
local md = tg.markdown()
local lines = {}
local function w(fmt, ...) lines[#lines + 1] = string.format(fmt, ...) end
-- The lines written since the last block, as one paragraph.
local function para()
  md:paragraph(lines)
  lines = {}
end
md:heading(1, "Coexistence run (paper section 4.5)")
w("Scene `scenes/coexistence.lua`, seed %d, %s mode, %s camera set-up%s, %d human(s), worker from the %s at %.2f m/s.",
  tg.seed(), mode, setup == "three" and "three 320 x 240" or "one 640 x 480", noise and " with sensor noise" or "",
  humans, path, worker_plan.speed)
w("Parameter set: %s (kp_s %.3f, w_s %.3f, ybar_s %.3f, kp_k %.3f, w_k %.3f, ybar_k %.3f, kp_a %.3f, d0_a %.3f, ybar_a %.3f).",
  main_label, main_set.kp_s, main_set.w_s, main_set.ybar_s, main_set.kp_k, main_set.w_k, main_set.ybar_k,
  main_set.kp_a, main_set.d0_a, main_set.ybar_a)
para()
md:heading(2, "What happened")
if humans == 0 then
  w("Nobody came: the arms ran their trajectory alone.")
else
  if f.worker_left_at_s <= f.sim_time_s then
    w("The worker set off at %.1f s, held a hand in the left arm's path for %.1f s and was gone at %.1f s.",
      worker_plan.set_off, math.max(0, worker_plan.hold), f.worker_left_at_s)
  else
    w("The worker set off at %.1f s and was still in the cell when the run ended at %.1f s (leaving was planned for %.1f s).",
      worker_plan.set_off, f.sim_time_s, f.worker_left_at_s)
  end
end
w("The nearest any link came to a person was **%.1f cm** (true geometry, %s); the controller, which sees only the",
  100 * f.min_true_distance_m, f.min_true_distance_link ~= "" and f.min_true_distance_link or "no contact")
w("perceived volumes, saw at least **%.1f cm**. %s", 100 * f.min_perceived_distance_m,
  f.min_true_distance_m > 0 and "No link touched a person." or "**A link touched a person.**")
if f.perception_excess_max_m == f.perception_excess_max_m then
  if f.perception_conservative then
    if f.perception_excess_max_m <= 0 then
      w("Perception was conservative: while someone was within 1 m, the perceived distance was always at least %.1f cm",
        -100 * f.perception_excess_max_m)
      w("smaller than the true one.")
    else
      w("Perception was conservative within the sensor tolerance: while someone was within 1 m, the perceived distance")
      w("exceeded the true one by at most %.1f cm (3 cm allowed).", 100 * f.perception_excess_max_m)
    end
  else
    w("**Perception was not conservative**: while someone was within 1 m, the perceived distance exceeded the true one by up")
    w("to %.0f cm, and for %.1f s a person within 0.5 m of a link had nothing perceived within 0.3 m of that (a person, or",
      100 * f.perception_excess_max_m, f.perception_blind_s)
    w("part of one, that the cameras did not see: occlusion).")
  end
end
if f.recurrence == 0 then
  w("The avoidance tasks never switched on. The left flange tracked its rectangle with an RMS error of %s;",
    mm(f.tracking_rms_left_outside_m))
  w("the right arm kept parallel with %s.", mm(f.tracking_rms_right_outside_m))
else
  w("The avoidance tasks were active for %.1f s in %d activation(s) (recurrence); the left flange's RMS acceleration",
    f.avoidance_time_s, f.recurrence)
  w("while avoiding was %.3f m/s² (the smoothness of the reaction).", f.left_acceleration_rms_avoiding)
  w("The left flange tracked its rectangle with an RMS error of %s outside the avoidance phase and %s during it;",
    mm(f.tracking_rms_left_outside_m), mm(f.tracking_rms_left_avoiding_m))
  w("the right arm kept parallel with %s and %s.", mm(f.tracking_rms_right_outside_m), mm(f.tracking_rms_right_avoiding_m))
end
if f.recurrence == 0 then
  w("The avoidance never switched on: there was nothing to return from.")
elseif f.return_time_s == f.return_time_s then
  w("After the avoidance ended (%.1f s) the left flange was back within its free-running band (%.1f mm) after %.1f s.",
    f.avoidance_off_at_s, 1000 * f.tracking_band_m, f.return_time_s)
else
  w("The left flange was not back within its free-running band (%.1f mm) by the end of the run: the avoidance was", 1000 * f.tracking_band_m)
  w("still on, or its error still outside the band.")
end
w("Joint limits and joint speed limits were %s (largest speed %.0f %% of the limit).", f.limits_ok and "kept" or "EXCEEDED",
  100 * f.max_joint_speed_ratio)
w("The run took %.1f s of wall time for %.1f s simulated: **%.2f x real time** with every camera rendered%s.",
  f.wall_time_s, f.sim_time_s, f.real_time_factor, video and ", and the video written" or "")
para()
if other then
  local o = other.figures
  w("With the %s set instead: nearest true distance %.1f cm, perceived %.1f cm, left tracking RMS %s outside and",
    other_label, 100 * o.min_true_distance_m, 100 * o.min_perceived_distance_m, mm(o.tracking_rms_left_outside_m))
  w("%s during avoidance, %.1f s avoiding in %d activation(s), RMS acceleration while avoiding %.3f m/s².",
    mm(o.tracking_rms_left_avoiding_m), o.avoidance_time_s, o.recurrence, o.left_acceleration_rms_avoiding)
  para()
end
md:heading(2, "Timings (ms: mean, standard deviation, worst)")
local table_rows = {}
for _, row in ipairs(rows) do
  table_rows[#table_rows + 1] = { row[1], row[2].mean_ms, row[2].std_ms, row[2].max_ms, math.tointeger(row[2].count) }
end
md:table({ "stage", "mean", "std", "worst", "count" }, table_rows)
md:paragraph { "Sensing stages (sense, perceive, volumes, perception: ...) per frame set; the others per 1 ms step. " ..
               "Each stage is timed by the engine's step itself; script is this scene's callback (screenshots), " ..
               "view the video frames." }
md:heading(2, "Not modelled")
md:bullets {
  "Speed and separation monitoring (ISO/TS 15066): no protective stop or speed scaling; the figures above are the " ..
    "avoidance controller's alone, not a safety rating.",
  "People are kinematic capsules that follow a script: they do not react to the robot, and contact forces on them " ..
    "are not computed.",
  "Sensors: the depth noise is a Kinect-class model (axial noise, disparity steps, shadows at edges); interference " ..
    "between the cameras, multipath, motion blur and exposure are not modelled.",
  "Latency: a frame set is perceived in the step it is rendered and its volumes reach the controller at once, so " ..
    "the obstacles are at most one frame (33 ms) old; a real sensor PC's processing time is not added.",
  "The arms are velocity-servoed Bullet multibodies: the KUKA controller's dynamics, its own safety functions and " ..
    "the FRI link's latency are not modelled.",
}
md:heading(2, "Files")
local files = {}
for _, file in ipairs(fig) do files[#files + 1] = string.format("![%s](%s)", file, file) end
files[#files + 1] = "![distances](plots/distances.png)"
files[#files + 1] = "![timings](plots/timings.png)"
if screens > 0 then files[#files + 1] = string.format("screens/screen_01.png ... : the cell every %.1f s", math.max(1.0, (duration - 2.0) / screens)) end
if video then files[#files + 1] = "coexistence.mp4: the whole run in real time" end
files[#files + 1] = string.format("metrics.json (every figure above), trace.csv (per %d steps), params.json", log_every)
md:bullets(files)
md:write(tg.output("report.md"))
print("coexistence: report in " .. tg.output("report.md") .. (verdict and "" or " (acceptance NOT met)"))
