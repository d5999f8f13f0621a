-- CMA-ES, the (mu/mu_w, lambda) covariance matrix adaptation evolution strategy (Hansen's
-- tutorial, "The CMA Evolution Strategy", 2016: its default strategy parameters, rank-one and
-- rank-mu updates, cumulative step-size adaptation). The same interface and state as ga.lua, so
-- that `twinguard optimize --method cmaes` shares the fitness, the parallel batches, the
-- checkpoint and --resume with the GA. Maximises f.
--
-- Bounds by transformation: the strategy runs in unbounded coordinates u, and gene k is
-- lo + (hi - lo) * t(u_k), t the triangle wave of period 2 that folds u into [0, 1] (the
-- identity on [0, 1], a reflection beyond it). The start is the centre of the box, with
-- sigma = 0.3 of every range (Hansen's advice for a box).
--
--   local cmaes = require("cmaes")
--   local st = cmaes.run{ genes = {{name = "kp", lo = 0, hi = 5}, ...}, population = 20,
--                         generations = 50, seed = 1, evaluate = function(pop) ... end }
--
-- Generation 0 is the first batch drawn from the start distribution; each generation after it
-- is one batch and one update. Every batch draws its numbers from (seed, generation), so a
-- resumed run repeats an uninterrupted one exactly.
local common = require("evolution")
local M = {}

M.defaults = { population = nil, generations = 50, seed = 1, sigma0 = 0.3 }

-- The triangle wave of period 2: [0, 1] as it is, reflected beyond.
local function fold(u)
  local t = u % 2.0
  if t > 1.0 then t = 2.0 - t end
  return t
end
M.fold = fold

-- Eigen decomposition of the symmetric n x n matrix A (cyclic Jacobi rotations): values d and
-- the unit eigenvectors as the columns of B.
local function eigen(A, n)
  local a, B = {}, {}
  for i = 1, n do
    a[i], B[i] = {}, {}
    for j = 1, n do a[i][j], B[i][j] = A[i][j], i == j and 1.0 or 0.0 end
  end
  for _ = 1, 100 do
    local off, norm = 0.0, 0.0
    for i = 1, n do
      for j = 1, n do
        norm = norm + a[i][j] * a[i][j]
        if i ~= j then off = off + a[i][j] * a[i][j] end
      end
    end
    if off <= 1e-30 * norm then break end
    for p = 1, n - 1 do
      for q = p + 1, n do
        if a[p][q] ~= 0.0 then
          local theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q])
          local t = (theta >= 0 and 1.0 or -1.0) / (math.abs(theta) + math.sqrt(theta * theta + 1.0))
          local c = 1.0 / math.sqrt(t * t + 1.0)
          local s = t * c
          for k = 1, n do
            local akp, akq = a[k][p], a[k][q]
            a[k][p], a[k][q] = c * akp - s * akq, s * akp + c * akq
          end
          for k = 1, n do
            local apk, aqk = a[p][k], a[q][k]
            a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
          end
          for k = 1, n do
            local bkp, bkq = B[k][p], B[k][q]
            B[k][p], B[k][q] = c * bkp - s * bkq, s * bkp + c * bkq
          end
        end
      end
    end
  end
  local d = {}
  for i = 1, n do d[i] = a[i][i] end
  return d, B
end
M.eigen = eigen

-- A standard normal number from math.random (Box-Muller, one of the pair).
local function normal()
  local u1 = math.random()
  while u1 <= 0.0 do u1 = math.random() end
  return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * math.random())
end

-- The strategy's constants for n dimensions and lambda offspring.
local function constants(n, lambda)
  local mu = lambda // 2
  local w, sum = {}, 0.0
  for i = 1, mu do
    w[i] = math.log(mu + 0.5) - math.log(i)
    sum = sum + w[i]
  end
  local sq = 0.0
  for i = 1, mu do
    w[i] = w[i] / sum
    sq = sq + w[i] * w[i]
  end
  local mueff = 1.0 / sq
  local k = {}
  k.mu, k.w, k.mueff = mu, w, mueff
  k.cs = (mueff + 2.0) / (n + mueff + 5.0)
  k.ds = 1.0 + 2.0 * math.max(0.0, math.sqrt((mueff - 1.0) / (n + 1.0)) - 1.0) + k.cs
  k.cc = (4.0 + mueff / n) / (n + 4.0 + 2.0 * mueff / n)
  k.c1 = 2.0 / ((n + 1.3) ^ 2 + mueff)
  k.cmu = math.min(1.0 - k.c1, 2.0 * (mueff - 2.0 + 1.0 / mueff) / ((n + 2.0) ^ 2 + mueff))
  k.chin = math.sqrt(n) * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n))
  return k
end

-- opts: genes, evaluate(list of {name = value}) -> results with f, population (lambda; default
-- 4 + floor(3 ln n)), generations, seed, sigma0 (in units of each gene's range),
-- on_generation(state, genes) after every generation, start (a checkpoint state to resume from).
function M.run(opts)
  local o, genes = common.options("cmaes.run", M.defaults, opts)
  local n = #genes
  local lambda = o.population or (4 + math.floor(3 * math.log(n)))
  assert(lambda >= 4, "cmaes.run: a population (lambda) of at least 4")
  assert(o.sigma0 > 0, "cmaes.run: sigma0 > 0")
  local K = constants(n, lambda)

  local function genes_of(u)
    local x = {}
    for k, g in ipairs(genes) do x[k] = g.lo + (g.hi - g.lo) * fold(u[k]) end
    return x
  end
  local function params_of(x) return common.params(genes, x) end

  -- One batch drawn from the state's distribution: z, y = B D z, u = m + sigma y.
  local function sample(state, gen)
    math.randomseed(o.seed, gen)
    local d, B = eigen(state.C, n)
    for i = 1, n do d[i] = math.sqrt(math.max(d[i], 0.0)) end
    local batch = {}
    for i = 1, lambda do
      local z, y, u = {}, {}, {}
      for k = 1, n do z[k] = normal() end
      for r = 1, n do
        local s = 0.0
        for c = 1, n do s = s + B[r][c] * d[c] * z[c] end
        y[r] = s
        u[r] = state.m[r] + state.sigma * s
      end
      batch[i] = { y = y, u = u, genes = genes_of(u) }
    end
    return batch, d, B
  end

  -- Evaluates the batch; nil when it was cut short (nothing is kept, as in ga.lua).
  local function evaluate(batch)
    local pending = {}
    for i, ind in ipairs(batch) do pending[i] = params_of(ind.genes) end
    local results = common.evaluate(o.evaluate, pending)
    if not results then return nil end
    local failed = 0
    for i, ind in ipairs(batch) do
      ind.result = results[i]
      if results[i].failure then failed = failed + 1 end
    end
    return #batch, failed
  end

  -- The update from an evaluated batch (Hansen's tutorial, eqs. 39-47, c_m = 1).
  local function update(state, batch, d, B, gen)
    table.sort(batch, function(a, b) return a.result.f > b.result.f end)
    local yw = {}
    for k = 1, n do
      local s = 0.0
      for i = 1, K.mu do s = s + K.w[i] * batch[i].y[k] end
      yw[k] = s
    end
    for k = 1, n do state.m[k] = state.m[k] + state.sigma * yw[k] end
    -- C^(-1/2) y_w = B D^-1 B^T y_w
    local t = {}
    for c = 1, n do
      local s = 0.0
      for r = 1, n do s = s + B[r][c] * yw[r] end
      t[c] = d[c] > 0 and s / d[c] or 0.0
    end
    local ps_norm = 0.0
    for r = 1, n do
      local s = 0.0
      for c = 1, n do s = s + B[r][c] * t[c] end
      state.ps[r] = (1.0 - K.cs) * state.ps[r] + math.sqrt(K.cs * (2.0 - K.cs) * K.mueff) * s
      ps_norm = ps_norm + state.ps[r] * state.ps[r]
    end
    ps_norm = math.sqrt(ps_norm)
    local hsig = ps_norm / math.sqrt(1.0 - (1.0 - K.cs) ^ (2 * (gen + 1))) < (1.4 + 2.0 / (n + 1.0)) * K.chin
    for k = 1, n do
      state.pc[k] = (1.0 - K.cc) * state.pc[k] + (hsig and math.sqrt(K.cc * (2.0 - K.cc) * K.mueff) or 0.0) * yw[k]
    end
    local keep = 1.0 - K.c1 - K.cmu + (hsig and 0.0 or K.c1 * K.cc * (2.0 - K.cc))
    for r = 1, n do
      for c = r, n do
        local rank_mu = 0.0
        for i = 1, K.mu do rank_mu = rank_mu + K.w[i] * batch[i].y[r] * batch[i].y[c] end
        local v = keep * state.C[r][c] + K.c1 * state.pc[r] * state.pc[c] + K.cmu * rank_mu
        state.C[r][c], state.C[c][r] = v, v
      end
    end
    state.sigma = state.sigma * math.exp((K.cs / K.ds) * (ps_norm / K.chin - 1.0))
  end

  local function publish(state, batch)
    local pop = {}
    for i, ind in ipairs(batch) do pop[i] = { genes = ind.genes, result = ind.result } end
    state.population = pop
    for _, ind in ipairs(pop) do
      if not state.hall or ind.result.f > state.hall.result.f then state.hall = common.copy(ind) end
    end
  end

  local state = o.start
  if not state then
    state = { generation = -1, evaluations = 0, history = {}, m = {}, ps = {}, pc = {}, C = {}, sigma = o.sigma0,
              method = "cmaes" }
    for k = 1, n do
      state.m[k], state.ps[k], state.pc[k], state.C[k] = 0.5, 0.0, 0.0, {}
      for c = 1, n do state.C[k][c] = k == c and 1.0 or 0.0 end
    end
  end
  while state.generation < o.generations do
    if common.interrupted() then
      state.interrupted = true
      break
    end
    local gen = state.generation + 1
    local batch, d, B = sample(state, gen)
    local count, failed = evaluate(batch)
    if not count then
      if state.generation < 0 then return { generation = -1, interrupted = true } end
      state.interrupted = true
      break
    end
    state.evaluations = state.evaluations + count
    state.failures = failed
    publish(state, batch)
    update(state, batch, d, B, gen)
    state.generation = gen
    if o.on_generation then o.on_generation(state, genes) end
  end
  return state
end

return M
