-- The paper's section 4.2.2 (Table 1): a human in the workspace, perceived by the single
-- 640 x 480 camera or the three 320 x 240 cameras, at 30 Hz with the noise model; per frame set
-- the time of each stage of the chain. With --out it writes table1.md and table1.json (mean and
-- standard deviation in ms, the paper's rows) and the perceived-against-true distance error.
--   twinguard run scenes/human_perf.lua --set setup=three --out out/table1-three
--   twinguard run scenes/human_perf.lua --set setup=single --out out/table1-single
local dual_arm = require("dual_arm")
local motion = require("joint_motion")
local cameras = require("cameras")

local setup = tg.param("setup", { default = "three", choices = { "three", "single" }, doc = "camera set-up" })
local duration = tg.param("duration", { default = 8.0, min = 1, max = 120, doc = "simulated time (s)" })
local voxel = tg.param("voxel", { default = 0.02, min = 0, max = 0.2, doc = "cloud downsampling (m, 0 = off)" })
local tolerance = tg.param("tolerance", { default = 0.15, min = 0.01, max = 1, doc = "clustering tolerance (m)" })

dual_arm.build { mode = "kinematic" }
tg.add_human { name = "worker", xyz = { 2.4, -1.3, 0 }, heading_deg = 150 }
local model = tg.compile()
local sim = model:new_state()
sim:set_q(dual_arm.home, "left")
sim:set_q(dual_arm.home, "right")
local cams = setup == "three" and cameras.three { seed = tg.seed() } or { cameras.single { seed = tg.seed() } }
local perc = tg.perception(sim, cams, { voxel = voxel, tolerance = tolerance })

local w = sim:human("worker")
w:walk_to({ 1.55, -0.45 }, 1.6)
w:turn(180, 0.5)
w:reach("right", { 1.05, -0.25, 0.95 }, 1.0)
w:stand(1.5)
w:lower("right", 0.8)
w:walk_to({ 1.8, 0.4 }, 1.0)
local left = motion.follower(sim, "left", { { 0.60, 0.90, 0.00, -1.00, 0.00, 1.20, 0.00 }, dual_arm.home }, { kp = 3, vmax = 0.3 })
local right = motion.follower(sim, "right", { { -0.60, 0.90, 0.00, -1.00, 0.00, 1.20, 0.00 }, dual_arm.home }, { kp = 3, vmax = 0.3 })

-- Distance computation (robot links against the perceived volumes), timed here per frame set;
-- per frame set too, the chain's own measured total (its timings' running sum, differenced), so
-- that the totals' spread is measured, not summed from the stages' as if they were independent.
local dist_ms, pre_ms, all_ms, errors, seen_frames, missed_frames, last = {}, {}, {}, {}, 0, 0, 0
local missed_near, sum_total, sum_volumes = math.huge, 0, 0
sim:run(duration, function(s)
  left.update()
  right.update()
  local n = perc:stats().updates
  if n > last then
    last = n
    local obs = perc:obstacles()
    local t0 = tg.wall_time()
    local rows = s:obstacle_distances(obs)
    local d_ms = (tg.wall_time() - t0) * 1000
    dist_ms[#dist_ms + 1] = d_ms
    local tm = perc:timings()
    local total, volumes = tm.total.mean_ms * tm.total.count, tm.volumes.mean_ms * tm.volumes.count
    pre_ms[#pre_ms + 1] = (total - sum_total) - (volumes - sum_volumes)
    all_ms[#all_ms + 1] = (total - sum_total) + d_ms
    sum_total, sum_volumes = total, volumes
    local d_seen = math.huge
    for _, r in ipairs(rows) do if r.obstacle and r.distance < d_seen then d_seen = r.distance end end
    local d_true = s:human_distance().distance
    if d_seen < math.huge and d_true < math.huge then
      errors[#errors + 1] = d_seen - d_true
      seen_frames = seen_frames + 1
      s:log("true_distance", d_true)
      s:log("perceived_distance", d_seen)
    elseif d_true < math.huge then
      -- The human there and nothing perceived: not an error that can be measured, but a miss.
      missed_frames = missed_frames + 1
      missed_near = math.min(missed_near, d_true)
    end
  end
end)

local function stats(xs)
  local n, m, v = #xs, 0, 0
  for _, x in ipairs(xs) do m = m + x end
  m = n > 0 and m / n or 0
  for _, x in ipairs(xs) do v = v + (x - m) ^ 2 end
  return m, n > 1 and math.sqrt(v / (n - 1)) or 0, n
end
local t = perc:timings()
local dm, ds = stats(dist_ms)
-- Measured per frame set: the chain's total less its volume stage (the four preprocessing stages
-- and what lies between them), and the chain's total plus the distance computation.
local pre_m, pre_s = stats(pre_ms)
local all_m, all_s = stats(all_ms)
local rows = {
  { "Background subtraction", t.background.mean_ms, t.background.std_ms },
  { "Self filtering", t.self_filter.mean_ms, t.self_filter.std_ms },
  { "Point cloud conversion", t.cloud.mean_ms, t.cloud.std_ms },
  { "Clustering", t.clustering.mean_ms, t.clustering.std_ms },
  { "Total preprocessing", pre_m, pre_s },
  { "PC to volume conversion", t.volumes.mean_ms, t.volumes.std_ms },
  { "Distance computation", dm, ds },
  { "Total", all_m, all_s },
}
-- With no frame set in which the human was perceived there is no error to measure: NaN (null
-- in table1.json, said in words in table1.md), not a mean of 0 or a largest error of -inf.
local em, es = stats(errors)
local worst_over, worst_under = -math.huge, -math.huge
for _, e in ipairs(errors) do worst_over = math.max(worst_over, e); worst_under = math.max(worst_under, -e) end
if #errors == 0 then em, es, worst_over, worst_under = 0 / 0, 0 / 0, 0 / 0, 0 / 0 end

local label = setup == "three" and "three 320 x 240 cameras" or "one 640 x 480 camera"
local md = tg.markdown()
md:heading(1, "Table 1: perception timings (" .. label .. ")")
md:paragraph(string.format("%d frame sets at 30 Hz, %.1f s simulated; mean ± standard deviation in ms.", t.total.count, sim:time()))
local cells = {}
for _, r in ipairs(rows) do cells[#cells + 1] = { r[1], string.format("%.3f ± %.3f", r[2], r[3]) } end
md:table({ "stage", "time (ms)" }, cells)
md:paragraph(string.format("The totals are measured per frame set (the chain's own total, less its volume stage for the " ..
                           "preprocessing), so they include the work between the stages."))
md:paragraph((seen_frames > 0 and
              string.format("Perceived minus true human-robot distance over the %d frame sets in which the human was " ..
                            "perceived: mean %.3f m, std %.3f m, largest over-estimate %.3f m, largest under-estimate %.3f m " ..
                            "(negative = conservative).", seen_frames, em, es, worst_over, worst_under) or
              "The human was perceived in no frame set: there is no distance error to measure.") ..
             (missed_frames > 0 and string.format(" **In %d%s frame sets the human was there (%.2f m from a link at the " ..
                                                  "nearest) and nothing was perceived**: those are misses, not in the error figures.",
                                                  missed_frames, seen_frames > 0 and " more" or "", missed_near) or
                                    " In no frame set with the human there was nothing perceived."))
io.write(md:text())
if tg.out_dir() then
  md:write(tg.output("table1.md"))
  local doc_rows = {}
  for i, r in ipairs(rows) do doc_rows[i] = { stage = r[1], mean_ms = r[2], std_ms = r[3] } end
  -- serialize.json writes a non-finite number as null (JSON has no NaN or infinity).
  local doc = { setup = setup, frame_sets = math.tointeger(t.total.count) or t.total.count, rows = doc_rows,
                distance_error_m = { mean = em, std = es, max_over = worst_over, max_under = worst_under,
                                     frames = seen_frames, missed_frames = missed_frames } }
  tg.write_file(tg.output("table1.json"), require("serialize").json(doc) .. "\n")
end
for _, r in ipairs(rows) do tg.metric(r[1]:lower():gsub(" ", "_") .. "_ms", r[2]) end
tg.metric("distance_error_mean_m", em)
tg.metric("missed_frame_sets", missed_frames)
tg.metric("distance_error_max_over_m", worst_over)
