-- Parameter sweeps over a scene's episodes (tg.episode), evaluated in parallel by tg.evaluate:
-- a full grid over one or more parameters, or a seeded random sample over their ranges.
--
--   local sweep = require("sweep")
--   local rows = sweep.run{ grids = {{name = "kp_a", lo = 0.01, hi = 1, n = 5, log = true}}, threads = 2 }
--   sweep.write(rows, "out/sweep")          -- sweep.csv, summary.json, plots/
local ser = require("serialize")
local M = {}

local function param_table()
  local by_name, names = {}, {}
  for _, p in ipairs(tg.param_info()) do
    by_name[p.name] = p
    names[#names + 1] = p.name
  end
  return by_name, names
end

-- Values of one dimension: n points from lo to hi, evenly or on a log scale.
function M.levels(d)
  local v = {}
  if d.n == 1 then return { d.lo } end
  for i = 0, d.n - 1 do
    local f = i / (d.n - 1)
    v[#v + 1] = d.log and d.lo * (d.hi / d.lo) ^ f or d.lo + f * (d.hi - d.lo)
  end
  return v
end

-- Checks names and ranges against the scene's declarations: a bad command line (exit 2); an
-- unknown name's error lists the parameters.
function M.check(dims)
  local by_name, names = param_table()
  for _, d in ipairs(dims) do
    local p = by_name[d.name]
    if not p then tg.usage_error(string.format("sweep: the scene has no parameter '%s'; it declares: %s", d.name, table.concat(names, ", "))) end
    if p.type ~= "number" then tg.usage_error(string.format("sweep: parameter '%s' is a %s, not a number", d.name, p.type)) end
    if not (d.lo <= d.hi) then tg.usage_error(string.format("sweep: %s: low %g is above high %g", d.name, d.lo, d.hi)) end
    if (p.min and d.lo < p.min) or (p.max and d.hi > p.max) then
      tg.usage_error(string.format("sweep: %s=%g:%g is outside its declared range [%g, %g]", d.name, d.lo, d.hi,
                                   p.min or -math.huge, p.max or math.huge))
    end
    if d.log and d.lo <= 0 then tg.usage_error(string.format("sweep: --log %s needs a positive range", d.name)) end
  end
end

-- Of `names`, those that no finished episode of `results` read from its parameter table (a
-- parameter the scene takes once when it loads: its value changes nothing), with the number of
-- finished episodes and the sorted names they did read. Also what optimize.lua checks its genes with.
function M.unread(names, results)
  local read, finished = {}, 0
  for _, r in ipairs(results) do
    if not r.failure then
      finished = finished + 1
      for _, name in ipairs(r.params_read or {}) do read[name] = true end
    end
  end
  local unread, all = {}, {}
  if finished > 0 then
    for _, name in ipairs(names) do if not read[name] then unread[#unread + 1] = name end end
  end
  for name in pairs(read) do all[#all + 1] = name end
  table.sort(all)
  return unread, finished, all
end

-- After the first batch: a swept parameter that no finished episode read would make every point
-- the same episode; that is a bad command line, naming what the episode does read. Batches of
-- failures only say nothing here (their failures are reported).
function M.check_read(dims, results)
  local names = {}
  for i, d in ipairs(dims) do names[i] = d.name end
  local unread, finished, read = M.unread(names, results)
  if #unread == 0 then return end
  tg.usage_error(string.format("sweep: the scene's episode did not read '%s' in any of the first %d points, so its value " ..
                               "changes nothing: the scene takes it once when it loads (tg.param), not from the episode's " ..
                               "parameters, and every point would run the same episode. The episode reads: %s. Sweep one of " ..
                               "those, or run the scene once per value (--set %s=V)", unread[1], finished,
                               #read > 0 and table.concat(read, ", ") or "none", unread[1]))
end

-- What fixes a sweep's points, in the state file: a resumed sweep must have the same.
local function plan_of(opts)
  local grids = {}
  for i, d in ipairs(opts.grids) do grids[i] = { name = d.name, lo = d.lo, hi = d.hi, n = d.n, log = d.log or false } end
  return { scene = opts.scene or false, sets = opts.sets or "", grids = grids, random = opts.random or false,
           seed = opts.seed or 1, base = opts.base or {} }
end

-- opts: grids = {{name, lo, hi, n, log}}, random = N (sample instead of the grid), seed,
-- threads, chunk (points per evaluation call), progress (bool), state (a file: the results
-- so far are saved there after every chunk), resume (continue from `state`).
function M.run(opts)
  local dims = assert(opts.grids, "sweep.run: grids needed")
  assert(#dims > 0, "sweep.run: at least one parameter to sweep")
  M.check(dims)
  local points = {}
  if opts.random then
    math.randomseed(opts.seed or 1, 7)
    for i = 1, opts.random do
      local p = {}
      for n, v in pairs(opts.base or {}) do p[n] = v end
      for _, d in ipairs(dims) do
        local u = math.random()
        p[d.name] = d.log and d.lo * (d.hi / d.lo) ^ u or d.lo + u * (d.hi - d.lo)
      end
      points[i] = p
    end
  else
    local levels = {}
    for k, d in ipairs(dims) do levels[k] = M.levels(d) end
    local idx = {}
    for k = 1, #dims do idx[k] = 1 end
    while true do
      local p = {}
      for n, v in pairs(opts.base or {}) do p[n] = v end
      for k, d in ipairs(dims) do p[d.name] = levels[k][idx[k]] end
      points[#points + 1] = p
      local k = #dims
      while k >= 1 do
        idx[k] = idx[k] + 1
        if idx[k] <= #levels[k] then break end
        idx[k] = 1
        k = k - 1
      end
      if k == 0 then break end
    end
  end
  local threads = opts.threads or 1
  -- Batches keep every worker busy: the threads here, or the ranks' threads under mpirun.
  local chunk = opts.chunk or math.max(2 * tg.workers(threads).slots, 4)
  local rows, t0 = {}, tg.wall_time()
  local stopped = false
  -- Results so far, in the order of the points: saved after every chunk, so that --resume
  -- evaluates only the points not yet done (an episode does not depend on its batch, so the
  -- resumed sweep.csv equals an uninterrupted one).
  local plan_text = ser.json(plan_of(opts))
  if opts.resume then
    local ok, doc = pcall(tg.read_json, opts.state)
    if not ok or type(doc) ~= "table" or type(doc.results) ~= "table" or type(doc.plan) ~= "table" then
      tg.usage_error("sweep: --resume: no sweep to continue (" .. tostring(opts.state) .. " is missing or unreadable)")
    end
    -- Other --set values are named (the points to come would be other episodes than those kept).
    local had, now = doc.plan.sets, plan_of(opts).sets
    if type(had) == "string" and had ~= now then
      local function words(sets) return sets == "" and "no --set" or "--set " .. (sets:gsub("\n", " --set ")) end
      tg.usage_error(string.format("sweep: --resume: the sweep in %s ran with %s, not %s; resume with the same ones, or " ..
                                   "drop --resume to start again", opts.state, words(had), words(now)))
    end
    if ser.json(doc.plan) ~= plan_text then
      tg.usage_error("sweep: --resume: the sweep in " .. opts.state .. " has another scene or other --grid, --log, --random, --seed or --set options; " ..
                     "resume with the same ones, or drop --resume to start again")
    end
    if #doc.results > #points then error("sweep: --resume: " .. opts.state .. " holds more results than the sweep has points", 0) end
    for i, r in ipairs(doc.results) do
      -- Each kept result is an episode's: a number f (a failure's is 0, with its reason), and
      -- numbers (or tables of them) for its criteria.
      local where = string.format("sweep: --resume: %s: result %d", opts.state, i)
      if type(r) ~= "table" then error(where .. " is not a result (the file is damaged or was edited)", 0) end
      r = ser.decode_nonfinite(r)
      if type(r.f) ~= "number" then error(where .. " has no number f (the file is damaged or was edited)", 0) end
      if r.failure ~= nil and type(r.failure) ~= "string" then error(where .. "'s failure is not a text", 0) end
      for _, key in ipairs { "criteria", "subtasks" } do
        if r[key] ~= nil and type(r[key]) ~= "table" then error(string.format("%s's %s is not a table", where, key), 0) end
        for name, v in pairs(r[key] or {}) do
          if type(v) ~= "number" then error(string.format("%s's %s.%s is %s, not a number", where, key, tostring(name), tostring(v)), 0) end
        end
      end
      rows[i] = { params = points[i], result = r }
    end
    if opts.progress ~= false then io.write(string.format("sweep: resuming after %d of %d points\n", #rows, #points)) end
  end
  local function save()
    if not opts.state then return end
    local enc, done_points = {}, {}
    for i, r in ipairs(rows) do
      enc[i] = ser.encode_nonfinite(r.result)
      done_points[i] = r.params
    end
    -- points: the parameters of each result (what the dashboard draws as the sweep goes on).
    ser.write(opts.state, ser.json({ plan = plan_of(opts), results = enc, points = done_points }) .. "\n")
  end
  local done = #rows
  for first = done + 1, #points, chunk do
    if tg.interrupted() then stopped = true; break end
    local batch = {}
    for i = first, math.min(#points, first + chunk - 1) do batch[#batch + 1] = points[i] end
    local results = tg.evaluate(batch, { threads = threads })
    if first == done + 1 then M.check_read(dims, results) end
    for k, r in ipairs(results) do
      if r.interrupted then stopped = true; break end
      r.wall_s = nil  -- not a result: a resumed sweep's state equals an uninterrupted one's
      rows[#rows + 1] = { params = batch[k], result = r }
    end
    save()
    if opts.progress ~= false then
      local dt = tg.wall_time() - t0
      local rate = (#rows - done) / math.max(dt, 1e-9)
      io.write(string.format("sweep %d/%d points  %.1f points/s  left %.0fs\n", #rows, #points, rate, (#points - #rows) / math.max(rate, 1e-9)))
      io.flush()
    end
    if stopped then break end
  end
  return rows, { dims = dims, total = #points, interrupted = stopped }
end

local function sorted_keys(t)
  local k = {}
  for n in pairs(t or {}) do k[#k + 1] = n end
  table.sort(k)
  return k
end

-- sweep.csv, summary.json and plots/ into `dir`.
function M.write(rows, info, dir, markers)
  local dims = info.dims
  if #rows == 0 then
    ser.write(dir .. "/sweep.csv", "")
    return
  end
  local crit, subs = {}, {}
  for _, r in ipairs(rows) do
    for _, k in ipairs(sorted_keys(r.result.criteria)) do crit[k] = true end
    for _, k in ipairs(sorted_keys(r.result.subtasks)) do subs[k] = true end
  end
  local crit_names, sub_names = sorted_keys(crit), sorted_keys(subs)
  local cols = {}
  for _, d in ipairs(dims) do cols[#cols + 1] = d.name end
  for _, c in ipairs(crit_names) do cols[#cols + 1] = c end
  for _, s in ipairs(sub_names) do cols[#cols + 1] = "f_" .. s end
  cols[#cols + 1] = "f"
  cols[#cols + 1] = "failure"
  local lines = { ser.csv_row(cols) }
  for _, r in ipairs(rows) do
    local cells = {}
    for _, d in ipairs(dims) do cells[#cells + 1] = string.format("%.10g", r.params[d.name]) end
    for _, c in ipairs(crit_names) do cells[#cells + 1] = r.result.criteria and r.result.criteria[c] and string.format("%.10g", r.result.criteria[c]) or "" end
    for _, s in ipairs(sub_names) do cells[#cells + 1] = r.result.subtasks and r.result.subtasks[s] and string.format("%.10g", r.result.subtasks[s]) or "" end
    cells[#cells + 1] = string.format("%.10g", r.result.f)
    cells[#cells + 1] = r.result.failure and ser.csv_field(r.result.failure) or ""
    lines[#lines + 1] = table.concat(cells, ",")
  end
  ser.write(dir .. "/sweep.csv", table.concat(lines, "\n") .. "\n")
  -- Summary: the best point, and per parameter how much the mean fitness moves across its values.
  local best
  for _, r in ipairs(rows) do if not best or r.result.f > best.result.f then best = r end end
  local sensitivity = {}
  for _, d in ipairs(dims) do
    local groups = {}
    for _, r in ipairs(rows) do
      local key = string.format("%.10g", r.params[d.name])
      local g = groups[key] or { sum = 0, n = 0 }
      g.sum, g.n = g.sum + r.result.f, g.n + 1
      groups[key] = g
    end
    local lo, hi = math.huge, -math.huge
    for _, g in pairs(groups) do lo, hi = math.min(lo, g.sum / g.n), math.max(hi, g.sum / g.n) end
    sensitivity[d.name] = { mean_f_range = hi - lo, levels = #sorted_keys(groups) }
  end
  local failures = 0
  for _, r in ipairs(rows) do if r.result.failure then failures = failures + 1 end end
  local best_result = {}
  for k, v in pairs(best.result) do if k ~= "wall_s" and k ~= "params_read" then best_result[k] = v end end
  local summary = { points = #rows, planned = info.total, interrupted = info.interrupted, failures = failures,
                    best = { f = best.result.f, parameters = best.params, result = best_result }, sensitivity = sensitivity }
  -- Plots: one sweep dimension -> a line plot per criterion; two -> heatmaps of f and min distance.
  -- A criterion that no point gave a finite value of (keep_rms of episodes too short to avoid
  -- anything, min_distance where every point failed) has nothing to draw: it is left out, said
  -- on the console and listed in summary.json's plots_skipped, instead of failing the sweep.
  -- summary.json is written first, so that a plot that fails leaves it; again with the list.
  ser.write(dir .. "/summary.json", ser.json(summary) .. "\n")
  local skipped = {}
  if not info.random then M.plots(rows, info, sub_names, crit_names, crit, markers, dir, skipped)
  else io.write("sweep: no plots for --random (its points are not on a grid): sweep.csv holds them\n") end
  if #skipped > 0 then
    summary.plots_skipped = skipped
    io.write(string.format("sweep: no plot of %s: no point gave a finite value\n", table.concat(skipped, ", ")))
    ser.write(dir .. "/summary.json", ser.json(summary) .. "\n")
  end
  return summary
end

-- A number that is neither NaN nor infinite (what a plot can draw).
function M.finite(v) return type(v) == "number" and v == v and v > -math.huge and v < math.huge end
local finite = M.finite

-- The plots of M.write (names of those with nothing to draw go into skipped).
function M.plots(rows, info, sub_names, crit_names, crit, markers, dir, skipped)
  local dims = info.dims
  if #dims == 1 then
    local d = dims[1]
    local xs = {}
    for i, r in ipairs(rows) do xs[i] = r.params[d.name] end
    local names = { "f" }
    for _, s in ipairs(sub_names) do names[#names + 1] = "f_" .. s end
    for _, c in ipairs(crit_names) do names[#names + 1] = c end
    for _, n in ipairs(names) do
      local ys = {}
      for i, r in ipairs(rows) do
        local v
        if n == "f" then v = r.result.f
        elseif n:sub(1, 2) == "f_" and r.result.subtasks and r.result.subtasks[n:sub(3)] then v = r.result.subtasks[n:sub(3)]
        else v = r.result.criteria and r.result.criteria[n] end
        ys[i] = v or 0 / 0
      end
      local any = false
      for _, v in ipairs(ys) do any = any or finite(v) end
      if not any then
        skipped[#skipped + 1] = n
      else
        tg.plot { file = tg.output("plots/" .. n .. ".png") or (dir .. "/plots/" .. n .. ".png"), title = n .. " against " .. d.name,
                  xlabel = d.name, ylabel = n, series = { { name = n, x = xs, y = ys, markers = true } } }
      end
    end
  elseif #dims == 2 and not info.interrupted then
    local a, b = dims[1], dims[2]
    local xa, yb = M.levels(a), M.levels(b)
    local function grid(get)
      local values = {}
      for iy = 1, #yb do values[iy] = {} end
      local k = 0
      for ix = 1, #xa do
        for iy = 1, #yb do
          k = k + 1
          values[iy][ix] = get(rows[k]) or 0 / 0
        end
      end
      return values
    end
    local ms = {}
    for _, m in ipairs(markers or {}) do
      local x, y = m.params[a.name], m.params[b.name]
      if x and y and x >= a.lo and x <= a.hi and y >= b.lo and y <= b.hi then ms[#ms + 1] = { x = x, y = y, label = m.name } end
    end
    local heat = function(name, get, label)
      local values, any = grid(get), false
      for _, row in ipairs(values) do for _, v in ipairs(row) do any = any or finite(v) end end
      if not any then
        skipped[#skipped + 1] = name
        return
      end
      tg.heatmap { file = tg.output("plots/" .. name .. ".png"), title = label .. " over " .. a.name .. " and " .. b.name,
                   xlabel = a.name, ylabel = b.name, value_label = label, x = xa, y = yb, values = values, markers = ms }
    end
    heat("heatmap_f", function(r) return r.result.f end, "global fitness f")
    -- A failed point has no criteria: its cell is NaN (drawn as missing), as in sweep.csv.
    local function criterion(name) return function(r) return r.result.criteria and r.result.criteria[name] end end
    if crit.min_distance then heat("heatmap_min_distance", criterion("min_distance"), "min distance (m)") end
    if crit.recurrence then heat("heatmap_recurrence", criterion("recurrence"), "avoidance activations") end
  end
end

-- The command line's entry: parses nothing, everything comes in opts.
function M.main(opts)
  local out = assert(tg.out_dir(), "sweep needs an output folder")
  -- Each point gives the swept parameters their values: a --set of one would be replaced.
  local swept = {}
  for _, d in ipairs(opts.grids or {}) do swept[d.name] = true end
  for _, p in ipairs(tg.param_info()) do
    if p.set and swept[p.name] then
      tg.usage_error(string.format("sweep: --set %s: %s is swept (--grid), so each point sets it; leave one of them out",
                                   p.name, p.name))
    end
  end
  opts.state = out .. "/sweep_state.json"
  local rows, info = M.run(opts)
  info.random = opts.random ~= nil
  local summary = M.write(rows, info, out, REFERENCE_SETS)
  if info.interrupted then
    io.write(string.format("sweep: interrupted after %d of %d points; results kept (--resume goes on)\n", #rows, info.total))
  end
  -- Failed points are said, and a sweep of which every point failed is a failure (its best is
  -- only the first of the zeros).
  local failed, first = 0, nil
  for _, r in ipairs(rows) do
    if r.result.failure then
      failed = failed + 1
      first = first or r.result.failure
    end
  end
  if #rows > 0 and failed == #rows then
    error(string.format("sweep: every one of the %d points failed (the first: %s); sweep.csv has each reason", #rows, first), 0)
  end
  if failed > 0 then
    io.write(string.format("sweep: %d of %d points failed (the first: %s); sweep.csv has each reason\n", failed, #rows, first))
  end
  if summary and summary.best then
    local parts = {}
    for _, d in ipairs(opts.grids) do parts[#parts + 1] = string.format("%s=%.4g", d.name, summary.best.parameters[d.name]) end
    io.write(string.format("sweep: best f = %.4f at %s%s\n", summary.best.f, table.concat(parts, " "),
                           failed > 0 and " (of the points that finished)" or ""))
  end
  return rows
end

return M
