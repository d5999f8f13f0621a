-- A parameter file (--set params_file=FILE): a JSON object whose 'parameters' table gives
-- controller parameters by name, as twinguard optimize writes best.json and the dashboard
-- exports params.json.
--
--   local pf = require("params_file")
--   local values = pf.read(path, { kp_a = { 0.001, 2 }, ds = { 0, 0.5 }, ... }, { required = { "kp_a" } })
--
-- Every name in the file must be one the scene reads from it (a misspelt or foreign name is an
-- error that lists the valid ones, not a value silently left at its default), every value a
-- finite number within the parameter's range, and the names in opts.required must be there.
local M = {}

local function sorted_names(known)
  local names = {}
  for k in pairs(known) do names[#names + 1] = k end
  table.sort(names)
  return names
end

function M.read(path, known, opts)
  opts = opts or {}
  -- A null (what JSON writers make of a NaN) is read as a value, which the checks below refuse,
  -- not as a name the file leaves out.
  local NULL = {}
  local doc = tg.read_json(path, { null = NULL })
  if type(doc) ~= "table" or doc == NULL or type(doc.parameters) ~= "table" or doc.parameters == NULL then
    error(path .. ": expected an object with a 'parameters' table (as twinguard optimize writes best.json)", 0)
  end
  local values = {}
  for k, v in pairs(doc.parameters) do
    if type(k) ~= "string" then
      error(path .. ": 'parameters' must be an object of names, not a list", 0)
    end
    local range = known[k]
    if range == nil then
      error(path .. ": parameters." .. k .. " is not a parameter this scene reads from a file; it reads: " ..
            table.concat(sorted_names(known), ", "), 0)
    end
    if type(v) ~= "number" or v ~= v or v == math.huge or v == -math.huge then
      error(path .. ": parameters." .. k .. " is not a finite number" .. (v == NULL and " (it is null)" or ""), 0)
    end
    if v < range[1] or v > range[2] then
      error(string.format("%s: parameters.%s = %.10g is outside the parameter's range [%.10g, %.10g]",
                          path, k, v, range[1], range[2]), 0)
    end
    values[k] = v
  end
  for _, k in ipairs(opts.required or {}) do
    if values[k] == nil then error(path .. ": parameters." .. k .. " is missing or not a number", 0) end
  end
  return values
end

return M
