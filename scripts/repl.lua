-- The functions of `twinguard repl`: look at and change the scene's parameters, run episodes and
-- small sweeps, plot the last episode, reload the scene. Installed as globals by install().
local M = {}

local current = {}  -- parameter values used by run() and sweep()
local info = {}
local last
local last_result, last_sweep

local function fmt(v)
  if type(v) == "number" then return math.type(v) == "integer" and tostring(v) or string.format("%.4g", v) end
  return tostring(v)
end

local function table_print(header, rows)
  local widths = {}
  for i, h in ipairs(header) do widths[i] = #h end
  for _, r in ipairs(rows) do for i, c in ipairs(r) do widths[i] = math.max(widths[i], #c) end end
  local function line(cells)
    local out = {}
    for i, c in ipairs(cells) do out[i] = c .. string.rep(" ", widths[i] - #c) end
    print(table.concat(out, "  "))
  end
  line(header)
  local sep = {}
  for i = 1, #header do sep[i] = string.rep("-", widths[i]) end
  line(sep)
  for _, r in ipairs(rows) do line(r) end
end

local function sorted(t)
  local k = {}
  for n in pairs(t or {}) do k[#k + 1] = n end
  table.sort(k)
  return k
end

function M.install()
  info = tg.param_info()
  for _, p in ipairs(info) do current[p.name] = p.value end

  function help()
    print([[
twinguard repl: the engine (tg) and the scene are loaded. Lua statements and expressions work.
  params()                 list the scene's parameters with their current values and ranges
  set("kp_s", 2.0)         change a parameter for the next run() (type and range checked)
  run()                    run one episode with the current values; prints criteria and fitness
  run{kp_s = 2.0}          the same with some values changed for this run only
  result()                 the last episode's result table
  sweep("kp_a", 0.01, 1, 5 [, true for a log scale])   a small sweep; prints a table
  plot("last.png")         plot the last episode's curves (the scene's trace function)
  reload()                 load the scene again after editing it (parameters keep their values)
  help()                   this text
Examples: set("d0_a", 0.3); run()     sweep("kp_s", 0.5, 4, 8)]])
  end

  function params()
    local rows = {}
    for _, p in ipairs(info) do
      rows[#rows + 1] = { p.name, fmt(current[p.name]), p.min and fmt(p.min) or "", p.max and fmt(p.max) or "",
                          p.tune and "yes" or "", p.doc or "" }
    end
    table_print({ "parameter", "value", "min", "max", "tune", "doc" }, rows)
  end

  function set(name, value)
    local p
    for _, q in ipairs(info) do if q.name == name then p = q end end
    if not p then
      local names = {}
      for _, q in ipairs(info) do names[#names + 1] = q.name end
      error("no parameter '" .. tostring(name) .. "'; the scene declares: " .. table.concat(names, ", "), 2)
    end
    if p.type == "number" or p.type == "integer" then
      if type(value) ~= "number" then error(name .. " expects a number", 2) end
      if (p.min and value < p.min) or (p.max and value > p.max) then
        error(string.format("%s = %s is out of range [%s, %s]", name, fmt(value), fmt(p.min or -math.huge), fmt(p.max or math.huge)), 2)
      end
    end
    current[name] = value
    print(name .. " = " .. fmt(value))
  end

  local function numeric(overrides)
    local p = {}
    for _, q in ipairs(info) do
      if (q.type == "number" or q.type == "integer") and type(current[q.name]) == "number" then p[q.name] = current[q.name] end
    end
    for k, v in pairs(overrides or {}) do p[k] = v end
    return p
  end

  function run(overrides)
    local p = numeric(overrides)
    local r = tg.evaluate({ p })[1]
    last = p
    if r.failure then print("episode failed: " .. r.failure) end
    local rows = {}
    for _, k in ipairs(sorted(r.criteria)) do rows[#rows + 1] = { k, fmt(r.criteria[k]) } end
    for _, k in ipairs(sorted(r.subtasks)) do rows[#rows + 1] = { "f_" .. k, fmt(r.subtasks[k]) } end
    if r.xi then rows[#rows + 1] = { "xi", fmt(r.xi) } end
    rows[#rows + 1] = { "f", fmt(r.f) }
    table_print({ "criterion", "value" }, rows)
    last_result = r
  end

  -- The last episode's full result table (criteria, subtasks, f, failure).
  function result() return last_result end

  function sweep(name, lo, hi, n, log)
    local rows = require("sweep").run { grids = { { name = name, lo = lo, hi = hi, n = n or 5, log = log } }, threads = 1,
                                        progress = false, base = numeric() }
    local out = {}
    for _, r in ipairs(rows) do
      out[#out + 1] = { fmt(r.params[name]), fmt(r.result.f), r.result.failure or "" }
    end
    table_print({ name, "f", "failure" }, out)
    last_sweep = rows
  end

  function plot(file)
    file = file or "repl_last.png"
    if not last then error("run() an episode first", 2) end
    local curves = tg.trace_episode(last)
    if not curves then error("the scene gives no trace function (tg.episode's second argument)", 2) end
    tg.plot { file = file, title = "last episode", xlabel = "time (s)", series = curves }
    print("wrote " .. file)
  end

  function reload()
    TG_RELOAD = true
    print("reloading the scene")
  end
end

-- Values to carry over a reload.
function M.values() return current end
function M.restore(values)
  for k, v in pairs(values or {}) do
    for _, q in ipairs(info) do if q.name == k then current[k] = v end end
  end
end

return M
