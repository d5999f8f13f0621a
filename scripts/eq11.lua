-- The nine controller parameters of the paper's Eq. 11 (the genes of its GA), for the scenes
-- that tune them (step_pole, coexistence): their names in order, their ranges, what each one
-- is, and the paper's manual set (Table 2).
--
--   local eq11 = require("eq11")
--   for _, k in ipairs(eq11.NAMES) do ... eq11.RANGES[k][1], eq11.RANGES[k][2], eq11.DOCS[k] ... end
--   local set = eq11.manual()  -- a new table: the caller may change it
local M = {}

M.NAMES = { "kp_s", "w_s", "ybar_s", "kp_k", "w_k", "ybar_k", "kp_a", "d0_a", "ybar_a" }

M.RANGES = {
  kp_s = { 0.001, 5 }, w_s = { 0, 1 }, ybar_s = { 0.01, 1 },
  kp_k = { 0.001, 5 }, w_k = { 0, 1 }, ybar_k = { 0.01, 1 },
  kp_a = { 0.001, 2 }, d0_a = { 0.05, 1 }, ybar_a = { 0.01, 1 },
}

M.DOCS = {
  kp_s = "Step: gain (1/s)", w_s = "Step: task weight", ybar_s = "Step: saturation",
  kp_k = "Keep: gain (1/s)", w_k = "Keep: task weight", ybar_k = "Keep: saturation",
  kp_a = "Avoid: gain (m/s)", d0_a = "Avoid: influence distance (m)", ybar_a = "Avoid: saturation (m/s)",
}

local MANUAL = { kp_s = 1.5, w_s = 1.0, ybar_s = 0.2, kp_k = 2.5, w_k = 1.0, ybar_k = 0.2, kp_a = 0.1, d0_a = 0.5, ybar_a = 0.5 }

-- The paper's manual set, as a new table.
function M.manual()
  local copy = {}
  for k, v in pairs(MANUAL) do copy[k] = v end
  return copy
end

-- The ranges a parameter file may give values in: the nine, and `more` (a name -> { min, max }
-- table: the dampers' ds and xi, avoidance_options.RANGES).
function M.file_ranges(more)
  local ranges = {}
  for k, r in pairs(M.RANGES) do ranges[k] = r end
  for k, r in pairs(more or {}) do ranges[k] = r end
  return ranges
end

return M
