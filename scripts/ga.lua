-- A real-valued genetic algorithm in the manner of DEAP's eaSimple: bounded genes initialised
-- uniformly, tournament selection, simulated binary crossover and polynomial mutation that keep
-- genes within their bounds, elitism through a hall of fame, a seed. Maximises f.
--
--   local ga = require("ga")
--   local result = ga.run{ genes = {{name = "kp", lo = 0, hi = 5}, ...}, evaluate = function(pop) ... end }
local common = require("evolution")
local M = {}

local function clamp(x, lo, hi) return math.max(lo, math.min(hi, x)) end

-- Simulated binary crossover (Deb & Agrawal) of two genes within [lo, hi].
local function sbx(x1, x2, lo, hi, eta)
  if math.abs(x1 - x2) < 1e-14 or hi <= lo then return x1, x2 end
  local a, b = math.min(x1, x2), math.max(x1, x2)
  local function child(beta_bound, sign)
    local u = math.random()
    local alpha = 2.0 - beta_bound ^ -(eta + 1)
    local bq
    if u <= 1.0 / alpha then bq = (u * alpha) ^ (1.0 / (eta + 1)) else bq = (1.0 / (2.0 - u * alpha)) ^ (1.0 / (eta + 1)) end
    return 0.5 * ((a + b) + sign * bq * (b - a))
  end
  local c1 = child(1.0 + 2.0 * (a - lo) / (b - a), -1)
  local c2 = child(1.0 + 2.0 * (hi - b) / (b - a), 1)
  c1, c2 = clamp(c1, lo, hi), clamp(c2, lo, hi)
  if math.random() < 0.5 then c1, c2 = c2, c1 end
  return c1, c2
end

-- Polynomial mutation (Deb) of one gene within [lo, hi].
local function poly(x, lo, hi, eta)
  if hi <= lo then return x end
  local d1, d2 = (x - lo) / (hi - lo), (hi - x) / (hi - lo)
  local u = math.random()
  local p = 1.0 / (eta + 1)
  local dq
  if u < 0.5 then
    dq = (2 * u + (1 - 2 * u) * (1 - d1) ^ (eta + 1)) ^ p - 1
  else
    dq = 1 - (2 * (1 - u) + 2 * (u - 0.5) * (1 - d2) ^ (eta + 1)) ^ p
  end
  return clamp(x + dq * (hi - lo), lo, hi)
end

local copy = common.copy

M.defaults = { population = 100, generations = 50, cxpb = 0.5, mutpb = 0.2, indpb = nil, eta_c = 15, eta_m = 20,
               tournament = 3, elite = 1, seed = 1 }

-- opts: genes, evaluate(list of {name = value}) -> results with f, population, generations,
-- cxpb, mutpb, indpb (default 1/#genes), eta_c, eta_m, tournament, elite, seed,
-- on_generation(state) (after every generation), start (a checkpoint state to resume from).
function M.run(opts)
  local o, genes = common.options("ga.run", M.defaults, opts)
  assert(o.population >= 2 and o.tournament >= 1, "ga.run: population >= 2 and tournament >= 1")
  local indpb = o.indpb or 1.0 / #genes

  local function params_of(ind) return common.params(genes, ind.genes) end
  -- Only individuals without a result (new or changed) are evaluated. Returns how many and how
  -- many of those failed, or nil when the batch was cut short (Ctrl-C, a time limit): then
  -- nothing is kept, so that the generation is evaluated again, whole, on --resume.
  local function evaluate(pop)
    local pending, idx = {}, {}
    for i, ind in ipairs(pop) do
      if not ind.result then pending[#pending + 1] = params_of(ind); idx[#idx + 1] = i end
    end
    if #pending == 0 then return 0, 0 end
    local results = common.evaluate(o.evaluate, pending)
    if not results then return nil end
    local failed = 0
    for k, i in ipairs(idx) do
      pop[i].result = results[k]
      if results[k].failure then failed = failed + 1 end
    end
    return #pending, failed
  end

  local state = o.start
  if not state then
    -- Every generation reseeds from (seed, generation): a resumed run repeats the same numbers.
    math.randomseed(o.seed, 0)
    local pop = {}
    for i = 1, o.population do
      local ind = { genes = {} }
      for k, g in ipairs(genes) do ind.genes[k] = g.lo + math.random() * (g.hi - g.lo) end
      pop[i] = ind
    end
    local n, failed = evaluate(pop)
    if not n then return { generation = -1, interrupted = true } end  -- nothing finished to keep
    -- failures: of the episodes evaluated in this generation (elitism may drop them from it).
    state = { generation = 0, population = pop, evaluations = n, failures = failed, history = {} }
    local best = pop[1]
    for _, ind in ipairs(pop) do if ind.result.f > best.result.f then best = ind end end
    state.hall = copy(best)
    if o.on_generation then o.on_generation(state, genes) end
  end

  while state.generation < o.generations do
    -- Ctrl-C: stop between generations; the last checkpoint is complete.
    if common.interrupted() then
      state.interrupted = true
      break
    end
    local gen = state.generation + 1
    math.randomseed(o.seed, gen)
    local pop = state.population
    -- Tournament selection.
    local offspring = {}
    for i = 1, #pop do
      local best
      for _ = 1, o.tournament do
        local c = pop[math.random(#pop)]
        if not best or c.result.f > best.result.f then best = c end
      end
      offspring[i] = copy(best)
    end
    -- Crossover of neighbours, then mutation (DEAP's varAnd).
    for i = 2, #offspring, 2 do
      if math.random() < o.cxpb then
        local a, b = offspring[i - 1], offspring[i]
        for k, g in ipairs(genes) do
          if math.random() < 0.5 then a.genes[k], b.genes[k] = sbx(a.genes[k], b.genes[k], g.lo, g.hi, o.eta_c) end
        end
        a.result, b.result = nil, nil
      end
    end
    for _, ind in ipairs(offspring) do
      if math.random() < o.mutpb then
        for k, g in ipairs(genes) do
          if math.random() < indpb then ind.genes[k] = poly(ind.genes[k], g.lo, g.hi, o.eta_m) end
        end
        ind.result = nil
      end
    end
    local n, failed = evaluate(offspring)
    if not n then
      state.interrupted = true  -- the last checkpoint (generation gen - 1) stays the one to resume
      break
    end
    state.evaluations = state.evaluations + n
    state.failures = failed
    -- Elitism: the hall of fame replaces the worst offspring.
    if o.elite > 0 then
      table.sort(offspring, function(a, b) return a.result.f > b.result.f end)
      for e = 1, math.min(o.elite, #offspring) do
        if state.hall.result.f > offspring[#offspring - e + 1].result.f then offspring[#offspring - e + 1] = copy(state.hall) end
      end
    end
    for _, ind in ipairs(offspring) do if ind.result.f > state.hall.result.f then state.hall = copy(ind) end end
    state.population = offspring
    state.generation = gen
    if o.on_generation then o.on_generation(state, genes) end
  end
  return state
end

M.sbx, M.poly = sbx, poly
return M
