-- The avoidance method's parameters, declared alike by the scenes that offer both methods
-- (circle_avoid, step_pole, coexistence): --set avoidance=field|damper, ds, xi.
--
--   local av = require("avoidance_options").declare()
--   tg.controller(model, { avoidance = av.method, ... })
--   ctl:avoidance { ..., ds = av.ds, xi = av.xi }
--
-- declare{ tune = true } makes ds and xi tunable parameters (twinguard optimize) when the method
-- is damper: the dampers are then tuned over their own parameters, as the field over kp, d0
-- and ybar. An episode with ds at or above d0 fails (f = 0, "ds must be ... below d0").
-- declare{ defaults = { ds = ..., xi = ... } } starts them from other values (a parameter file's);
-- M.RANGES gives their ranges.
local M = {}

M.RANGES = { ds = { 0, 0.5 }, xi = { 0.01, 2 } }

function M.declare(opts)
  opts = opts or {}
  local method = tg.param("avoidance", { default = "field", choices = { "field", "damper" },
    doc = "field: the paper's potential field (Eq. 2-4); damper: velocity dampers as hard constraints of a QP (docs/comparison.md)" })
  local tune = opts.tune == true and method == "damper"
  local defaults = opts.defaults or {}
  return {
    method = method,
    ds = tg.param("ds", { default = defaults.ds or 0.05, min = M.RANGES.ds[1], max = M.RANGES.ds[2], tune = tune,
      doc = "damper: the distance kept (m, below the avoidance's d0)" }),
    xi = tg.param("xi", { default = defaults.xi or 0.5, min = M.RANGES.xi[1], max = M.RANGES.xi[2], tune = tune,
      doc = "damper: approach speed allowed at d0 (m/s)" }),
  }
end

return M
