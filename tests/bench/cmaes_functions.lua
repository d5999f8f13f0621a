-- Our CMA-ES (scripts/cmaes.lua) on sphere, Rosenbrock and Rastrigin in 9 dimensions: the
-- evaluations each seed needs to reach a target, for tests/bench/cmaes_check.sh to set beside
-- Debian's python3-cmaes on the same problems, starts, step sizes and populations.
--
--   twinguard run tests/bench/cmaes_functions.lua --set fn=sphere --set seeds=10 --quiet
local cmaes = require("cmaes")
local fn = tg.param("fn", { default = "sphere", choices = { "sphere", "rosenbrock", "rastrigin" }, doc = "test function" })
local seeds = tg.param("seeds", { default = 10, min = 1, max = 1000, doc = "seeds to run" })
local lambda = tg.param("lambda", { default = 10, min = 4, max = 10000, doc = "population" })
local budget = tg.param("budget", { default = 100000, min = 100, max = 10000000, doc = "evaluations at most" })
local F = {
  sphere = function(x) local s = 0; for i = 1, #x do s = s + x[i] ^ 2 end return s end,
  rosenbrock = function(x)
    local s = 0
    for i = 1, #x - 1 do s = s + 100 * (x[i + 1] - x[i] ^ 2) ^ 2 + (1 - x[i]) ^ 2 end
    return s
  end,
  rastrigin = function(x)
    local s = 10 * #x
    for i = 1, #x do s = s + x[i] ^ 2 - 10 * math.cos(2 * math.pi * x[i]) end
    return s
  end,
}
-- Targets: 1e-8 on the unimodal ones; Rastrigin's global minimum 0 is not reached from every
-- start by either implementation, so its target is the basin of the best local minima (f < 10).
local target = fn == "rastrigin" and 10.0 or 1e-8
local lo, hi = -5.0, 5.0  -- the box: the start is its centre (0), sigma0 0.3 of its width (3)
local genes = {}
for i = 1, 9 do genes[i] = { name = "x" .. i, lo = lo, hi = hi } end
-- The box is shifted so that its centre is not the optimum: x' = x - 1.
local counts = {}
for seed = 1, seeds do
  local evals, reached = 0, nil
  cmaes.run {
    genes = genes, population = lambda, generations = budget // lambda, seed = seed,
    evaluate = function(pop)
      local out = {}
      for i, p in ipairs(pop) do
        local x = {}
        for k = 1, 9 do x[k] = p["x" .. k] - 1.0 end
        local v = F[fn](x)
        evals = evals + 1
        if not reached and v < target then reached = evals end
        out[i] = { f = -v }
      end
      if reached then
        for i = 1, #out do out[i].interrupted = true end  -- stop the run here
      end
      return out
    end,
  }
  counts[#counts + 1] = reached or -1
end
print("ours " .. fn .. " " .. table.concat(counts, " "))
