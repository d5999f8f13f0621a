-- Safety campaigns (twinguard campaign): N seeded random intrusions of a scene, each run with
-- the scene's safety chain and again as its blind twin (the same seed, nothing perceived), in
-- parallel through tg.evaluate. The scene declares the distributions of its intrusions,
--
--   INTRUSIONS = { { name = "speed", uniform = { 0.5, 2.0 }, unit = "m/s", doc = "..." },
--                  { name = "people", integer = { 1, 3 } },
--                  { name = "approach", choices = { "front", "left" }, weights = { 2, 1 } }, ... }
--
-- draws one intrusion per seed with campaign.draw(INTRUSIONS, seed) (so that `twinguard run
-- SCENE --seed N` repeats run N), and registers an episode (tg.episode) whose result carries the
-- figures in `criteria` (min_true_distance_m, contacts_while_moving, ...), and a global CAMPAIGN
-- table: { sets = {"intrusion=random"}, blind = "blind", not_read = {names}, shoot = function(seed, t, file) }
-- (not_read: parameters a campaign run ignores, e.g. the scripted intrusion's; a --set of one of
-- them, of a name in sets or of blind is an error).
local ser = require("serialize")
local M = {}

-- A seeded stream of numbers in [0, 1): SplitMix64-like mixing on Lua integers, the same on
-- every platform and independent of math.random.
function M.generator(seed)
  local state = math.tointeger(seed) or math.floor(seed)
  return function()
    state = state + 0x9e3779b97f4a7c15
    local z = state
    z = (z ~ (z >> 30)) * 0xbf58476d1ce4e5b9
    z = (z ~ (z >> 27)) * 0x94d049bb133111eb
    z = z ~ (z >> 31)
    return (z >> 11) / 9007199254740992.0  -- 53 bits
  end
end

local function check_space(space)
  if type(space) ~= "table" or #space == 0 then
    error("campaign: the scene's INTRUSIONS must be a list of distributions {name = ..., uniform|integer|choices = ...}", 0)
  end
  for i, d in ipairs(space) do
    local where = string.format("campaign: INTRUSIONS[%d]%s", i, type(d) == "table" and d.name and (" (" .. tostring(d.name) .. ")") or "")
    if type(d) ~= "table" or type(d.name) ~= "string" then error(where .. ": needs a name", 0) end
    local kinds = (d.uniform and 1 or 0) + (d.integer and 1 or 0) + (d.choices and 1 or 0)
    if kinds ~= 1 then error(where .. ": needs exactly one of uniform = {lo, hi}, integer = {lo, hi}, choices = {...}", 0) end
    local r = d.uniform or d.integer
    if r and not (type(r[1]) == "number" and type(r[2]) == "number" and r[1] <= r[2]) then
      error(where .. ": the range must be {lo, hi} with lo <= hi", 0)
    end
    if d.integer and not (math.tointeger(r[1]) and math.tointeger(r[2])) then error(where .. ": integer bounds must be whole numbers", 0) end
    if d.choices then
      if #d.choices == 0 then error(where .. ": choices is empty", 0) end
      if d.weights then
        if #d.weights ~= #d.choices then error(where .. ": weights must have one entry per choice", 0) end
        local sum = 0
        for _, w in ipairs(d.weights) do
          if not (type(w) == "number" and w >= 0) then error(where .. ": weights must be numbers >= 0", 0) end
          sum = sum + w
        end
        if sum <= 0 then error(where .. ": weights sum to 0", 0) end
      end
    end
  end
end
M.check_space = check_space

-- One intrusion: {name = value} for every distribution, from `seed` alone. Each distribution
-- takes the same one number of the stream, whatever the others draw.
function M.draw(space, seed)
  check_space(space)
  local g = M.generator(seed)
  local out = {}
  for _, d in ipairs(space) do
    local u = g()
    if d.uniform then
      out[d.name] = d.uniform[1] + u * (d.uniform[2] - d.uniform[1])
    elseif d.integer then
      out[d.name] = math.min(d.integer[2], d.integer[1] + math.floor(u * (d.integer[2] - d.integer[1] + 1)))
    else
      local w = d.weights or {}
      local sum = 0
      for k = 1, #d.choices do sum = sum + (w[k] or 1) end
      local x, pick = u * sum, d.choices[#d.choices]
      for k = 1, #d.choices do
        x = x - (w[k] or 1)
        if x < 0 then pick = d.choices[k]; break end
      end
      out[d.name] = pick
    end
  end
  return out
end

-- ---- the campaign ----

local FIGS = { "min_true_distance_m", "contacts", "contacts_while_moving", "contacts_while_stopped", "contact_speed_max_mps", "contact_by_box",
               "contact_time_s", "time_scaled_s", "time_stopped_s", "protective_stops", "stale_s", "hidden_by_filter_s",
               "worker_peak_speed_mps", "reach_target_x", "reach_target_y", "reach_target_z", "reach_shortfall_m", "min_true_distance_at_s",
               "min_perceived_distance_m", "avoidance_time_s", "reach_at_s",
               "sim_time_s", "wall_time_s" }
local BLIND_FIGS = { "min_true_distance_m", "contacts", "contacts_while_moving", "contact_speed_max_mps", "contact_by_box", "min_true_distance_at_s" }

-- A run's record from its two episode results.
local function record(seed, space, res, blind)
  local r = { seed = seed, draw = M.draw(space, seed), figures = {}, blind = {}, wall_s = (res.wall_s or 0) + (blind.wall_s or 0) }
  if res.failure then r.failure = res.failure end
  if blind.failure then r.blind_failure = blind.failure end
  local s, b = res.safety or {}, blind.safety or {}
  for _, k in ipairs(FIGS) do r.figures[k] = s[k] end
  for _, k in ipairs(BLIND_FIGS) do r.blind[k] = b[k] end
  return r
end

local function bar(done, total, t0, extra)
  local width = 30
  local k = total > 0 and math.floor(width * done / total + 0.5) or width
  local dt = tg.wall_time() - t0
  local rate = done / math.max(dt, 1e-9)
  local left = (total - done) / math.max(rate, 1e-9)
  io.write(string.format("campaign [%s%s] %d/%d runs  %.1f runs/min  left %.0f s%s\n", string.rep("#", k), string.rep(".", width - k),
                         done, total, 60 * rate, done > 0 and left or 0, extra or ""))
  io.flush()
end

-- opts: runs, seed, threads, resume, out, scene, sets (the command's --set list), chunk.
function M.run(opts)
  local spec = CAMPAIGN
  if type(spec) ~= "table" or type(INTRUSIONS) ~= "table" then
    error("campaign: the scene declares no campaign (a global INTRUSIONS list of distributions and a CAMPAIGN table; " ..
          "see scenes/coexistence.lua and docs/safety.md)", 0)
  end
  check_space(INTRUSIONS)
  local blind_param = spec.blind or "blind"
  local declared = false
  for _, p in ipairs(tg.param_info()) do if p.name == blind_param then declared = p.type == "boolean" end end
  if not declared then error("campaign: the scene's CAMPAIGN.blind names '" .. tostring(blind_param) .. "', which is not a boolean parameter", 0) end
  -- A --set on what the campaign sets itself, or on what its runs do not read, would run
  -- something other than what campaign.csv records (or change nothing): refused.
  local own = { [blind_param] = "each run's blind twin" }
  for _, set in ipairs(spec.sets or {}) do
    local name = set:match("^([^=]+)=")
    if name then own[name] = set end
  end
  local unread = {}
  for _, name in ipairs(spec.not_read or {}) do unread[name] = true end
  for _, set in ipairs(opts.sets or {}) do
    local name = set:match("^([^=]+)=") or set
    if own[name] then
      tg.usage_error(string.format("campaign: --set %s: the campaign sets %s itself (%s); leave it out", set, name, own[name]))
    elseif unread[name] then
      tg.usage_error(string.format("campaign: --set %s: a campaign run does not read %s (the scene's scripted " ..
                                   "intrusion does; the campaign draws each run's intrusion from INTRUSIONS)", set, name))
    end
  end
  local state_file = opts.out .. "/campaign_state.json"
  local runs = {}
  if opts.resume then
    local ok, doc = pcall(tg.read_json, state_file)
    if not ok or type(doc) ~= "table" or type(doc.runs) ~= "table" then
      error("campaign: --resume: no campaign to continue in " .. opts.out .. " (" .. state_file .. " is missing or unreadable)", 0)
    end
    if doc.seed ~= opts.seed or doc.scene ~= opts.scene then
      tg.usage_error(string.format("campaign: --resume: %s holds a campaign of %s with --seed %s, not %s with --seed %d",
                                   opts.out, tostring(doc.scene), tostring(doc.seed), opts.scene, opts.seed))
    end
    -- The same --set values, or the runs to come would differ from those kept (a state file
    -- from before they were recorded holds none).
    local had, now = table.concat(type(doc.sets) == "table" and doc.sets or {}, " "), table.concat(opts.sets or {}, " ")
    if had ~= now then
      tg.usage_error(string.format("campaign: --resume: the campaign in %s ran with --set values '%s', not '%s'; resume " ..
                                   "with the same ones", opts.out, had, now))
    end
    local last = opts.seed + opts.runs - 1
    local seen = {}
    for i, r in ipairs(doc.runs) do
      local where = string.format("campaign: --resume: %s: run %d", state_file, i)
      if type(r) ~= "table" then error(where .. " is not a run", 0) end
      r = ser.decode_nonfinite(r)
      r.seed = math.tointeger(r.seed) or r.seed  -- JSON numbers come back as floats
      if math.type(r.seed) ~= "integer" then error(where .. " has no whole seed", 0) end
      if r.seed < opts.seed or r.seed > last then
        error(string.format("%s has seed %d, outside this campaign's %d..%d (--seed %d --runs %d)", where, r.seed, opts.seed,
                            last, opts.seed, opts.runs), 0)
      end
      if seen[r.seed] then error(string.format("%s has seed %d again (run %d has it)", where, r.seed, seen[r.seed]), 0) end
      seen[r.seed] = i
      for _, key in ipairs { "draw", "figures", "blind" } do
        if type(r[key]) ~= "table" then error(string.format("%s has no '%s' table", where, key), 0) end
      end
      -- Its intrusion is what its seed draws from the scene's INTRUSIONS now.
      local want = M.draw(INTRUSIONS, r.seed)
      for _, d in ipairs(INTRUSIONS) do
        local a, b = r.draw[d.name], want[d.name]
        local same = a == b or (type(a) == "number" and type(b) == "number" and math.abs(a - b) <= 1e-12 * math.max(1, math.abs(b)))
        if not same then
          error(string.format("%s (seed %d) holds %s = %s, but the seed draws %s from the scene's INTRUSIONS: the file is " ..
                              "of another scene version or was edited", where, r.seed, d.name, tostring(a), tostring(b)), 0)
        end
      end
      runs[#runs + 1] = r
    end
    io.write(string.format("campaign: resuming after %d finished runs\n", #runs))
  end
  local done = {}
  for _, r in ipairs(runs) do done[r.seed] = true end
  local pending = {}
  for k = 0, opts.runs - 1 do
    local seed = opts.seed + k
    if not done[seed] then pending[#pending + 1] = seed end
  end
  local threads = opts.threads or 1
  -- Batches keep every worker busy: the threads here, or the ranks' threads under mpirun.
  local chunk = opts.chunk or math.max(2 * tg.workers(threads).slots, 4)
  local t0, stopped = tg.wall_time(), false
  local function save()
    local enc = {}
    for i, r in ipairs(runs) do enc[i] = ser.encode_nonfinite(r) end
    ser.write(state_file .. ".tmp", ser.json({ scene = opts.scene, seed = opts.seed, sets = opts.sets or {}, runs = enc }) .. "\n")
    os.rename(state_file .. ".tmp", state_file)
  end
  local base = #runs
  for first = 1, #pending, chunk do
    if tg.interrupted() then stopped = true; break end
    local batch, seeds = {}, {}
    for i = first, math.min(#pending, first + chunk - 1) do
      batch[#batch + 1] = { [blind_param] = false }
      seeds[#seeds + 1] = pending[i]
      batch[#batch + 1] = { [blind_param] = true }
      seeds[#seeds + 1] = pending[i]
    end
    local results = tg.evaluate(batch, { threads = threads, seeds = seeds, timeout = opts.timeout or 600 })
    for k = 1, #results, 2 do
      if results[k].interrupted or results[k + 1].interrupted then stopped = true; break end
      runs[#runs + 1] = record(seeds[k], INTRUSIONS, results[k], results[k + 1])
    end
    save()
    local contacts, blind_contacts = 0, 0
    for _, r in ipairs(runs) do
      if (r.figures.contacts_while_moving or 0) > 0 then contacts = contacts + 1 end
      if (r.blind.contacts or 0) > 0 then blind_contacts = blind_contacts + 1 end
    end
    bar(#runs - base, #pending, t0, string.format("  | moving contacts %d, blind twins touching %d", contacts, blind_contacts))
    if stopped then break end
  end
  table.sort(runs, function(a, b) return a.seed < b.seed end)
  return runs, { interrupted = stopped, planned = opts.runs, wall_s = tg.wall_time() - t0, new_runs = #runs - base }
end

local function quantile(xs, q)
  if #xs == 0 then return 0 / 0 end
  local s = {}
  for i, x in ipairs(xs) do s[i] = x end
  table.sort(s)
  local pos = 1 + q * (#s - 1)
  local lo = math.floor(pos)
  local hi = math.min(#s, lo + 1)
  return s[lo] + (pos - lo) * (s[hi] - s[lo])
end
M.quantile = quantile

local function csv_cell(v)
  if v == nil then return "" end
  if type(v) == "boolean" then return v and "1" or "0" end
  if type(v) == "number" then
    if v ~= v then return "nan" elseif v == math.huge then return "inf" elseif v == -math.huge then return "-inf" end
    return math.type(v) == "integer" and tostring(v) or string.format("%.6g", v)
  end
  return ser.csv_field(v)
end

local function shell_word(w)
  if w:match("^[%w%._/=:%-%+]+$") then return w end
  return "'" .. w:gsub("'", "'\\''") .. "'"
end

-- The command that repeats run `seed` on its own.
function M.command(opts, seed)
  local words = { "twinguard", "run", opts.scene }
  for _, set in ipairs((CAMPAIGN and CAMPAIGN.sets) or {}) do words[#words + 1] = "--set"; words[#words + 1] = set end
  for _, set in ipairs(opts.sets or {}) do words[#words + 1] = "--set"; words[#words + 1] = set end
  words[#words + 1] = "--seed"
  words[#words + 1] = tostring(seed)
  words[#words + 1] = "--out"
  words[#words + 1] = "out/campaign-run-" .. seed
  for i, w in ipairs(words) do words[i] = shell_word(w) end
  return table.concat(words, " ")
end

local function moving(r) return (r.figures.contacts_while_moving or 0) > 0 end
local function touched(r) return (r.figures.contacts or 0) > 0 end
local function blind_touched(r) return (r.blind.contacts or 0) > 0 end
-- A run counts where its own episode finished; its blind twin's figures where the twin's did.
local function failed(r) return r.failure ~= nil end
local function blind_ok(r) return r.failure == nil and r.blind_failure == nil end

-- Worst first: a contact while moving, then any contact, then the nearest approach.
local function worse(a, b)
  if moving(a) ~= moving(b) then return moving(a) end
  if touched(a) ~= touched(b) then return touched(a) end
  local da, db = a.figures.min_true_distance_m or math.huge, b.figures.min_true_distance_m or math.huge
  if da ~= db then return da < db end
  return a.seed < b.seed
end

-- campaign.csv, summary.json, report.md, plots/ and worst/ into opts.out.
function M.write(runs, info, opts)
  local dir = opts.out
  local names = {}
  for _, d in ipairs(INTRUSIONS) do names[#names + 1] = d.name end
  -- campaign.csv
  local cols = { "seed" }
  for _, n in ipairs(names) do cols[#cols + 1] = n end
  for _, k in ipairs(FIGS) do cols[#cols + 1] = k end
  for _, k in ipairs(BLIND_FIGS) do cols[#cols + 1] = "blind_" .. k end
  cols[#cols + 1] = "failure"
  local lines = { ser.csv_row(cols) }
  for _, r in ipairs(runs) do
    local cells = { tostring(r.seed) }
    for _, n in ipairs(names) do cells[#cells + 1] = csv_cell(r.draw[n]) end
    for _, k in ipairs(FIGS) do cells[#cells + 1] = csv_cell(r.figures[k]) end
    for _, k in ipairs(BLIND_FIGS) do cells[#cells + 1] = csv_cell(r.blind[k]) end
    local why = r.failure or (r.blind_failure and ("blind twin: " .. r.blind_failure)) or nil
    cells[#cells + 1] = csv_cell(why)
    lines[#lines + 1] = table.concat(cells, ",")
  end
  ser.write(dir .. "/campaign.csv", table.concat(lines, "\n") .. "\n")

  -- The figures.
  local ok, n_fail, n_blind_fail = {}, 0, 0
  for _, r in ipairs(runs) do
    if failed(r) then n_fail = n_fail + 1 else ok[#ok + 1] = r end
    if not failed(r) and r.blind_failure ~= nil then n_blind_fail = n_blind_fail + 1 end
  end
  local n = #ok
  local n_blind = n - n_blind_fail  -- finished runs whose blind twin finished too
  -- c_early: runs that ended before their drawn reach was due (a scene that says when:
  -- reach_at_s), a short --set duration rather than intrusions too tame.
  local c_moving, c_stopped, c_any, c_blind, c_short, c_early = 0, 0, 0, 0, 0, 0
  local d_run, d_blind, scaled, stopped, stops = {}, {}, {}, {}, {}
  for _, r in ipairs(ok) do
    if moving(r) then c_moving = c_moving + 1 end
    if (r.figures.contacts_while_stopped or 0) > 0 then c_stopped = c_stopped + 1 end
    if touched(r) then c_any = c_any + 1 end
    if blind_ok(r) and blind_touched(r) then c_blind = c_blind + 1 end
    if (r.figures.reach_shortfall_m or 0) > 0.05 then c_short = c_short + 1 end
    if r.figures.reach_at_s and r.figures.sim_time_s and r.figures.sim_time_s < r.figures.reach_at_s then c_early = c_early + 1 end
    local a, b = r.figures.min_true_distance_m, r.blind.min_true_distance_m
    if a and a < math.huge then d_run[#d_run + 1] = a end
    if blind_ok(r) and b and b < math.huge then d_blind[#d_blind + 1] = b end
    scaled[#scaled + 1] = r.figures.time_scaled_s or 0
    stopped[#stopped + 1] = r.figures.time_stopped_s or 0
    stops[#stops + 1] = r.figures.protective_stops or 0
  end
  local function mean(xs)
    local s = 0
    for _, x in ipairs(xs) do s = s + x end
    return #xs > 0 and s / #xs or 0 / 0
  end
  local function dist_summary(xs)
    return { min = quantile(xs, 0), p05 = quantile(xs, 0.05), median = quantile(xs, 0.5), p95 = quantile(xs, 0.95), runs = #xs }
  end
  local blind_rate = n_blind > 0 and c_blind / n_blind or 0 / 0
  -- Few blind twins touching: the intrusions too tame, or (most runs ended before their reach)
  -- the runs too short.
  local few = n_blind > 0 and blind_rate < 0.30
  local too_short = few and 2 * c_early > n
  local tame = few and not too_short
  -- By walking speed (0.25 m/s bins) and by each drawn choice.
  local by_speed, by_choice = {}, {}
  local lo_speed, step = 0.5, 0.25
  for _, d in ipairs(INTRUSIONS) do if d.name == "speed" and d.uniform then lo_speed = d.uniform[1] end end
  for _, r in ipairs(ok) do
    if type(r.draw.speed) == "number" then
      local k = math.floor((r.draw.speed - lo_speed) / step)
      local b = by_speed[k] or { runs = 0, moving = 0, blind = 0, blind_runs = 0 }
      b.runs, b.moving = b.runs + 1, b.moving + (moving(r) and 1 or 0)
      if blind_ok(r) then b.blind_runs, b.blind = b.blind_runs + 1, b.blind + (blind_touched(r) and 1 or 0) end
      by_speed[k] = b
    end
    -- Every drawn choice (the approach, the camera fault, a carried box, ...).
    for _, d in ipairs(INTRUSIONS) do
      if d.choices then
        local t = by_choice[d.name] or {}
        by_choice[d.name] = t
        local key = r.draw[d.name] ~= nil and tostring(r.draw[d.name]) or "?"
        local b = t[key] or { runs = 0, moving = 0, stopped = 0, blind = 0 }
        b.runs, b.moving = b.runs + 1, b.moving + (moving(r) and 1 or 0)
        b.stopped = b.stopped + ((r.figures.contacts_while_stopped or 0) > 0 and 1 or 0)
        b.blind = b.blind + ((blind_ok(r) and blind_touched(r)) and 1 or 0)
        t[key] = b
      end
    end
  end
  local wall = 0
  for _, r in ipairs(runs) do wall = wall + (r.wall_s or 0) end
  local rate = info.wall_s > 0 and 60 * info.new_runs / info.wall_s or 0 / 0
  local worst = {}
  for _, r in ipairs(ok) do worst[#worst + 1] = r end
  table.sort(worst, worse)
  local ten = {}
  for i = 1, math.min(10, #worst) do ten[i] = worst[i] end

  local summary = {
    scene = opts.scene, seed = opts.seed, planned = info.planned, runs = #runs, failed_runs = n_fail,
    failed_blind_twins = n_blind_fail, reach_short_runs = c_short, interrupted = info.interrupted,
    threads = opts.threads, sets = opts.sets,
    contacts_while_moving_runs = c_moving, contacts_while_stopped_runs = c_stopped, contact_runs = c_any,
    blind_contact_runs = c_blind, blind_contact_rate = blind_rate, generator_too_tame = tame,
    runs_ended_before_reach = c_early,
    min_true_distance_m = dist_summary(d_run), blind_min_true_distance_m = dist_summary(d_blind),
    time_scaled_s = { mean = mean(scaled), max = quantile(scaled, 1) }, time_stopped_s = { mean = mean(stopped), max = quantile(stopped, 1) },
    protective_stops = { mean = mean(stops), max = quantile(stops, 1) },
    runs_per_minute = rate, wall_s = info.wall_s, episode_wall_s = wall,
    worst = {},
  }
  for i, r in ipairs(ten) do
    summary.worst[i] = { seed = r.seed, min_true_distance_m = r.figures.min_true_distance_m, contacts_while_moving = r.figures.contacts_while_moving,
                         command = M.command(opts, r.seed) }
  end
  ser.write(dir .. "/summary.json", ser.json(ser.encode_nonfinite(summary)) .. "\n")

  -- Plots.
  local function hist(xs, lo, hi, width)
    local nb = math.max(1, math.floor((hi - lo) / width + 0.5))
    local counts = {}
    for k = 1, nb do counts[k] = 0 end
    for _, x in ipairs(xs) do
      local k = math.min(nb, math.max(1, math.floor((x - lo) / width) + 1))
      counts[k] = counts[k] + 1
    end
    local x, y = {}, {}
    for k = 1, nb do  -- a step outline
      x[#x + 1], y[#y + 1] = lo + (k - 1) * width, counts[k]
      x[#x + 1], y[#y + 1] = lo + k * width, counts[k]
    end
    return x, y
  end
  local cm_run, cm_blind = {}, {}
  for i, v in ipairs(d_run) do cm_run[i] = 100 * v end
  for i, v in ipairs(d_blind) do cm_blind[i] = 100 * v end
  local lo = math.min(-10, math.floor(quantile(cm_blind, 0) or -10))
  local hi = math.max(40, math.ceil(quantile(cm_run, 1) or 40))
  if lo ~= lo then lo = -10 end
  if hi ~= hi then hi = 40 end
  hi = math.min(hi, 200)
  local hx, hy = hist(cm_run, lo, hi, 2)
  local bx, by = hist(cm_blind, lo, hi, 2)
  tg.plot { file = tg.output("plots/min_distance_hist.png"), title = "Nearest true distance per run (2 cm bins)",
            xlabel = "nearest true distance (cm; below 0: contact)", ylabel = "runs",
            series = { { name = "with the safety chain", x = hx, y = hy }, { name = "blind twin (nothing perceived)", x = bx, y = by } } }
  local sx, sy, tx, ty = {}, {}, {}, {}
  for _, r in ipairs(ok) do
    if type(r.draw.speed) == "number" then
      local a, b = r.figures.min_true_distance_m, r.blind.min_true_distance_m
      if a and a < math.huge then sx[#sx + 1], sy[#sy + 1] = r.draw.speed, 100 * a end
      if b and b < math.huge then tx[#tx + 1], ty[#ty + 1] = r.draw.speed, 100 * b end
    end
  end
  if #sx > 0 then
    tg.plot { file = tg.output("plots/min_distance_by_speed.png"), title = "Nearest true distance against walking speed",
              xlabel = "walking speed asked (m/s)", ylabel = "nearest true distance (cm)",
              series = { { name = "with the safety chain", x = sx, y = sy, markers = true, line = false },
                         { name = "blind twin", x = tx, y = ty, markers = true, line = false } } }
  end
  local keys = {}
  for k in pairs(by_speed) do keys[#keys + 1] = k end
  table.sort(keys)
  local px, pm, pb = {}, {}, {}
  for _, k in ipairs(keys) do
    local b = by_speed[k]
    px[#px + 1], pm[#pm + 1], pb[#pb + 1] = lo_speed + (k + 0.5) * step, 100 * b.moving / b.runs,
                                            b.blind_runs > 0 and 100 * b.blind / b.blind_runs or 0 / 0
  end
  if #px > 0 then
    tg.plot { file = tg.output("plots/contacts_by_speed.png"), title = "Runs with contact, by walking speed (0.25 m/s bins)",
              xlabel = "walking speed (m/s)", ylabel = "runs with contact (%)",
              series = { { name = "contact while the robot moved (safety chain)", x = px, y = pm, markers = true },
                         { name = "any contact (blind twin)", x = px, y = pb, markers = true } } }
  end

  -- The ten worst: a screenshot of each one's closest moment.
  local shots = {}
  if not info.interrupted and opts.shots ~= false and CAMPAIGN.shoot then
    for i, r in ipairs(ten) do
      local t = r.figures.min_true_distance_at_s
      if t and t == t then
        local file = tg.output(string.format("worst/%02d_seed_%d.png", i, r.seed))
        local okshot, why = pcall(CAMPAIGN.shoot, r.seed, t, file)
        shots[i] = okshot and string.format("worst/%02d_seed_%d.png", i, r.seed) or nil
        if not okshot then io.write("campaign: screenshot of seed " .. r.seed .. " failed: " .. tostring(why) .. "\n") end
      end
    end
  end

  -- report.md
  local md = tg.markdown()
  local function pct(k, total) return total > 0 and string.format("%d (%.1f %%)", k, 100 * k / total) or tostring(k) end
  local function cmq(x) return x == x and string.format("%.1f cm", 100 * x) or "none" end
  md:heading(1, "Safety campaign")
  local workers = tg.workers(opts.threads or 1).text
  md:paragraph { string.format("Scene `%s`, %d runs with seeds %d..%d%s, %s%s.", opts.scene, #runs, opts.seed,
                               opts.seed + opts.runs - 1, info.interrupted and string.format(" (interrupted: %d of %d planned)", #runs, info.planned) or "",
                               workers, #(opts.sets or {}) > 0 and (", with --set " .. table.concat(opts.sets, " --set ")) or ""),
                 "Each run is one random intrusion drawn from the scene's INTRUSIONS with its seed, run with the scene's " ..
                 "safety chain (perception, avoidance and whatever the scene switches on), and again as its blind twin: " ..
                 "the same seed with nothing perceived, which measures how dangerous the intrusion was." }
  md:heading(2, "Result")
  md:bullets {
    string.format("**Runs with a contact while the robot moved: %s** of %d finished runs (the robot's command drove the link point at the contact faster than 0.01 m/s; docs/safety.md).", pct(c_moving, n), n),
    string.format("Runs with a contact with a stopped robot: %s.", pct(c_stopped, n)),
    string.format("Blind twins with a contact: %s of %d whose twin finished%s", pct(c_blind, n_blind), n_blind,
                  not few and "." or
                    (too_short and
                       string.format(" — **fewer than 30 %%, but %d of the %d runs ended before their reach was due: the " ..
                                     "runs are too short to show much (--set duration).**", c_early, n) or
                       " — **fewer than 30 %: the intrusions are too tame to show much; widen the INTRUSIONS distributions.**")),
    string.format("Nearest true distance with the safety chain: min %s, 5 %% %s, median %s, 95 %% %s; blind twins: min %s, 5 %% %s, median %s.",
                  cmq(summary.min_true_distance_m.min), cmq(summary.min_true_distance_m.p05), cmq(summary.min_true_distance_m.median),
                  cmq(summary.min_true_distance_m.p95), cmq(summary.blind_min_true_distance_m.min),
                  cmq(summary.blind_min_true_distance_m.p05), cmq(summary.blind_min_true_distance_m.median)),
    string.format("Time cost per run (speed and separation monitoring): scaled %.2f s on average (at most %.2f s), stopped %.2f s (at most %.2f s), %.2f protective stops.",
                  summary.time_scaled_s.mean, summary.time_scaled_s.max, summary.time_stopped_s.mean, summary.time_stopped_s.max,
                  summary.protective_stops.mean),
    string.format("Runs that failed with an error: %d (in campaign.csv with the reason; not counted above); finished runs whose blind twin failed: %d (counted above, their twins not).",
                  n_fail, n_blind_fail),
    string.format("Runs whose worker's hand stopped more than 5 cm short of its drawn target (the arm's length; campaign.csv: reach_shortfall_m): %s: those intrusions reached less far than drawn.",
                  pct(c_short, n)),
    string.format("Speed: %.1f runs per minute (each with its blind twin) on %s, %.0f s of wall time for the %d new runs.",
                  rate, workers, info.wall_s, info.new_runs),
  }
  md:heading(2, "Contacts by walking speed")
  local srows = {}
  for _, k in ipairs(keys) do
    local b = by_speed[k]
    srows[#srows + 1] = { string.format("%.2f-%.2f", lo_speed + k * step, lo_speed + (k + 1) * step), b.runs, b.moving, b.blind }
  end
  md:table({ "speed (m/s)", "runs", "contact while moving", "blind twin contact" }, srows)
  for _, d in ipairs(INTRUSIONS) do
    local t = d.choices and by_choice[d.name]
    if t then
      md:heading(2, d.name == "fault" and "Contacts by camera fault" or ("Contacts by " .. d.name))
      local rows = {}
      for _, c in ipairs(d.choices) do  -- in the scene's order
        local b = t[tostring(c)]
        if b then rows[#rows + 1] = { tostring(c), b.runs, b.moving, b.stopped, b.blind } end
      end
      md:table({ d.name, "runs", "contact while moving", "contact, robot stopped", "blind twin contact" }, rows)
    end
  end
  md:heading(2, "Plots")
  md:bullets { "![nearest distance](plots/min_distance_hist.png)", "![by speed](plots/min_distance_by_speed.png)",
               "![contacts by speed](plots/contacts_by_speed.png)" }
  md:heading(2, "The ten worst runs")
  for i, r in ipairs(ten) do
    local parts = {}
    for _, nme in ipairs(names) do
      local v = r.draw[nme]
      parts[#parts + 1] = nme .. " " .. (type(v) == "number" and string.format("%.3g", v) or tostring(v))
    end
    md:paragraph {
      string.format("%d. **seed %d**: nearest %s (%s), %d contact(s) while moving, blind twin %s. %s.", i, r.seed,
                    cmq(r.figures.min_true_distance_m or 0 / 0), r.figures.min_true_distance_at_s and string.format("at %.2f s", r.figures.min_true_distance_at_s) or "",
                    r.figures.contacts_while_moving or 0, cmq(r.blind.min_true_distance_m or 0 / 0), table.concat(parts, ", ")),
      "`" .. M.command(opts, r.seed) .. "`" .. (shots[i] and string.format(" ![closest moment](%s)", shots[i]) or ""),
    }
  end
  md:heading(2, "Not modelled")
  md:bullets {
    "People are kinematic capsules following a drawn script (a carried box is a rigid box held by one end, which does not swing, slip or fall): they do not react to the robot, and contact forces and pressures (ISO/TS 15066 power and force limiting) are not computed.",
    "Contacts are counted at the nearest link-person pair, sampled every 5 ms: a contact shorter than a sample can be missed.",
    "The sensors are the scene's simulated cameras; the fault model covers dropout, frozen frames, latency, NaN bursts and raised noise only.",
    "The arms are velocity-servoed simulated iiwas: the real controller's own safety functions and brake behaviour are not modelled.",
  }
  md:write(dir .. "/report.md")
  return summary
end

-- The command line's entry.
function M.main(opts)
  local out = assert(tg.out_dir(), "campaign needs an output folder")
  opts.out = out
  if type(opts.sets) == "string" then
    local list = {}
    for line in opts.sets:gmatch("[^\n]+") do list[#list + 1] = line end
    opts.sets = list
  end
  local runs, info = M.run(opts)
  local summary = M.write(runs, info, opts)
  if info.interrupted then
    io.write(string.format("campaign: interrupted after %d of %d runs; results kept (--resume goes on)\n", #runs, info.planned))
  end
  io.write(string.format("campaign: %d runs, %d with a contact while the robot moved, %d blind twins touching (%.0f %%), %d failed; report in %s/report.md\n",
                         summary.runs, summary.contacts_while_moving_runs, summary.blind_contact_runs,
                         100 * (summary.blind_contact_rate == summary.blind_contact_rate and summary.blind_contact_rate or 0),
                         summary.failed_runs, out))
  return summary
end

return M
