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
-- of a `twinguard optimize` run of this scene or of step_pole (all nine gains, and the dampers'
-- ds and xi if it has them; any other name is an error); single gains can still be overridden
-- (`--set kp_a=0.2`).
--
-- With --out DIR: metrics.json, trace.csv, plots/ (Fig. 14b trajectories of both parameter
-- sets, distances and weights, timings), screens/ (a Fig. 15-style sequence), coexistence.mp4
-- and report.md, which states the figures in words.
local dual_arm = require("dual_arm")
local cameras = require("cameras")

local mode = tg.param("mode", { default = "dynamic", choices = { "dynamic", "kinematic" }, doc = "physics mode" })
local damping = tg.param("damping", { default = "smallest", choices = { "smallest", "each" },
  doc = "Eq. 7 damping: one delta from the smallest singular value (the paper), or each singular value below eps on its own" })
local params_file = tg.param("params_file", { default = "", doc = "JSON with a 'parameters' table (twinguard optimize's best.json)" })
local av_options = require("avoidance_options")
-- What a parameter file may give: the nine of Eq. 11 (all of them) and the dampers' ds and xi.
local eq11 = require("eq11")
local KEYS = eq11.NAMES
local FILE_RANGES = eq11.file_ranges(av_options.RANGES)
local function read_params(file) return require("params_file").read(file, FILE_RANGES, { required = KEYS }) end
local av = av_options.declare { defaults = params_file ~= "" and read_params(params_file) or nil }
local duration = tg.param("duration", { default = 24.0, min = 2, max = 600, doc = "simulated time (s)" })
local setup = tg.param("setup", { default = "three", choices = { "three", "single" },
                                  doc = "cameras: three 320 x 240 or one 640 x 480 (paper 4.2.2)" })
local noise = tg.param("noise", { default = true, doc = "sensor noise model on the cameras" })
local humans = tg.param("humans", { default = 1, min = 0, max = 3,
                                    doc = "people: the first blocks the left arm, the others walk past" })
local path = tg.param("path", { default = "front", choices = { "front", "left", "diagonal" },
                                doc = "where the worker comes from (diagonal: from the front right)" })
local speed = tg.param("human_speed", { default = 1.2, min = 0.2, max = 2.5,
                                        doc = "walking speed (m/s); the walk is made long enough to reach it" })
local reach = { tg.param("reach_x", { default = 0.76, min = 0.3, max = 1.3, doc = "where the hand reaches: x (m), on the left arm's path" }),
                tg.param("reach_y", { default = 0.45, min = -0.7, max = 0.7, doc = "where the hand reaches: y (m)" }),
                tg.param("reach_z", { default = 1.18, min = 0.8, max = 1.6, doc = "where the hand reaches: height (m)" }) }
local reach_time = tg.param("reach_time", { default = 1.0, min = 0.1, max = 5, doc = "time the hand takes to reach (s)" })
local carry_box = tg.param("box", { default = false,
  doc = "the worker carries a 0.40 x 0.20 x 0.25 m box in the reaching (right) hand and holds it into the cell" })
local hold = tg.param("hold", { default = 4.0, min = 0, max = 60, doc = "time the hand stays in the path (s)" })
local intrusion = tg.param("intrusion", { default = tg.campaign() and "random" or "scripted", choices = { "scripted", "random" },
  doc = "scripted: the parameters above; random: drawn from the scene's INTRUSIONS with --seed (twinguard campaign)" })
local blind = tg.param("blind", { default = false,
  doc = "nothing perceived (no cameras): the avoidance and the safety layer see no one; a campaign run's blind twin" })
local arrive = tg.param("arrive", { default = 3.0, min = 0, max = 60, doc = "time the worker sets off (s)" })
local jitter = tg.param("jitter", { default = 0.0, min = 0, max = 1,
  doc = "seeded variation of start, stand and reach points (m), of the times (x 2 s) and of the speed (x 0.5)" })
local set_name = tg.param("params", { default = "ga", choices = { "ga", "manual" }, doc = "controller parameter set" })
local compare = tg.param("compare", { default = true,
  doc = "also run the other parameter set (no video) for the Fig. 14b comparison" })
local ssm = tg.param("ssm", { default = true,
  doc = "speed and separation monitoring (ISO/TS 15066 5.5.4) after the controller: scale the arms down, then stop them, when a person is nearer than S_p" })
local blind_twin = tg.param("blind_twin", { default = true,
  doc = "also run the blind twin (same seed, nothing perceived): how close the intrusion comes without avoidance" })
local video = tg.param("video", { default = true, doc = "write coexistence.mp4 (with --out)" })
local screens = tg.param("screens", { default = 6, min = 0, max = 100, doc = "screenshots in screens/" })
local inflate = tg.param("inflate", { default = 0.05, min = 0, max = 0.5,
  doc = "margin (m) added to every perceived volume: sensor noise plus a hand's travel over a frame and the tracking lag" })
local log_every = tg.param("log_every", { default = 10, min = 1, max = 1000, doc = "trace row every N steps" })

-- The parameter sets.
local STEP_POLE_SET = tg.root() .. "/docs/figures/ga_best_xi.json"
-- A parameter set (a new table: the caller may change it): the manual one, or the one in
-- `file` (default: --set params_file, else the step_pole GA set).
local function load_set(name, file)
  if name == "manual" then return eq11.manual(), "manual (paper)" end
  file = file or (params_file ~= "" and params_file or STEP_POLE_SET)
  local values = read_params(file)
  local set = {}
  for _, k in ipairs(KEYS) do set[k] = values[k] end
  return set, file ~= STEP_POLE_SET and ("from " .. file) or "GA optimized"
end
local main_set, main_label = load_set(set_name)
-- Single gains from the command line override the chosen set (declared with its values as defaults).
-- `live`: the tasks each one sets, which twinguard serve changes in a running episode.
local LIVE = { kp_s = { "traj.kp" }, w_s = { "traj.w" }, ybar_s = { "traj.ybar" }, kp_k = { "keep.kp" }, w_k = { "keep.w" },
               ybar_k = { "keep.ybar" }, kp_a = { "avoid_left.kp", "avoid_right.kp" },
               d0_a = { "avoid_left.d0", "avoid_right.d0" }, ybar_a = { "avoid_left.ybar", "avoid_right.ybar" } }
for _, k in ipairs(KEYS) do
  main_set[k] = tg.param(k, { default = main_set[k], min = eq11.RANGES[k][1], max = eq11.RANGES[k][2], tune = true, live = LIVE[k],
                              doc = "controller parameter (default: from the chosen set)" })
end
local other_set, other_label = load_set(set_name == "manual" and "ga" or "manual")

-- The cell and the people. A scripted intrusion (the default) takes its geometry from the
-- parameters above; `--set intrusion=random` draws it from INTRUSIONS below with --seed (what
-- `twinguard campaign` does, run after run), so that `twinguard run ... --seed N` repeats run N.
local cell = dual_arm.build { mode = mode, robot = dual_arm.robot_param() }
local campaign = require("campaign")
local max_people = intrusion == "random" and 3 or humans
local BOX_SIZE = { 0.40, 0.20, 0.25 }  -- m: along the forearm, across, and the third side
for i = 1, max_people do
  -- Declared where they stand at the start; each episode's plan moves them (sim:human):
  -- a person without a plan in an episode is never there.
  tg.add_human { name = i == 1 and "worker" or ("passer_" .. (i - 1)), height = i == 1 and 1.75 or 1.68,
                 xyz = { 3.2, (i - 2) * 1.4, 0 }, heading_deg = 180, present = false,
                 color = i > 1 and { 0.3, 0.45, 0.7, 1 } or nil,  -- the worker in the default colour
                 -- The worker's box (a part or a small load carrier), held by one end in the
                 -- reaching hand when the plan says so: it reaches 0.35 m beyond the hand.
                 box = i == 1 and BOX_SIZE or nil, box_hand = i == 1 and "right" or nil,
                 box_color = i == 1 and { 0.3, 0.6, 0.35, 1 } or nil }
end

-- The distributions of a random intrusion (twinguard campaign draws one per run; see
-- docs/safety.md). Reach targets lie in and around the left arm's swept path: the rectangle
-- x 0.55..0.80, y 0.15..0.45 at z 1.15 that its flange follows, and the links above it.
INTRUSIONS = {
  { name = "approach", choices = { "front", "front_left", "front_right", "left" },
    doc = "where the worker comes from: straight at the table's far side, diagonally from either side, or to its left end" },
  { name = "speed", uniform = { 0.5, 2.0 }, unit = "m/s", doc = "walking speed (the walk is long enough to reach it)" },
  { name = "lead", uniform = { -0.5, 1.5 }, unit = "s",
    doc = "the hand aims where the left flange's path will be this long after the hand gets there (< 0: where it was)" },
  { name = "reach_dx", uniform = { -0.06, 0.06 }, unit = "m", doc = "reach target offset from that point: x" },
  { name = "reach_dy", uniform = { -0.06, 0.06 }, unit = "m", doc = "reach target offset: y" },
  { name = "reach_dz", uniform = { -0.05, 0.15 }, unit = "m", doc = "reach target offset: height (the wrist and forearm are above the flange)" },
  { name = "reach_time", uniform = { 0.3, 2.0 }, unit = "s", doc = "time the hand takes to get there" },
  { name = "hold", uniform = { 0.3, 3.0 }, unit = "s", doc = "time the hand stays" },
  { name = "start", uniform = { 0.0, 3.0 }, unit = "s", doc = "when the worker sets off" },
  { name = "phase", uniform = { 0.0, 10.0 }, unit = "s", doc = "the left arm's task phase: where on its 10 s lap it starts" },
  { name = "people", integer = { 1, 3 }, doc = "the worker and up to two people walking past the table" },
  { name = "passer_speed", uniform = { 0.5, 2.0 }, unit = "m/s", doc = "the others' walking speed" },
  { name = "fault", choices = { "none", "dropout", "frozen", "latency", "nan_burst", "noise" },
    weights = { 5, 1, 1, 1, 1, 1 }, doc = "a camera fault during the intrusion (none half of the time)" },
  -- Drawn last, so that adding it left the draws above unchanged for every seed.
  { name = "fault_camera", integer = { 1, 3 }, doc = "the camera it strikes (of the three)" },
  { name = "fault_start", uniform = { -1.0, 1.0 }, unit = "s", doc = "its start against the start of the reach" },
  { name = "fault_length", uniform = { 0.3, 3.0 }, unit = "s", doc = "how long it lasts" },
  { name = "fault_level", uniform = { 0.0, 1.0 }, doc = "its severity: latency 50..300 ms, NaN fraction 0.1..0.9, noise x2..x6" },
  { name = "box", choices = { "none", "carried" }, weights = { 2, 1 },
    doc = "the worker carries the 0.40 x 0.20 x 0.25 m box in the reaching hand, from the start, and holds it into the cell (a third of the runs)" },
}

-- The table's far side (x 1.30) and left end (y 0.70), and where a person stands to reach
-- (x, y) with the right hand (shoulder 0.18 m to the right of the body's axis).
local TABLE_FAR_X, TABLE_LEFT_Y, SHOULDER = 1.30, 0.70, 0.18
local function stand_for(approach, target)
  if approach == "left" then
    -- Facing -y: the right hand is on the -x side.
    return { target[1] + SHOULDER, TABLE_LEFT_Y + 0.14 }, -90
  end
  return { TABLE_FAR_X + 0.12, target[2] - SHOULDER }, 180
end
local APPROACH_DIR = { front = { 1, 0 }, front_left = { 0.7071, 0.7071 }, front_right = { 0.7071, -0.7071 }, left = { 0, 1 } }
-- A walk long enough to reach `v` (trapezoidal profile at the humans' 1.2 m/s^2, plus 1 m at speed).
local function walk_length(v) return math.max(1.8, v * v / 1.2 + 1.0) end

local CORNERS = { { 0.55, 0.15, 1.15 }, { 0.80, 0.15, 1.15 }, { 0.80, 0.45, 1.15 }, { 0.55, 0.45, 1.15 } }
local LAP = { 3.0, 2.0, 3.0, 2.0 }  -- s per edge, from corner k to corner k + 1
-- The point of the rectangle `u` s into a lap, and the corner that follows it.
local function rect_point(u)
  u = u % 10.0
  for k = 1, 4 do
    if u < LAP[k] then
      local a, b, f = CORNERS[k], CORNERS[k % 4 + 1], u / LAP[k]
      return { a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]), a[3] + f * (b[3] - a[3]) }, k % 4 + 1, LAP[k] - u
    end
    u = u - LAP[k]
  end
  return CORNERS[1], 2, LAP[1]
end

-- The plan of one episode: the people's timelines, the task phase and the camera fault.
local function plan_for(seed)
  local d
  if intrusion == "random" then
    d = campaign.draw(INTRUSIONS, seed)
  else
    local g = campaign.generator(seed)
    local function j(scale) return (2 * g() - 1) * jitter * scale end
    d = { approach = path == "front" and "front" or (path == "left" and "left" or "front_right"),
          speed = speed * (1 + j(0.5)), reach_x = reach[1] + j(0.05), reach_y = reach[2] + j(0.06), reach_z = reach[3] + j(0.05),
          reach_time = reach_time, hold = hold + j(2.0), start = arrive + math.abs(j(2.0)), phase = 0.0, people = humans,
          passer_speed = 1.0, fault = "none", box = carry_box and "carried" or "none" }
  end
  local dir = APPROACH_DIR[d.approach]
  local L = walk_length(d.speed)
  local target, aim = nil, nil
  if d.lead then
    -- Aimed at the flange's path: estimated here from the walk (trapezoid at 1.2 m/s^2), made
    -- exact in the episode once the walk is scheduled.
    aim = function(t_hand)
      local p = rect_point(d.phase + math.max(0, t_hand + d.lead - 2.0))
      return { p[1] + d.reach_dx, p[2] + d.reach_dy, p[3] + d.reach_dz }
    end
    target = aim(d.start + L / d.speed + d.speed / 1.2 + 0.6 + d.reach_time)
  else
    target = { d.reach_x, d.reach_y, d.reach_z }
  end
  local stand, facing = stand_for(d.approach, target)
  local plan = { draw = d, target = target, aim = aim, stand = stand, facing = facing, people = {} }
  if d.people >= 1 then
    plan.people[1] = { name = "worker", start = { stand[1] + dir[1] * L, stand[2] + dir[2] * L } }
  end
  for i = 2, d.people do
    local side = i == 2 and 1 or -1
    plan.people[i] = { name = "passer_" .. (i - 1), start = { 2.0 + 0.4 * i, 2.8 * side }, to = { 1.9 + 0.3 * i, -2.8 * side } }
  end
  return plan
end
local model = tg.compile()

-- The step's stages (DESIGN.md) as plotted: the sensing ones once per frame set, the others
-- per step (engine/twin/twin.h).
local STAGES = { "sense", "perceive", "volumes", "distance", "control", "safety", "record", "script", "act", "view" }
local PER_STEP = { distance = true, control = true, safety = true, record = true, script = true, act = true, view = true }


-- One episode with one parameter set; returns its signals and figures. The chain runs in the
-- engine's step (cameras, perception, distances, control, physics) and its metrics are the
-- engine's (tg.metrics); this function sets the episode up and takes screenshots.
-- opts: seed (default --seed), video, trace, screens, shot = {t, file} (one screenshot at t).
local function episode(p, opts)
  local seed = opts.seed or tg.seed()
  local plan = plan_for(seed)
  local d = plan.draw
  local sim = model:new_state()
  sim:set_q(dual_arm.home, "left")
  sim:set_q(dual_arm.home, "right")
  local is_blind = blind
  if opts.blind ~= nil then is_blind = opts.blind end
  local cams, perc = {}, nil
  if not is_blind then
    cams = setup == "three" and cameras.three { noise = noise, seed = seed } or { cameras.single { noise = noise, seed = seed } }
    perc = tg.perception(sim, cams, { inflate = inflate })
  end
  if opts.video then tg.video(tg.output("coexistence.mp4"), { width = 640, height = 480 }) end

  -- The leading arm's rectangle over the table (flange orientation held), 10 s a lap, entered
  -- at the task phase (2 s to get there).
  local start = sim:link_pose(cell.left_tool)
  local entry, next_corner, to_corner = rect_point(d.phase)
  local poses, times = { start, { xyz = entry, quat = start.quat } }, { 0.0, 2.0 }
  local t, k = 2.0 + to_corner, next_corner
  while t < duration + 12 do
    poses[#poses + 1], times[#times + 1] = { xyz = CORNERS[k], quat = start.quat }, t
    t, k = t + LAP[k], k % 4 + 1
  end
  -- 5 % below the arm's joint speed limits: in dynamic mode the joint servos overshoot a
  -- command at the limit by about 1 %.
  local ctl = tg.controller(model, { velocity_scale = 0.95, damping = damping, avoidance = av.method })
  ctl:pose_task { name = "traj", link = cell.left_tool, kp = p.kp_s, w = p.w_s, ybar = p.ybar_s,
                  reference = { kind = "waypoints", poses = poses, times = times } }
  ctl:keep_parallel { name = "keep", link = cell.right_tool, other = cell.left_tool, kp = p.kp_k, w = p.w_k, ybar = p.ybar_k }
  ctl:avoidance { name = "avoid_left", robot = "left", kp = p.kp_a, d0 = p.d0_a, ybar = p.ybar_a, ds = av.ds, xi = av.xi }
  ctl:avoidance { name = "avoid_right", robot = "right", kp = p.kp_a, d0 = p.d0_a, ybar = p.ybar_a, ds = av.ds, xi = av.xi }
  -- The controller sees only the perceived volumes, refreshed at every frame set (blind: none).
  sim:attach_controller(ctl, { obstacles = perc, ssm = opts.ssm == nil and ssm or opts.ssm })
  -- Tracking outside avoidance counts after the first approach to the rectangle (3 s); the true
  -- distance to the people is sampled every 5 ms.
  local metrics = tg.metrics(sim, ctl, { track = "traj", follow = "keep", avoid = { "avoid_left", "avoid_right" },
                                         link = cell.left_tool, warmup = 3.0, human_every = 5, trace_every = log_every })

  -- The people's day: the worker walks up, turns to the table, puts the right hand into the
  -- left arm's path, holds it there, lowers it and leaves; the others walk past.
  local leave_at, reach_at, intrusion_end, reach_short = 0, 0, 0, 0
  for i, h in ipairs(plan.people) do
    local human = sim:human(h.name)
    human:place(h.start, 180)
    if i == 1 then
      if d.box == "carried" then human:carry(true) end
      human:stand(math.max(0, d.start))
      human:walk_to(plan.stand, d.speed)
      local turned = human:turn(plan.facing, 0.6)
      if plan.aim then plan.target = plan.aim(turned + d.reach_time) end
      reach_at = human:reach("right", plan.target, d.reach_time) - d.reach_time
      -- How far the hand stays from the target at full reach: the arm's length limits it.
      local hand = human:point("hand_r", reach_at + d.reach_time)
      reach_short = math.sqrt((hand[1] - plan.target[1]) ^ 2 + (hand[2] - plan.target[2]) ^ 2 + (hand[3] - plan.target[3]) ^ 2)
      human:stand(math.max(0, d.hold))
      local lowered = human:lower("right", 0.8)
      leave_at = human:leave({ plan.stand[1] + 1.6, plan.stand[2] - 2.0 }, d.speed)
      intrusion_end = lowered + 1.5  -- the hand is back and the worker on the way out
    else
      human:stand(1.0 + 1.5 * i)
      human:leave(h.to, d.passer_speed)
    end
  end
  -- The camera fault of the plan, around the reach.
  local fault = nil
  if d.fault ~= "none" and #cams > 0 then
    local from = math.max(0.0, reach_at + d.fault_start)
    local value = ({ latency = 0.05 + 0.25 * d.fault_level, nan_burst = 0.1 + 0.8 * d.fault_level,
                     noise = 2.0 + 4.0 * d.fault_level })[d.fault]
    fault = { kind = d.fault, from = from, to = from + d.fault_length, value = value }
    cams[math.min(#cams, d.fault_camera)]:fault(fault)
  end
  -- A random intrusion's run ends 1.5 s after the worker's hand is back (or at `duration`).
  local run_for = duration
  if intrusion == "random" then run_for = math.min(duration, math.max(6.0, intrusion_end)) end

  local shots, next_shot = 0, 2.0
  local shoot = opts.screens and screens > 0 and tg.out_dir()
  local run = sim:run(run_for, (shoot or opts.shot) and function(s)
    if opts.shot and s:time() >= opts.shot.t then
      tg.screenshot(s, opts.shot.file, { overlay = true })
      opts.shot = nil
    end
    if shoot and s:time() >= next_shot then
      shots = shots + 1
      tg.screenshot(s, tg.output(string.format("screens/screen_%02d.png", shots)), { overlay = true })
      next_shot = next_shot + math.max(1.0, (duration - 2.0) / screens)
      if shots >= screens then next_shot = math.huge end
    end
  end or nil)

  local f = metrics:figures(run)
  local tr = metrics:trace()
  local shots_taken = shots
  local r = { t = tr.t, ref_x = tr.ref_x, ref_y = tr.ref_y, act_x = tr.act_x, act_y = tr.act_y, d_true = tr.true_distance,
              d_perc = tr.perceived_distance, w_left = tr.weight_avoid_left, w_right = tr.weight_avoid_right,
              sp_left = tr.ssm_protective_distance_left, sep_left = tr.ssm_separation_left, scale_left = tr.ssm_scale_left,
              state_left = tr.ssm_state_left, scale_right = tr.ssm_scale_right, state_right = tr.ssm_state_right }
  if opts.trace then
    -- One m:log call for every column: each call writes its rows in time order, so a second
    -- call would start the times again below the first one's rows.
    local columns = { { "left_ref", "ref_x", "ref_y", "ref_z" }, { "left_actual", "act_x", "act_y", "act_z" },
                      { "left_error", "track_error" }, { "right_keep_error", "follow_error" },
                      { "true_distance", "true_distance" }, { "perceived_distance", "perceived_distance" },
                      { "avoid_weight_left", "weight_avoid_left" }, { "avoid_weight_right", "weight_avoid_right" },
                      { "avoiding", "avoiding" }, { "obstacles", "obstacles" } }
    if tr.ssm_scale_left then
      for _, name in ipairs { "ssm_protective_distance_left", "ssm_separation_left", "ssm_scale_left", "ssm_state_left",
                              "ssm_protective_distance_right", "ssm_separation_right", "ssm_scale_right", "ssm_state_right" } do
        columns[#columns + 1] = { name, name }
      end
    end
    metrics:log(columns)
  end
  local st = metrics:stage_trace()
  r.perc_t, r.stage = st.t, {}
  for _, name in ipairs(STAGES) do r.stage[name] = st[name] end
  -- The engine's figures under this scene's names (the left arm leads, the right one follows).
  -- How long the left arm was held (stopping or stopped) while its avoidance was on, from the
  -- trace rows: while held, its tracking and acceleration figures say nothing of the avoidance.
  local held_avoiding = 0
  if tr.ssm_state_left then
    for i, a in ipairs(tr.avoiding) do
      if a > 0 and tr.ssm_state_left[i] >= 2 then held_avoiding = held_avoiding + 1 end
    end
  end
  held_avoiding = held_avoiding * log_every * sim:dt()
  r.figures = {
    min_true_distance_m = f.min_true_distance_m, min_true_distance_link = f.min_true_distance_link,
    min_perceived_distance_m = f.min_perceived_distance_m,
    tracking_rms_left_outside_m = f.tracking_rms_outside_m, tracking_rms_right_outside_m = f.follow_rms_outside_m,
    tracking_rms_left_avoiding_m = f.tracking_rms_avoiding_m, tracking_rms_right_avoiding_m = f.follow_rms_avoiding_m,
    avoidance_time_s = f.avoidance_time_s, recurrence = f.recurrence, avoidance_off_at_s = f.avoidance_off_at_s,
    worker_left_at_s = leave_at, back_on_trajectory_at_s = f.back_on_trajectory_at_s, return_time_s = f.return_time_s,
    tracking_band_m = f.tracking_band_m, limits_ok = f.limits_ok, max_joint_speed_ratio = f.max_joint_speed_ratio,
    real_time_factor = f.real_time_factor, wall_time_s = f.wall_time_s, sim_time_s = f.sim_time_s,
    camera_frames = cams[1] and cams[1]:frame_count() or 0, perception_excess_max_m = f.perception_excess_max_m,
    perception_blind_s = f.perception_blind_s, perception_unseen_s = f.perception_unseen_s,
    perception_conservative = f.perception_conservative,
    left_acceleration_rms_avoiding = f.acceleration_rms_avoiding_mps2,
    min_true_distance_at_s = f.min_true_distance_at_s, min_true_distance_part = f.min_true_distance_part,
    first_contact_part = f.first_contact_part, box = d.box == "carried",
    contact_by_box = f.first_contact_part:find("/box$") and 1 or 0,  -- the first contact was the carried box's
    contacts = f.contacts, contacts_while_moving = f.contacts_while_moving,
    contacts_while_stopped = f.contacts_while_stopped, contact_time_s = f.contact_time_s,
    contact_speed_max_mps = f.contact_speed_max_mps, first_contact_at_s = f.first_contact_at_s,
    first_moving_contact_at_s = f.first_moving_contact_at_s,
    worker_peak_speed_mps = f.first_human_peak_speed_mps, people_peak_speed_mps = f.human_peak_speed_mps,
    worker_speed_asked_mps = d.speed, reach_at_s = reach_at, blind = is_blind,
    reach_target_x = plan.target[1], reach_target_y = plan.target[2], reach_target_z = plan.target[3],
    reach_shortfall_m = reach_short,
    safety_monitor = f.safety_monitor, time_scaled_s = f.time_scaled_s, time_stopped_s = f.time_stopped_s,
    left_held_while_avoiding_s = held_avoiding,
    protective_stops = f.protective_stops, safety_margin_min_m = f.safety_margin_min_m,
    stale_s = f.stale_s, lost_s = f.lost_s, hidden_by_filter_s = f.hidden_by_filter_s,
    filtered_near_person_points = f.filtered_near_person_points, damper_infeasible_s = f.damper_infeasible_s,
    clusters_over_max_points = f.clusters_over_max_points,
  }
  r.plan, r.fault, r.cameras, r.shots = plan, fault, #cams, shots_taken
  r.perc_timings, r.stage_timings = perc and perc:timings() or nil, sim:timings()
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
-- The safety figures of an episode, as numbers (twinguard campaign's columns).
local SAFETY_FIGURES = { "min_true_distance_m", "min_true_distance_at_s", "min_perceived_distance_m", "contacts",
                         "contacts_while_moving", "contacts_while_stopped", "contact_time_s", "contact_speed_max_mps", "contact_by_box",
                         "first_contact_at_s", "worker_peak_speed_mps", "people_peak_speed_mps", "reach_at_s",
                         "reach_target_x", "reach_target_y", "reach_target_z", "reach_shortfall_m", "time_scaled_s", "time_stopped_s",
                         "protective_stops", "safety_margin_min_m", "stale_s", "lost_s", "hidden_by_filter_s",
                         "avoidance_time_s", "tracking_rms_left_outside_m", "perception_blind_s", "perception_unseen_s", "sim_time_s",
                         "wall_time_s" }
local function tune_result(p)
  local f = episode(p, { blind = p.blind }).figures
  local raw = { tracking_rms = f.tracking_rms_left_outside_m, keep_rms = f.tracking_rms_right_outside_m,
                min_true_distance = f.min_true_distance_m }
  local fit = tg.fitness(raw, TUNE_SPEC)
  raw.recurrence, raw.avoidance_time_s = f.recurrence, f.avoidance_time_s  -- reported, not in the fitness
  local safety = {}
  for _, k in ipairs(SAFETY_FIGURES) do
    local v = f[k]
    if type(v) == "number" then safety[k] = v end
  end
  return { f = fit.f, xi = fit.xi, subtasks = fit.subtasks, criteria = raw, safety = safety }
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
-- For twinguard campaign: the settings that make a run a random intrusion, the parameter of
-- the blind twin, and a screenshot of run `seed` at time t (the ten worst runs' closest moment).
CAMPAIGN = {
  sets = { "intrusion=random" },
  blind = "blind",
  -- The scripted intrusion's parameters: a random one draws its own (INTRUSIONS).
  not_read = { "humans", "path", "human_speed", "reach_x", "reach_y", "reach_z", "reach_time", "box", "hold", "arrive",
               "jitter" },
  shoot = function(seed, t, file) episode(main_set, { seed = seed, shot = { t = t, file = file } }) end,
}
if tg.tuning() then return end

local main = episode(main_set, { video = video and tg.out_dir() ~= nil, trace = true, screens = true })
tg.video_stop()  -- the comparison episodes are not filmed
local other = compare and episode(other_set, {}) or nil
-- The blind twin: the same people and seed with nothing perceived (no avoidance, no safety layer).
local twin = blind_twin and not blind and episode(main_set, { blind = true }) or nil
local f = main.figures
local d = main.plan.draw

for k, v in pairs(f) do tg.metric(k, v) end
tg.metric("parameter_set", main_label)
tg.metric("avoidance", av.method)
for _, k in ipairs(KEYS) do tg.metric("param_" .. k, main_set[k]) end
if av.method == "damper" then
  tg.metric("param_ds", av.ds)
  tg.metric("param_xi", av.xi)
end
for _, spec in ipairs(INTRUSIONS) do
  if d[spec.name] ~= nil then tg.metric("intrusion_" .. spec.name, d[spec.name]) end
end
if other then
  for _, k in ipairs { "min_true_distance_m", "min_perceived_distance_m", "tracking_rms_left_outside_m",
                       "tracking_rms_left_avoiding_m", "avoidance_time_s", "recurrence", "return_time_s",
                       "left_acceleration_rms_avoiding", "contacts", "contacts_while_moving" } do
    tg.metric("other_" .. k, other.figures[k])
  end
  tg.metric("other_parameter_set", other_label)
end
if twin then
  for _, k in ipairs { "min_true_distance_m", "min_true_distance_link", "contacts", "contacts_while_moving",
                       "contact_time_s", "contact_speed_max_mps", "first_contact_at_s" } do
    tg.metric("blind_" .. k, twin.figures[k])
  end
end
-- Table 1 rows (perception sub-stages) and the step's stages: mean, std, worst.
local rows = {}
if main.perc_timings then
  for _, name in ipairs { "background", "self_filter", "cloud", "clustering", "volumes", "total" } do
    local st = main.perc_timings[name]
    tg.metric("perception_" .. name .. "_ms", { st.mean_ms, st.std_ms, st.max_ms })
    rows[#rows + 1] = { "perception: " .. name, st }
  end
end
for _, name in ipairs(STAGES) do
  local st = main.stage_timings[name]
  if st then
    tg.metric("stage_" .. name .. "_ms", { st.mean_ms, st.std_ms, st.max_ms })
    rows[#rows + 1] = { "step stage: " .. name, st }
  end
end

-- Acceptance: no contact while the robot moves, and the limits kept.
local verdict = f.contacts_while_moving == 0 and f.limits_ok
local function cm(x) return x < math.huge and string.format("%.1f cm", 100 * x) or "nobody near" end
-- The nearest perceived obstacle: nothing perceived is said in words.
local function perceived_cm(x) return x < math.huge and string.format("%.1f cm", 100 * x) or "nothing perceived" end
-- An RMS over no samples (no avoidance phase) is NaN: said in words instead.
local function mm(x) return x == x and string.format("%.1f mm", 1000 * x) or "none" end
local function contact_words(g)
  if g.contacts == 0 then return "no contact" end
  return string.format("%d contact(s), %d while the robot moved (link point at the contact up to %.2f m/s, pushes included)",
                       g.contacts, g.contacts_while_moving, g.contact_speed_max_mps)
end
local avoiding = f.recurrence == 0 and "never avoiding" or
                   string.format("%s while avoiding (%.1f s, %d activations); %s", mm(f.tracking_rms_left_avoiding_m),
                                 f.avoidance_time_s, f.recurrence,
                                 f.return_time_s == f.return_time_s and
                                   string.format("back on the trajectory %.1f s after the avoidance ended", f.return_time_s)
                                   or "not back on the trajectory by the end (still avoiding, or still outside its band)")
local perception_note = ""
if blind then
  perception_note = "; BLIND RUN (nothing perceived by design)"
elseif not f.perception_conservative then
  perception_note = string.format("; PERCEPTION NOT CONSERVATIVE (%s; %.1f s with nothing perceived while a person was within 1 m; " ..
                                  "%.1f s blind to a person within 0.5 m)",
                                  f.perception_excess_max_m == f.perception_excess_max_m and
                                    string.format("perceived up to %.0f cm farther than true", 100 * f.perception_excess_max_m) or
                                    "never perceived while a person was within 1 m",
                                  f.perception_unseen_s, f.perception_blind_s)
end
print(string.format("coexistence (%s): nearest true distance %s%s, %s; nearest perceived %s; " ..
                    "left tracking RMS %s outside avoidance, %s; limits %s; %.2fx real time%s%s",
                    main_label, cm(f.min_true_distance_m), f.min_true_distance_link ~= "" and " (" .. f.min_true_distance_link .. ")" or "",
                    contact_words(f), perceived_cm(f.min_perceived_distance_m), mm(f.tracking_rms_left_outside_m), avoiding,
                    f.limits_ok and "kept" or "EXCEEDED", f.real_time_factor, perception_note,
                    twin and string.format("; blind twin: nearest %s, %s", cm(twin.figures.min_true_distance_m), contact_words(twin.figures)) or ""))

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
if main.scale_left then
  tg.plot { file = tg.output("plots/safety.png"), title = "Speed and separation monitoring (left arm)", xlabel = "time (s)",
            ylabel = "distance (m)", ylabel_right = "scale / state",
            series = { series("protective separation S_p", main.t, main.sp_left), series("perceived separation", main.t, main.sep_left),
                       series("true distance", main.t, main.d_true),
                       series("speed scale", main.t, main.scale_left, { right = true }),
                       series("state (0 free, 1 scaled, 2 stopping, 3 stopped)", main.t, main.state_left, { right = true }) } }
end
local timing_series = {}
for _, name in ipairs(STAGES) do
  timing_series[#timing_series + 1] = series(name .. (PER_STEP[name] and " (per step)" or " (per frame set)"), main.perc_t,
                                             main.stage[name], { right = PER_STEP[name] or false })
end
-- Timed at each frame set: a blind run has none (its step stages are in the report's table).
local timings_plot = #main.perc_t > 0
if timings_plot then
  tg.plot { file = tg.output("plots/timings.png"), title = "Time of each stage of the step", xlabel = "time (s)",
            ylabel = "ms per frame set", ylabel_right = "ms per step", series = timing_series }
end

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
-- The worker's plan, and whether the run lasted until they set off.
local walked = d.people > 0 and d.start < f.sim_time_s
w("Scene `scenes/coexistence.lua`, seed %d, %s mode, %s camera set-up%s, %d person(s)%s",
  tg.seed(), mode, blind and "no cameras (blind run)" or (setup == "three" and "three 320 x 240" or "one 640 x 480"),
  (noise and not blind) and " with sensor noise" or "", d.people,
  d.people == 0 and ": nobody in the cell." or string.format(", %s intrusion: the worker from the %s,", intrusion, d.approach))
if d.people > 0 then
  w("walking at %.2f m/s asked (%s), reaching to (%.2f, %.2f, %.2f) m in %.1f s%s%s.",
    d.speed, walked and string.format("%.2f m/s measured peak", f.worker_peak_speed_mps) or
      string.format("not walked: the run ended at %.1f s, before the worker's start at %.1f s", f.sim_time_s, d.start),
    main.plan.target[1], main.plan.target[2], main.plan.target[3], d.reach_time,
    f.reach_shortfall_m > 0.01 and string.format(" (the hand stopped %.1f cm short of it: the arm's length)", 100 * f.reach_shortfall_m) or "",
    d.box == "carried" and string.format(" with a %.2f x %.2f x %.2f m box held in that hand (it reaches %.2f m beyond the hand)",
                                         BOX_SIZE[1], BOX_SIZE[2], BOX_SIZE[3], BOX_SIZE[1] - 0.05) or "")
end
-- The parameters the avoidance method reads: the field kp_a, d0_a and ybar_a (Eq. 2-4); the
-- dampers d0_a (where a damper starts), ds and xi, and not kp_a or ybar_a.
local avoid_words
if av.method == "damper" then
  avoid_words = string.format("avoidance by velocity dampers, hard constraints of a QP (docs/controller.md): d0_a %.3f, " ..
                              "ds %.3f, xi %.3f", main_set.d0_a, av.ds, av.xi)
else
  avoid_words = string.format("avoidance by the paper's potential field (Eq. 2-4): kp_a %.3f, d0_a %.3f, ybar_a %.3f",
                              main_set.kp_a, main_set.d0_a, main_set.ybar_a)
end
w("Parameter set: %s (kp_s %.3f, w_s %.3f, ybar_s %.3f, kp_k %.3f, w_k %.3f, ybar_k %.3f; %s).",
  main_label, main_set.kp_s, main_set.w_s, main_set.ybar_s, main_set.kp_k, main_set.w_k, main_set.ybar_k, avoid_words)
para()
md:heading(2, "What happened")
if d.people == 0 then
  w("Nobody came: the arms ran their trajectory alone.")
elseif not walked then
  w("The run ended at %.1f s, before the worker was to set off (%.1f s): the arms ran their trajectory alone.", f.sim_time_s,
    d.start)
else
  if f.worker_left_at_s <= f.sim_time_s then
    w("The worker set off at %.1f s, reached into the left arm's path at %.1f s, held the hand there for %.1f s and was gone at %.1f s.",
      d.start, f.reach_at_s, math.max(0, d.hold), f.worker_left_at_s)
  else
    w("The worker set off at %.1f s and was still in the cell when the run ended at %.1f s (leaving was planned for %.1f s).",
      d.start, f.sim_time_s, f.worker_left_at_s)
  end
  w("The worker's measured peak walking speed was %.2f m/s (%.2f m/s asked).", f.worker_peak_speed_mps, d.speed)
end
if f.min_true_distance_m < math.huge then
  w("The nearest any link came to a person was **%.1f cm** (true geometry, %s to %s, at %.1f s); the controller, which sees only the",
    100 * f.min_true_distance_m, f.min_true_distance_link ~= "" and f.min_true_distance_link or "no link",
    f.min_true_distance_part ~= "" and f.min_true_distance_part or "nobody", f.min_true_distance_at_s)
else
  w("No person was in the cell during the run, so there is no nearest distance to a person; the controller, which sees only the")
end
if f.min_perceived_distance_m < math.huge then
  w("perceived volumes, saw at least **%.1f cm**.", 100 * f.min_perceived_distance_m)
else
  w("perceived volumes, had **nothing perceived** near any link%s.", blind and " (a blind run: no cameras)" or "")
end
if f.contacts == 0 then
  w("No link touched a person.")
else
  w("**A link touched a person**: %d contact(s), %d of them while the robot moved (a failure under ISO/TS 15066: the link",
    f.contacts, f.contacts_while_moving)
  w("point at the contact faster than 0.01 m/s as the contact began, or driven faster by the command), %d with the robot",
    f.contacts_while_stopped)
  w("stopped; %.2f s in contact in all. The link point moved at up to %.2f m/s in contact (a person can push a stopped",
    f.contact_time_s, f.contact_speed_max_mps)
  w("arm in dynamic mode).")
end
if twin then
  local b = twin.figures
  w("The blind twin (the same people and seed, nothing perceived: no avoidance and no safety layer) came to %s,",
    cm(b.min_true_distance_m))
  w("%s. The difference is what perception, avoidance and the safety layer did.", contact_words(b))
end
if blind then
  w("Nothing was perceived in this run by design (blind): the perception figures do not apply.")
elseif f.perception_unseen_s > 0 and f.perception_excess_max_m ~= f.perception_excess_max_m then
  w("**Perception was not conservative**: for %.1f s a person was within 1 m of a link with nothing perceived at all,",
    f.perception_unseen_s)
  w("and nothing was ever perceived while someone was that near (a person the cameras did not see).")
elseif f.perception_excess_max_m == f.perception_excess_max_m then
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
    w("**Perception was not conservative**: while someone was within 1 m and something was perceived, the perceived")
    w("distance exceeded the true one by up to %.0f cm; for %.1f s a person within 0.5 m of a link had nothing perceived",
      100 * f.perception_excess_max_m, f.perception_blind_s)
    w("within 0.3 m of that, and for %.1f s a person within 1 m had nothing perceived at all (a person, or part of one,",
      f.perception_unseen_s)
    w("that the cameras did not see: occlusion).")
  end
end
if not blind then
  w("(Perceived against true distance at every sample of the true distance: every 5 steps, and at each trace row.)")
end
if f.recurrence == 0 then
  w("The avoidance tasks never switched on. The left flange tracked its rectangle with an RMS error of %s;",
    mm(f.tracking_rms_left_outside_m))
  w("the right arm kept parallel with %s.", mm(f.tracking_rms_right_outside_m))
else
  w("The avoidance tasks were active for %.1f s in %d activation(s) (recurrence); the left flange's RMS acceleration",
    f.avoidance_time_s, f.recurrence)
  w("while avoiding was %.3f m/s² (the smoothness of the reaction)%s.", f.left_acceleration_rms_avoiding,
    f.left_held_while_avoiding_s > 0 and
      string.format("; the left arm was held by the safety layer (stopping or stopped) for %.1f of those %.1f s, and while held its"
                    .. " tracking and acceleration figures say nothing of the avoidance", f.left_held_while_avoiding_s, f.avoidance_time_s) or "")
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
if av.method == "damper" then
  w("The velocity dampers could not all be met (the QP needed its slack: a person too near on every side) for %.3f s%s.",
    f.damper_infeasible_s, f.safety_monitor and "; with the monitor on, each such cycle is a protective stop of the arm concerned" or "")
end
if f.safety_monitor then
  w("Speed and separation monitoring (ISO/TS 15066) scaled an arm down for %.1f s and held it in a protective stop for",
    f.time_scaled_s)
  w("%.1f s (%d stop(s)): that is its cost in productivity.", f.time_stopped_s, f.protective_stops)
  if f.safety_margin_min_m < math.huge then
    w("While an arm moved, the perceived separation was %s S_p by %.1f cm at the least%s.",
      f.safety_margin_min_m >= 0 and "above" or "**below**", 100 * math.abs(f.safety_margin_min_m),
      f.safety_margin_min_m >= 0 and "" or " (during a protective stop's deceleration, which S_p's stopping term allows for)")
  end
else
  w("Speed and separation monitoring was off: nothing scaled or stopped the arms.")
end
if not blind then
  w("The perception watchdog judged the data stale for %.2f s (lost for %.2f s)%s; a tracked person was hidden by the",
    f.stale_s, f.lost_s, main.fault and string.format(", with a %s fault on camera %d from %.1f s to %.1f s", main.fault.kind,
                                                  math.min(main.cameras, d.fault_camera), main.fault.from, main.fault.to) or "")
  w("robot self-filter (coasted) for %.2f s, and the filter removed %d points beside a tracked person.", f.hidden_by_filter_s,
    math.tointeger(f.filtered_near_person_points) or 0)
  if (f.clusters_over_max_points or 0) > 0 then
    w("**%d perceived clusters were left out for exceeding max_points**: objects the volumes, and so the avoidance, did not see.",
      math.tointeger(f.clusters_over_max_points))
  end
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
local not_modelled = {
  ssm and "Speed and separation monitoring follows ISO/TS 15066 5.5.4 with the documented defaults (docs/safety.md): " ..
    "the deceleration limits are assumed (KUKA does not publish them), the robot's speed is that of its point nearest " ..
    "the perceived person, and S_p uses the perceived separation, so it is only as good as perception." or
    "Speed and separation monitoring (ISO/TS 15066) was switched off (--set ssm=false): the figures above are the " ..
    "avoidance controller's alone, not a safety rating.",
  "Power and force limiting (ISO/TS 15066 5.5.5): contact forces and pressures on the body are not computed; a contact " ..
    "is counted, with the link's speed at it.",
  "People are kinematic capsules that follow a script: they do not react to the robot, and contact forces on them " ..
    "are not computed.",
  "Sensors: the depth noise is a Kinect-class model (axial noise, disparity steps, shadows at edges); interference " ..
    "between the cameras, multipath, motion blur and exposure are not modelled.",
  "Latency: a frame set is perceived in the step it is rendered and its volumes reach the controller at once, so " ..
    "the obstacles are at most one frame (33 ms) old" ..
    ((main.fault and (main.fault.kind == "latency" or main.fault.kind == "frozen" or main.fault.kind == "dropout")) and
       string.format(" outside the %s fault on camera %d (%.1f s to %.1f s), during which that camera's view was older",
                     main.fault.kind, math.min(main.cameras, d.fault_camera), main.fault.from, main.fault.to) or "") ..
    "; a real sensor PC's processing time is not added.",
  "The arms are velocity-servoed Bullet multibodies: the KUKA controller's dynamics, its own safety functions and " ..
    "the FRI link's latency are not modelled.",
}
if av.method == "damper" then
  not_modelled[#not_modelled + 1] =
    "The velocity damper constraint takes the obstacle as still (docs/controller.md): it bounds the rate at which the " ..
    "arm's own motion closes the distance, n^T J_p qd >= -xi (d - ds) / (d0 - ds), and not the person's motion, so a " ..
    "person walking towards the arm closes the distance faster than xi at d0 and can come nearer than ds; only a " ..
    "person standing still is kept at ds."
end
md:bullets(not_modelled)
md:heading(2, "Files")
local files = {}
for _, file in ipairs(fig) do files[#files + 1] = string.format("![%s](%s)", file, file) end
files[#files + 1] = "![distances](plots/distances.png)"
if main.scale_left then files[#files + 1] = "![safety](plots/safety.png)" end
if timings_plot then files[#files + 1] = "![timings](plots/timings.png)" end
if main.shots > 0 then
  files[#files + 1] = string.format("screens/screen_01.png ... screen_%02d.png: the cell from 2.0 s, every %.1f s", main.shots,
                                    math.max(1.0, (duration - 2.0) / screens))
elseif screens > 0 then
  files[#files + 1] = "no screenshots: the first is taken at 2.0 s, after this run's end"
end
if video then files[#files + 1] = "coexistence.mp4: the whole run in real time" end
files[#files + 1] = string.format("metrics.json (every figure above), trace.csv (per %d steps), params.json", log_every)
md:bullets(files)
md:write(tg.output("report.md"))
print("coexistence: report in " .. tg.output("report.md") .. (verdict and "" or " (acceptance NOT met)"))
