-- Paper section 4.4 (Fig. 12): a step input to the right arm's flange (Step Response), the left
-- flange keeping its pose relative to the right one (Keep Parallel), and the left arm avoiding
-- a vertical pole in its path (Avoid Collisions). The pole is a known obstacle. The 9
-- parameters of Eq. 11 are scene parameters, so `--set` and the GA (twinguard optimize) can
-- change them; the fitness follows Eq. 9-13.
local dual_arm = require("dual_arm")

-- Eq. 11, the paper's manual set as defaults (Table 2); `--set params_file=best.json` starts
-- from a file's "parameters" (twinguard optimize's best.json, the dashboard's export), and a
-- single `--set kp_a=...` still overrides it. `live`: the controller task parameter each one
-- sets, which twinguard serve changes in a running episode.
local params_file = tg.param("params_file", { default = "", doc = "JSON with a 'parameters' table (best.json, the dashboard's params.json)" })
local av_options = require("avoidance_options")
local eq11 = require("eq11")
-- The controller task parameter each one sets live.
local LIVE = { kp_s = "step.kp", w_s = "step.w", ybar_s = "step.ybar", kp_k = "keep.kp", w_k = "keep.w",
               ybar_k = "keep.ybar", kp_a = "avoid.kp", d0_a = "avoid.d0", ybar_a = "avoid.ybar" }
local base = eq11.manual()
-- The file may give any of the nine and the dampers' ds and xi (a best.json of --set avoidance=damper).
local from_file = {}
if params_file ~= "" then
  from_file = require("params_file").read(params_file, eq11.file_ranges(av_options.RANGES))
  for _, k in ipairs(eq11.NAMES) do
    if from_file[k] ~= nil then base[k] = from_file[k] end
  end
end
local P = {}
for _, k in ipairs(eq11.NAMES) do
  P[k] = tg.param(k, { default = base[k], min = eq11.RANGES[k][1], max = eq11.RANGES[k][2], tune = true, live = { LIVE[k] },
                       doc = eq11.DOCS[k] })
end
local mode = tg.param("mode", { default = "kinematic", choices = { "dynamic", "kinematic" } })
local damping = tg.param("damping", { default = "smallest", choices = { "smallest", "each" },
  doc = "Eq. 7 damping: one delta from the smallest singular value (the paper), or each singular value below eps on its own" })
local av = av_options.declare { tune = true, defaults = from_file }
local duration = tg.param("duration", { default = 6.0, min = 1, max = 60, doc = "episode length (s)" })
local t_step = tg.param("t_step", { default = 0.5, min = 0, max = 10, doc = "time of the step (s)" })
local step = tg.param("step", { default = 0.2, min = 0.01, max = 0.4, doc = "step of the right flange along +x (m)" })
local regularize = tg.param("regularize", { default = true, doc = "use the xi term of Eq. 10" })
local every = tg.param("record_every", { default = 10, min = 1, max = 1000, doc = "recording interval (steps)" })

local cell = dual_arm.build { mode = mode, robot = dual_arm.robot_param() }
-- The pole stands on the table in the left flange's way as it follows the step.
local pole_xyz = { 0.92, 0.32, 1.05 }
tg.add_prop { name = "pole", shape = "cylinder", radius = 0.025, length = 0.7, xyz = pole_xyz,
              color = { 0.3, 0.3, 0.8 } }
local model = tg.compile()

-- Eq. 9 maps; Eq. 13 subtasks and weights (alpha 0.2, 0.3, 0.5).
local spec = {
  regularize = regularize,
  criteria = {
    { name = "steady_state_error", centre = 0.005, slope = 0.002 },   -- m
    { name = "overshoot_pct", centre = 10.0, slope = 3.0 },          -- %
    { name = "settling_time", centre = 2.0, slope = 0.5 },           -- s (2 % band, at least 2 mm)
    { name = "keep_rms", centre = 0.06, slope = 0.02 },              -- m
    { name = "min_distance", centre = 0.05, slope = 0.015, higher = true },  -- m
  },
  subtasks = {
    { name = "step", weight = 0.2, criteria = { "steady_state_error", "overshoot_pct", "settling_time" } },
    { name = "keep", weight = 0.3, criteria = { "keep_rms" } },
    { name = "avoid", weight = 0.5, criteria = { "min_distance" } },
  },
}

local function episode(p)
  local sim = model:new_state()
  sim:set_q(dual_arm.home, "left")
  sim:set_q(dual_arm.home, "right")
  local start = sim:link_pose(cell.right_tool)
  local after = { pos = { start.pos[1] + step, start.pos[2], start.pos[3] }, quat = start.quat }
  local ctl = tg.controller(model, { damping = damping, avoidance = av.method })
  ctl:pose_task { name = "step", link = cell.right_tool, kp = p.kp_s, w = p.w_s, ybar = p.ybar_s,
                  reference = { kind = "step", before = start, after = after, t = t_step } }
  ctl:keep_parallel { name = "keep", link = cell.left_tool, other = cell.right_tool, kp = p.kp_k, w = p.w_k, ybar = p.ybar_k }
  ctl:avoidance { name = "avoid", robot = "left", kp = p.kp_a, d0 = p.d0_a, ybar = p.ybar_a, ds = p.ds, xi = p.xi }
  -- Every step is recorded: the criteria must not depend on how a run is traced.
  local rec = ctl:run(sim, duration, { obstacles = { sim:prop("pole"):volume() }, record = { cell.right_tool, cell.left_tool } })
  local sr = tg.step_response(rec.t, rec.links[cell.right_tool].x,
                              { start = start.pos[1], target = after.pos[1], t_step = t_step, band = 0.02, band_min = 0.002 })
  local raw = {
    steady_state_error = sr.steady_state_error,
    overshoot_pct = sr.overshoot_pct,
    settling_time = sr.settling_time,
    keep_rms = tg.rms(rec.tasks.keep.error),
    min_distance = rec.tasks.avoid.min_distance,
    recurrence = rec.tasks.avoid.activations,  -- reported, not part of the fitness
  }
  local fit = tg.fitness(raw, spec)
  local result = { f = fit.f, xi = fit.xi, subtasks = fit.subtasks, criteria = raw }
  rec.settled = sr.settled  -- settling_time is then the time from the step to the run's end
  return result, rec
end

-- The paper's sets (Table 2), which `twinguard optimize` evaluates beside its own best.
REFERENCE_SETS = {
  { name = "manual (paper)", params = eq11.manual() },
  { name = "optimized (paper)", params = { kp_s = 2.651, w_s = 1.000, ybar_s = 0.361, kp_k = 1.578, w_k = 0.919,
                                           ybar_k = 0.371, kp_a = 0.001, d0_a = 0.654, ybar_a = 0.768 } },
}

tg.episode(function(p) return (episode(p)) end, function(p)
  local _, rec = episode(p)
  return { { name = "right x", x = rec.t, y = rec.links[cell.right_tool].x }, { name = "left x", x = rec.t, y = rec.links[cell.left_tool].x } }
end)

if not tg.tuning() then
  -- A plain run: one episode with the given parameters, its figures and a trace.
  local r, rec = episode(tg.params())
  for k, v in pairs(r.criteria) do tg.metric(k, v) end
  tg.metric("f", r.f)
  tg.metric("xi", r.xi)
  tg.metric("f_step", r.subtasks.step)
  tg.metric("f_keep", r.subtasks.keep)
  tg.metric("f_avoid", r.subtasks.avoid)
  for i = 1, #rec.t, every do
    local t = rec.t[i]
    tg.log(t, "right_x", rec.links[cell.right_tool].x[i])
    tg.log(t, "left_x", rec.links[cell.left_tool].x[i])
    tg.log(t, "left_y", rec.links[cell.left_tool].y[i])
    tg.log(t, "keep_error", rec.tasks.keep.error[i])
    tg.log(t, "avoid_weight", rec.tasks.avoid.weight[i])
    tg.log(t, "pole_distance", rec.tasks.avoid.distance[i])
  end
  -- A response still outside its band at the run's end has not settled: its settling_time (the
  -- time left after the step, what the fitness takes) is no settling time, and is not called one.
  local settling = rec.settled and string.format("settling %.2f s", r.criteria.settling_time) or
                   string.format("not settled by the run's end (%.3f s after the step)", r.criteria.settling_time)
  tg.metric("settled", rec.settled)
  print(string.format("step_pole: f = %.4f (step %.3f, keep %.3f, avoid %.3f, xi %.3f); overshoot %.1f %%, " ..
                      "%s, keep RMS %.1f mm, min distance %.1f mm",
                      r.f, r.subtasks.step, r.subtasks.keep, r.subtasks.avoid, r.xi, r.criteria.overshoot_pct,
                      settling, 1000 * r.criteria.keep_rms, 1000 * r.criteria.min_distance))
  local png = tg.output("plots/step_response.png")
  if png then
    tg.plot { file = png, title = "Step response and the left flange near the pole", xlabel = "time (s)",
              ylabel = "x (m)", ylabel_right = "distance to the pole (m)",
              series = { { name = "right flange x", x = rec.t, y = rec.links[cell.right_tool].x },
                         { name = "left flange x", x = rec.t, y = rec.links[cell.left_tool].x },
                         { name = "left arm - pole distance", x = rec.t, y = rec.tasks.avoid.distance, right = true } } }
  end
end
