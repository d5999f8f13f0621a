-- The functions of `twinguard repl`: look at and change the scene's parameters, run episodes and
-- small sweeps, plot the last episode, reload the scene. Installed as globals by install().
--
-- What run() can change: the episode gets a table of the scene's numbers, integers and booleans
-- (tg.evaluate carries no strings), and a scene reads some parameters only once, when it loads
-- (a string such as avoidance or mode, which builds the controller or the cell, and often a
-- duration or a flag kept in a local). set() of such a parameter (a string; a number or boolean
-- that the last episode did not read, its params_read) reloads the scene with it, as --set NAME=
-- VALUE would load it; a number or boolean that an episode ignored is said after that run and
-- set back to the loaded value.
local M = {}

local load_sets = {}  -- name -> value: what the scene was loaded with (--set), kept over reloads

local current = {}  -- parameter values used by run() and sweep()
local info = {}
local by_name = {}
local reads     -- the names the last finished episode read from its table (nil before one)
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
    print((table.concat(out, "  "):gsub("%s+$", "")))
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

local function names_of(list)
  local out = {}
  for _, n in ipairs(list) do out[#out + 1] = n end
  return table.concat(out, ", ")
end

-- The choices of a string parameter, when tg.param_info gives them.
local function choices_of(p)
  return (type(p.choices) == "table" and #p.choices > 0) and p.choices or nil
end

local function per_episode(p) return p.type == "number" or p.type == "integer" or p.type == "boolean" end

-- Why `value` cannot be given to parameter `name` (nil when it can): the checks of --set (type,
-- range, whole number, choices) and whether run() can change it at all.
local function refusal(name, value)
  local p = by_name[name]
  if not p then
    local names = {}
    for _, q in ipairs(info) do names[#names + 1] = q.name end
    return "no parameter '" .. tostring(name) .. "'; the scene declares: " .. table.concat(names, ", ")
  end
  if p.type == "number" or p.type == "integer" then
    if type(value) ~= "number" then return string.format("%s expects a number, got %s", name, fmt(value)) end
    if value ~= value or value == math.huge or value == -math.huge then return name .. " must be finite" end
    if p.type == "integer" and value ~= math.floor(value) then
      return string.format("%s expects a whole number, got %s", name, fmt(value))
    end
    if (p.min and value < p.min) or (p.max and value > p.max) then
      return string.format("%s = %s is out of range [%s, %s]", name, fmt(value), fmt(p.min or -math.huge), fmt(p.max or math.huge))
    end
  elseif p.type == "boolean" then
    if type(value) ~= "boolean" then return string.format("%s expects true or false, got %s", name, fmt(value)) end
  else
    local choices = choices_of(p)
    if type(value) ~= "string" then
      return string.format("%s expects %s, got %s", name,
                           choices and "one of: " .. names_of(choices) or "a string", fmt(value))
    end
    if value:find("[\r\n]") then return string.format("%s: a value with a line break cannot be given as --set", name) end
    if choices then
      local known = false
      for _, c in ipairs(choices) do known = known or c == value end
      if not known then return string.format("%s = '%s' is not one of: %s", name, value, names_of(choices)) end
    end
    return nil
  end
  return nil
end

-- Whether the scene takes `name` only when it loads: a string, or a value the last episode did
-- not read.
local function at_load(name)
  local p = by_name[name]
  return not per_episode(p) or (reads ~= nil and not reads[name])
end

-- After episodes: the values set that they did not read go back to what the scene loaded with,
-- and are said (they changed nothing).
local function note_unread(results)
  local read, finished = {}, false
  for _, r in ipairs(results) do
    if not r.failure and r.params_read then
      finished = true
      for _, n in ipairs(r.params_read) do read[n] = true end
    end
  end
  if not finished then return end
  reads = read
  local ignored = {}
  for _, p in ipairs(info) do
    if per_episode(p) and not read[p.name] and current[p.name] ~= p.value then
      ignored[#ignored + 1] = string.format("%s = %s (set %s)", p.name, fmt(p.value), fmt(current[p.name]))
      current[p.name] = p.value
    end
  end
  if #ignored > 0 then
    print("note: the episode did not read " .. table.concat(ignored, ", ") .. ": the scene reads " ..
          (#ignored > 1 and "them" or "it") .. " once when it loads, so this used the loaded value" ..
          (#ignored > 1 and "s" or "") .. ", which params() shows again; --set on the command line changes " ..
          (#ignored > 1 and "them" or "it"))
  end
end

function M.install()
  info = tg.param_info()
  by_name = {}
  for _, p in ipairs(info) do
    current[p.name] = p.value
    by_name[p.name] = p
  end

  function help()
    print([[
twinguard repl: the engine (tg) and the scene are loaded. Lua statements and expressions work.
  params()                 list the scene's parameters with their current values, ranges and choices
  set("kp_s", 2.0)         change a parameter for the next run() (type, range and choices checked)
  run()                    run one episode with the current values; prints criteria and fitness
  run{kp_s = 2.0}          the same with some values changed for this run only (checked alike)
  result()                 the last episode's result table
  sweep("kp_a", 0.01, 1, 5 [, true for a log scale])   a small sweep; prints a table
  plot("last.png")         plot the last episode's curves (the scene's trace function)
  reload()                 load the scene again after editing it (numbers and booleans keep their values)
  help()                   this text
run() changes what the episode reads from its parameters: numbers and booleans. A value the scene
reads when it loads (a string such as avoidance or mode; a number the last episode did not read)
is set by loading the scene again with it, as --set would; run{...} refuses one; a value an
episode did not read is said after that run and set back.
Examples: set("d0_a", 0.3); run()     sweep("kp_s", 0.5, 4, 8)]])
  end

  function params()
    local rows = {}
    for _, p in ipairs(info) do
      local choices = choices_of(p)
      local per_run = ""
      if not per_episode(p) then per_run = "no"
      elseif reads then per_run = reads[p.name] and "yes" or "no" end
      rows[#rows + 1] = { p.name, fmt(current[p.name]), p.min and fmt(p.min) or "", p.max and fmt(p.max) or "",
                          choices and names_of(choices) or "", p.tune and "yes" or "", per_run, p.doc or "" }
    end
    table_print({ "parameter", "value", "min", "max", "choices", "tune", "run()", "doc" }, rows)
  end

  function set(name, value)
    local why = refusal(name, value)
    if why then error(why, 2) end
    if at_load(name) and value ~= by_name[name].value then
      -- Read when the scene loads: load it again with the value, as --set would.
      load_sets[name] = value
      TG_RELOAD = true
      print(string.format("%s = %s: the scene reads it when it loads, so it is loaded again with --set %s=%s",
                          name, fmt(value), name, tostring(value)))
      return
    end
    if load_sets[name] ~= nil then load_sets[name] = value end  -- a load set asked for on this line is undone
    current[name] = value
    print(name .. " = " .. fmt(value))
  end

  -- The episode's table: the current numbers, integers and booleans, with `overrides` over them.
  local function episode_params(overrides)
    local p = {}
    for _, q in ipairs(info) do
      if per_episode(q) and current[q.name] ~= nil then p[q.name] = current[q.name] end
    end
    for _, k in ipairs(sorted(overrides)) do
      local why = refusal(k, overrides[k])
      if why then error(why, 3) end
      if at_load(k) and overrides[k] ~= by_name[k].value then
        error(string.format("%s is read when the scene loads, not by the episode: set(%q, %s) loads the scene with it",
                            k, k, type(overrides[k]) == "string" and string.format("%q", overrides[k]) or fmt(overrides[k])), 3)
      end
      if per_episode(by_name[k]) then p[k] = overrides[k] end
    end
    return p
  end

  local function loaded()
    if TG_RELOAD then error("the scene is loaded again after this line (set() of a value it reads when it loads): run on the next line", 3) end
  end

  function run(overrides)
    loaded()
    if overrides ~= nil and type(overrides) ~= "table" then error("run takes a table of values, e.g. run{kp_s = 2}", 2) end
    local p = episode_params(overrides)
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
    -- A value of this run only (run{...}) that the episode did not read is said too.
    local unread = {}
    if not r.failure and r.params_read then
      local read = {}
      for _, n in ipairs(r.params_read) do read[n] = true end
      for _, k in ipairs(sorted(overrides)) do
        if not read[k] and overrides[k] ~= by_name[k].value then unread[#unread + 1] = k end
      end
    end
    note_unread({ r })
    if #unread > 0 then
      print("note: the episode did not read " .. table.concat(unread, ", ") .. " of run{...}: the scene reads " ..
            (#unread > 1 and "them" or "it") .. " once when it loads, so this run used the loaded value" ..
            (#unread > 1 and "s" or ""))
    end
  end

  -- The last episode's full result table (criteria, subtasks, f, failure, params_read).
  function result() return last_result end

  function sweep(name, lo, hi, n, log)
    loaded()
    local rows = require("sweep").run { grids = { { name = name, lo = lo, hi = hi, n = n or 5, log = log } }, threads = 1,
                                        progress = false, base = episode_params() }
    local out, results = {}, {}
    for i, r in ipairs(rows) do
      out[#out + 1] = { fmt(r.params[name]), fmt(r.result.f), r.result.failure or "" }
      results[i] = r.result
    end
    table_print({ name, "f", "failure" }, out)
    note_unread(results)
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

-- The values the scene is loaded with (--set NAME=VALUE), one per line, for the next load.
function M.load_sets()
  local out = {}
  for _, k in ipairs(sorted(load_sets)) do
    local v = load_sets[k]
    out[#out + 1] = k .. "=" .. (math.type(v) == "float" and string.format("%.17g", v) or tostring(v))
  end
  return table.concat(out, "\n")
end
-- Kept as given where the scene did not declare the name (it did not load: a later reload
-- still asks for them).
function M.keep_load_sets(text)
  load_sets = {}
  for line in text:gmatch("[^\n]+") do
    local k, v = line:match("^([^=]+)=(.*)$")
    local p = by_name[k]
    if p and (p.type == "number" or p.type == "integer") then v = tonumber(v) or v
    elseif p and p.type == "boolean" then v = v == "true" end
    if k then load_sets[k] = v end
  end
end

-- Values to carry over a reload: the numbers, integers and booleans set (a string is the one
-- the scene loads with). One the reloaded scene no longer accepts (another type, a narrowed
-- range) is dropped and said.
function M.values()
  local v = {}
  for _, p in ipairs(info) do
    if per_episode(p) and current[p.name] ~= p.value then v[p.name] = current[p.name] end
  end
  return v
end
function M.restore(values)
  for _, k in ipairs(sorted(values)) do
    if by_name[k] then
      local why = refusal(k, values[k])
      if why then print("not kept: " .. why) else current[k] = values[k] end
    end
  end
end

return M
