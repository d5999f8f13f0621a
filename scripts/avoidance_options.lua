-- The avoidance method's parameters, declared alike by the scenes that offer both methods
-- (circle_avoid, step_pole, coexistence): --set avoidance=field|damper, ds, xi.
--
--   local av = require("avoidance_options").declare()
--   tg.controller(model, { avoidance = av.method, ... })
--   ctl:avoidance { ..., ds = av.ds, xi = av.xi }
local M = {}

function M.declare()
  return {
    method = tg.param("avoidance", { default = "field", choices = { "field", "damper" },
      doc = "field: the paper's potential field (Eq. 2-4); damper: velocity dampers as hard constraints of a QP (docs/comparison.md)" }),
    ds = tg.param("ds", { default = 0.05, min = 0, max = 1, doc = "damper: the distance kept (m, below the avoidance's d0)" }),
    xi = tg.param("xi", { default = 0.5, min = 0.001, max = 10, doc = "damper: approach speed allowed at d0 (m/s)" }),
  }
end

return M
