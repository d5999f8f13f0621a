-- `twinguard optimize SCENE`: the GA of scripts/ga.lua (or, with --method cmaes, the CMA-ES of
-- scripts/cmaes.lua) over the scene's tunable parameters (declared with
-- tg.param{..., tune = true}), each individual an episode of the scene (tg.episode), evaluated in
-- parallel (tg.evaluate). Writes, after every generation, ga.csv (cmaes.csv), best.json and
-- checkpoint.json (data, from which --resume continues: a generation cut short by Ctrl-C or a
-- time limit is not kept, and is evaluated again, whole, on --resume, so the resumed files equal
-- an uninterrupted run's); at the end table2.md/json (the scene's reference sets against the
-- GA's best) and plots of the run.
local ser = require("serialize")
local M = {}

local function fmt_time(s)
  if s >= 3600 then return string.format("%dh%02dm", s // 3600, (s % 3600) // 60) end
  if s >= 60 then return string.format("%dm%02ds", s // 60, math.floor(s % 60)) end
  return string.format("%.0fs", s)
end

local function stats(values)
  local lo, hi, sum = math.huge, -math.huge, 0
  for _, v in ipairs(values) do lo, hi, sum = math.min(lo, v), math.max(hi, v), sum + v end
  return lo, sum / #values, hi
end

-- A checkpoint's state is what the run it resumes would have had: whole counts, a population
-- of --population individuals whose genes are the scene's tunable parameters within their
-- bounds and whose fitness is a number (and CMA-ES's mean, paths, covariance and step size);
-- anything else is an error naming the file, not a run that goes on from nonsense.
local function check_state(state, genes, opts, method, file)
  local function bad(what)
    error(string.format("--resume: %s: %s (the checkpoint is damaged or was edited: start a new --out)", file, what), 0)
  end
  local function whole(v, what, least)
    local k = type(v) == "number" and math.tointeger(v) or nil
    if not k or k < least then bad(string.format("%s is %s, not a whole number >= %d", what, tostring(v), least)) end
    return k
  end
  local function finite(v) return type(v) == "number" and v == v and v > -math.huge and v < math.huge end
  local function individual(ind, what)
    if type(ind) ~= "table" or type(ind.genes) ~= "table" or type(ind.result) ~= "table" then
      bad(what .. " is not an individual {genes, result}")
    end
    if #ind.genes ~= #genes then bad(string.format("%s has %d genes, the scene tunes %d", what, #ind.genes, #genes)) end
    for k, g in ipairs(genes) do
      local v = ind.genes[k]
      local slack = 1e-9 * math.max(1, g.hi - g.lo)
      if not finite(v) or v < g.lo - slack or v > g.hi + slack then
        bad(string.format("%s's %s is %s, outside its bounds [%g, %g]", what, g.name, tostring(v), g.lo, g.hi))
      end
    end
    if not finite(ind.result.f) then bad(what .. "'s fitness f is " .. tostring(ind.result.f) .. ", not a number") end
  end
  state.generation = whole(state.generation, "the generation", 0)
  if state.generation > opts.generations then
    -- A run asked to stop before where it already is: a bad command line, not a damaged file.
    tg.usage_error(string.format("--resume: %s is at generation %d: --generations must be %d or more, got %d", file,
                                 state.generation, state.generation, opts.generations))
  end
  state.evaluations = whole(state.evaluations, "the count of evaluations", 0)
  if type(state.population) ~= "table" or #state.population ~= opts.population then
    bad(string.format("its population has %s individuals, not --population %d",
                      type(state.population) == "table" and tostring(#state.population) or "no", opts.population))
  end
  for i, ind in ipairs(state.population) do individual(ind, "individual " .. i) end
  individual(state.hall, "the best (hall)")
  if type(state.history) ~= "table" then bad("it has no history (the rows of " .. (method == "cmaes" and "cmaes" or "ga") .. ".csv)") end
  if method == "cmaes" then
    local n = #genes
    for _, key in ipairs { "m", "ps", "pc" } do
      local v = state[key]
      if type(v) ~= "table" or #v ~= n then bad(string.format("CMA-ES's %s is not a list of %d numbers", key, n)) end
      for k = 1, n do if not finite(v[k]) then bad(string.format("CMA-ES's %s[%d] is %s", key, k, tostring(v[k]))) end end
    end
    if type(state.C) ~= "table" or #state.C ~= n then bad(string.format("CMA-ES's covariance C is not %d x %d", n, n)) end
    for r = 1, n do
      if type(state.C[r]) ~= "table" or #state.C[r] ~= n then bad(string.format("CMA-ES's covariance C is not %d x %d", n, n)) end
      for c = 1, n do if not finite(state.C[r][c]) then bad(string.format("CMA-ES's C[%d][%d] is %s", r, c, tostring(state.C[r][c]))) end end
    end
    if not finite(state.sigma) or state.sigma <= 0 then bad("CMA-ES's step size sigma is " .. tostring(state.sigma)) end
  end
end

function M.main(opts)
  local out = assert(tg.out_dir(), "optimize needs an output folder")
  local method = opts.method or "ga"
  local algorithm = require(method == "cmaes" and "cmaes" or "ga")
  local label = method == "cmaes" and "CMA-ES" or "GA"
  local csv_name = method == "cmaes" and "cmaes.csv" or "ga.csv"
  local genes = {}
  for _, p in ipairs(tg.param_info()) do
    if p.tune then
      -- The optimizer gives every tunable parameter its value: a --set of one would be replaced.
      if p.set then
        tg.usage_error(string.format("optimize: --set %s: %s is tuned (tune = true), so the optimizer sets it in every " ..
                                     "episode; leave it out", p.name, p.name))
      end
      assert(p.min and p.max, "tunable parameter " .. p.name .. " needs min and max")
      genes[#genes + 1] = { name = p.name, lo = p.min, hi = p.max }
    end
  end
  assert(#genes > 0, "the scene declares no tunable parameters (tg.param{..., tune = true})")
  local subtask_names = {}
  local start
  local checkpoint = out .. "/checkpoint.json"
  -- params: the value of every parameter not tuned (its default or --set), which with the genes
  -- make the fitness function; a resume with other values would join two functions in one run.
  local run_options = { population = opts.population, seed = opts.seed, genes = {}, method = method, params = {} }
  for i, g in ipairs(genes) do run_options.genes[i] = g.name end
  local fixed = {}
  for _, p in ipairs(tg.param_info()) do
    if not p.tune then
      run_options.params[p.name] = p.value
      fixed[#fixed + 1] = p
    end
  end
  if opts.resume then
    local ok, saved = pcall(tg.read_json, checkpoint)
    if not ok then
      tg.usage_error("--resume: no checkpoint.json in " .. out .. " (" .. tostring(saved) .. "); a checkpoint.lua from an " ..
                     "earlier version is code, not data, and is not read: start a new run")
    end
    if type(saved) ~= "table" or type(saved.state) ~= "table" or type(saved.options) ~= "table" then
      error("--resume: " .. checkpoint .. " is not a twinguard optimize checkpoint", 0)
    end
    local so = saved.options
    local saved_method = so.method or "ga"  -- checkpoints from before --method are the GA's
    if so.population ~= opts.population or so.seed ~= opts.seed or saved_method ~= method or
        table.concat(so.genes or {}, ",") ~= table.concat(run_options.genes, ",") then
      -- Options other than the checkpoint's: a bad command line.
      tg.usage_error(string.format("--resume: the checkpoint in %s is of --method %s --population %s --seed %s over %s; " ..
                                   "resume with those (--generations may change), or start a new --out", out, saved_method,
                                   tostring(math.tointeger(so.population) or so.population),
                                   tostring(math.tointeger(so.seed) or so.seed),
                                   table.concat(so.genes or {}, ", ")))
    end
    -- The same values of the parameters not tuned (a checkpoint from before they were recorded
    -- holds none, and is not checked), or the generations to come would score another function.
    if type(so.params) == "table" then
      local function text(v) return type(v) == "string" and "'" .. v .. "'" or tostring(math.tointeger(v) or v) end
      local differ = {}
      for _, p in ipairs(fixed) do
        if so.params[p.name] ~= p.value then differ[#differ + 1] = p end  -- 10 == 10.0: JSON's numbers are floats
      end
      for name in pairs(so.params) do
        local declared = false
        for _, p in ipairs(fixed) do declared = declared or p.name == name end
        if not declared then differ[#differ + 1] = { name = name, gone = true } end
      end
      if #differ > 0 then
        local parts = {}
        for _, p in ipairs(differ) do
          if p.gone then
            parts[#parts + 1] = string.format("%s = %s, which the scene no longer declares", p.name, text(so.params[p.name]))
          else
            parts[#parts + 1] = string.format("%s = %s, not %s (%s)", p.name, text(so.params[p.name]), text(p.value),
                                              p.set and "--set " .. p.name .. "=" .. tostring(p.value) or "its default")
          end
        end
        tg.usage_error(string.format("--resume: the checkpoint in %s was run with %s: resume with the checkpoint's values " ..
                                     "(the same --set), or start a new --out", out, table.concat(parts, "; ")))
      end
    end
    start = saved.state
    check_state(start, genes, opts, method, checkpoint)
    io.write(string.format("twinguard: resuming at generation %d of %d\n", start.generation, opts.generations))
  end
  local t0 = os.clock()
  local wall0 = tg.wall_time()
  local evals_at_start = start and start.evaluations or 0
  -- Where the time-left estimate's mean starts (the state table itself moves on): a fresh run's
  -- generation 0, the first population, is all evaluated and left out.
  local gen_from, evals_from = start and start.generation or 0, start and start.evaluations or opts.population

  local function on_generation(state, genes_)
    local pop = state.population
    local f = {}
    for i, ind in ipairs(pop) do f[i] = ind.result.f end
    local row = { generation = state.generation, evaluations = state.evaluations }
    row.f_min, row.f_mean, row.f_max = stats(f)
    if #subtask_names == 0 and pop[1].result.subtasks then
      for k in pairs(pop[1].result.subtasks) do subtask_names[#subtask_names + 1] = k end
      table.sort(subtask_names)
    end
    for _, s in ipairs(subtask_names) do
      local v = {}
      for i, ind in ipairs(pop) do v[i] = ind.result.subtasks and ind.result.subtasks[s] or 0 end
      row[s .. "_min"], row[s .. "_mean"], row[s .. "_max"] = stats(v)
    end
    -- The episodes of this generation that failed (of those evaluated in it: an individual
    -- carried over is not counted again, a failed one that elitism dropped still is).
    row.failures = state.failures or 0
    row.best_f = state.hall.result.f
    for k, g in ipairs(genes_) do row["best_" .. g.name] = state.hall.genes[k] end
    state.history[state.generation + 1] = row
    -- ga.csv (cmaes.csv) from the whole history (rewritten, never appended to).
    local cols = { "generation", "evaluations", "f_min", "f_mean", "f_max" }
    for _, s in ipairs(subtask_names) do for _, a in ipairs { "_min", "_mean", "_max" } do cols[#cols + 1] = s .. a end end
    cols[#cols + 1] = "failures"
    cols[#cols + 1] = "best_f"
    for _, g in ipairs(genes_) do cols[#cols + 1] = "best_" .. g.name end
    local lines = { ser.csv_row(cols) }
    for _, r in ipairs(state.history) do
      local cells = {}
      for i, c in ipairs(cols) do cells[i] = r[c] ~= nil and string.format("%.10g", r[c]) or "" end
      lines[#lines + 1] = table.concat(cells, ",")
    end
    ser.write(out .. "/" .. csv_name, table.concat(lines, "\n") .. "\n")
    -- best.json: what the best scored, without the episode's wall time (the file repeats exactly);
    -- generation: the last one run; found_at_generation: the first whose batch scored the best
    -- (the hall changes only for a strictly higher f, so the first row of the history with its
    -- best_f, which a resumed run rebuilds as it was).
    local result = {}
    for k, v in pairs(state.hall.result) do if k ~= "wall_s" then result[k] = v end end
    local found_at = state.generation
    for _, r in ipairs(state.history) do
      if r.best_f == state.hall.result.f then
        found_at = r.generation
        break
      end
    end
    local best = { f = state.hall.result.f, generation = state.generation, found_at_generation = found_at, parameters = {},
                   result = result }
    for k, g in ipairs(genes_) do best.parameters[g.name] = state.hall.genes[k] end
    ser.write(out .. "/best.json", ser.json(best) .. "\n")
    ser.write(checkpoint, ser.json({ options = run_options, state = state }) .. "\n")
    local elapsed = tg.wall_time() - wall0
    local done = state.evaluations - evals_at_start
    local rate = elapsed > 0 and done / elapsed or 0
    -- What is left, at the evaluations per generation so far (the GA evaluates only the
    -- individuals crossover or mutation changed, about 60 % at its defaults; CMA-ES all).
    local per_generation = state.generation > gen_from and (state.evaluations - evals_from) / (state.generation - gen_from)
                           or opts.population
    local left = (opts.generations - state.generation) * per_generation
    io.write(string.format("gen %3d/%d  best %.4f  mean %.4f  %.1f eval/s  left %s\n", state.generation,
                           opts.generations, row.f_max, row.f_mean, rate, rate > 0 and fmt_time(left / rate) or "?"))
    io.flush()
  end

  -- The first batch's episodes say which parameters they read: a gene none of them read is one
  -- whose value changes nothing (the scene takes it when it loads), which the run says once.
  local checked = false
  local function evaluate_checked(pop)
    local results = tg.evaluate(pop, { threads = opts.threads })
    if not checked then
      local names = {}
      for i, g in ipairs(genes) do names[i] = g.name end
      local sweep = require("sweep")
      local unread, finished = sweep.unread(names, results)
      checked = finished > 0
      if #unread > 0 then
        io.write(string.format("optimize: warning: the episode read %s in none of the first %d evaluations: the search " ..
                               "varies them but they change nothing (the scene takes them once when it loads, not from " ..
                               "the episode's parameters)\n", table.concat(unread, ", "), finished))
      end
      -- A first batch that scored 0 throughout gives the search nothing to go on: say which
      -- criteria no episode measured (NaN: an episode too short to measure them).
      local all_zero, finite = finished > 0, {}
      local names_seen = {}
      for _, r in ipairs(results) do
        if not r.failure then
          all_zero = all_zero and r.f == 0
          for k, v in pairs(r.criteria or {}) do
            names_seen[k] = true
            if sweep.finite(v) then finite[k] = true end
          end
        end
      end
      if all_zero then
        local never = {}
        for k in pairs(names_seen) do if not finite[k] then never[#never + 1] = k end end
        table.sort(never)
        io.write(string.format("optimize: warning: every one of the first %d evaluations scored f = 0%s: the fitness cannot " ..
                               "tell the individuals apart\n", finished,
                               #never > 0 and " (not measured in any: " .. table.concat(never, ", ") ..
                                 "; are the episodes long enough?)" or ""))
      end
    end
    return results
  end
  local state = algorithm.run {
    genes = genes, population = opts.population, generations = opts.generations, seed = opts.seed, start = start,
    evaluate = evaluate_checked,
    on_generation = on_generation,
  }
  local _ = t0
  if state.interrupted then
    if state.generation < 0 then
      io.write("twinguard: interrupted before the first generation was complete: nothing to resume\n")
    else
      io.write(string.format("twinguard: interrupted; generation %d is the last complete one (checkpoint.json): --resume goes on\n",
                             state.generation))
    end
    return
  end

  -- Table 2: the scene's reference sets and the GA's best, evaluated in this scenario.
  local sets = {}
  for _, s in ipairs(REFERENCE_SETS or {}) do sets[#sets + 1] = s end
  local best = {}
  for k, g in ipairs(genes) do best[g.name] = state.hall.genes[k] end
  sets[#sets + 1] = { name = label .. " optimized (this run)", params = best }
  local pops = {}
  for i, s in ipairs(sets) do pops[i] = s.params end
  local results = tg.evaluate(pops, { threads = opts.threads })
  for _, r in ipairs(results) do
    if r.interrupted then
      io.write("twinguard: interrupted while evaluating Table 2; the " .. label ..
               " is complete (checkpoint.json): --resume writes Table 2\n")
      return
    end
  end
  local header = { "set" }
  for _, n in ipairs(subtask_names) do header[#header + 1] = n end
  header[#header + 1] = "f"
  for _, g in ipairs(genes) do header[#header + 1] = g.name end
  local rows, json = {}, {}
  for i, s in ipairs(sets) do
    local r = results[i]
    local cells = { s.name }
    for _, n in ipairs(subtask_names) do cells[#cells + 1] = string.format("%.4f", r.subtasks and r.subtasks[n] or 0) end
    cells[#cells + 1] = string.format("%.4f", r.f)
    -- A gene a reference set does not name (e.g. the dampers' ds, xi) ran at its --set value.
    for _, g in ipairs(genes) do cells[#cells + 1] = string.format("%.3f", s.params[g.name] or tg.params()[g.name]) end
    rows[i] = cells
    json[i] = { name = s.name, parameters = s.params, result = r }
  end
  local md = tg.markdown()
  md:table(header, rows)
  md:write(out .. "/table2.md")
  ser.write(out .. "/table2.json", ser.json(json) .. "\n")
  io.write(md:text())

  -- Plots: fitness per generation, the task weights of the best, the best's trace.
  local gx, fmax, fmean, ws, wk = {}, {}, {}, {}, {}
  for i, r in ipairs(state.history) do
    gx[i], fmax[i], fmean[i] = r.generation, r.f_max, r.f_mean
    ws[i], wk[i] = r.best_w_s or 0, r.best_w_k or 0
  end
  local series = { { name = "best f", x = gx, y = fmax, markers = true }, { name = "mean f", x = gx, y = fmean } }
  for _, n in ipairs(subtask_names) do
    local y = {}
    for i, r in ipairs(state.history) do y[i] = r[n .. "_max"] end
    series[#series + 1] = { name = "best f_" .. n, x = gx, y = y }
  end
  tg.plot { file = tg.output("plots/fitness.png"), title = "Fitness per generation", xlabel = "generation",
            ylabel = "fitness", series = series }
  tg.plot { file = tg.output("plots/weights.png"), title = "Task weights of the best individual",
            xlabel = "generation", ylabel = "weight",
            series = { { name = "w_s (step)", x = gx, y = ws, markers = true }, { name = "w_k (keep)", x = gx, y = wk, markers = true } } }
  if tg.trace_episode then
    local curves = {}
    for i, s in ipairs(sets) do
      local tr = tg.trace_episode(s.params)
      if tr then for _, c in ipairs(tr) do curves[#curves + 1] = { name = c.name .. " (" .. s.name .. ")", x = c.x, y = c.y } end end
      local _ = i
    end
    if #curves > 0 then
      tg.plot { file = tg.output("plots/step_response.png"), title = "Step responses of the parameter sets",
                xlabel = "time (s)", ylabel = "x (m)", series = curves }
    end
  end
  return state
end

return M
