-- The Lua API fuzz target's interpreter (fuzz_lua.cpp): the fuzzer's bytes are a program of
-- calls to the `tg` functions and to the methods of the objects they return, each with
-- arguments drawn from a pool of values (edge numbers, strings, option tables built from
-- templates and mutated, and whatever earlier calls returned). Every call runs under pcall:
-- failing with a clear message is the expected outcome of a bad call. A finding is an error
-- that is not a message (not a string, or empty) or an internal error (a C++ exception other
-- than the engine's own tg::Error escaping a binding); crashes and sanitizer reports are
-- findings of the harness itself.
--
-- fuzz_main(bytes) returns "ok", or "FINDING: ..." with the call that produced it.

local tg = tg

-- tg functions left out: evaluate starts worker threads that run whole episodes (its nesting
-- and its options are tested by the unit suite); the rest is all fuzzed.
local skip = { evaluate = true }

local function sorted_functions(t)
  local list = {}
  for name, f in pairs(t) do
    if type(f) == "function" and not skip[name] then list[#list + 1] = name end
  end
  table.sort(list)
  return list
end

local NIL = {}  -- a pool entry standing for nil

local function deep_copy(v)
  if type(v) ~= "table" or v == NIL then return v end
  local c = {}
  for k, x in pairs(v) do c[k] = deep_copy(x) end
  return c
end

-- Option tables close to valid ones, so that calls get past their first check.
local templates = {
  { name = "left", urdf = "robots/iiwa14.urdf", visual_meshes = false },
  { name = "right", urdf = "robots/iiwa14.urdf", visual_meshes = false, xyz = { 0, 0.9, 0 }, rpy = { 0, 0, 0.5 } },
  { name = "worker", xyz = { 1.2, 0, 0 }, heading_deg = 180, box = { 0.4, 0.2, 0.25 } },
  { rate = 500, mode = "kinematic" },
  { rate = 200, mode = "dynamic", self_collision = false },
  { name = "box", shape = "box", size = { 0.1, 0.1, 0.1 }, xyz = { 0.6, 0, 0.5 }, kind = "static" },
  { name = "ball", shape = "sphere", radius = 0.05, xyz = { 0.5, 0.2, 0.6 }, kind = "dynamic", mass = 0.5 },
  { width = 16, height = 12, eye = { 2, 0, 1.5 }, target = { 0, 0, 0.5 }, noise = false, images = "depth" },
  { width = 8, height = 6, xyz = { 0, 0, 2 }, rpy = { 3.14, 0, 0 }, link = "left_link_7", rate_hz = 10 },
  { eps = 0.05, lambda_max = 0.1 },
  { name = "reach", link = "left_link_7", reference = { 0.5, 0, 0.6 }, kp = 1, ybar = 0.5 },
  { name = "avoid", robot = "left", d0 = 0.4, alpha = 6 },
  { background_frames = 1, voxel = 0.05, min_points = 3 },
  { r_init = 0.001, r_step = 0.005, n_max = 8 },
  { points = { { 0.5, 0, 0.5 }, { 0.6, 0, 0.5 }, { 0.5, 0.1, 0.6 } }, radius = 0.05 },
  { { 0, 0, 0 }, { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } },
  { { 0.5, 0, 0.5 }, { 0.5, 0, 0.5 } },
  { file = "plot.png", title = "t", series = { { name = "a", x = { 0, 1, 2 }, y = { 0, 1, 0 } } } },
  { file = "map.png", x = { 0, 1 }, y = { 0, 1 }, values = { { 0, 1 }, { 1, 0 } } },
  { eye = { 2, 0, 1.5 }, target = { 0, 0, 0.5 }, width = 32, height = 24 },
  { time = 0.5, memory_mb = 64 },
  { min = 0, max = 1, default = 0.5, doc = "a parameter" },
  { track = "reach", avoid = { "avoid" }, link = "left_link_7" },
  { 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7 },
  { start = 0, target = 1, band = 0.02 },
}

local template_keys = {}
for i, t in ipairs(templates) do
  local keys = {}
  for k in pairs(t) do keys[#keys + 1] = k end
  table.sort(keys, function(a, b) return tostring(a) < tostring(b) end)
  template_keys[i] = keys
end
local other_keys = { "name", "xyz", "rpy", "quat", "radius", "size", "points", "link", "robot", "mode", "file", 1, 2, 3, "bogus" }

local constants = {
  NIL, 0, 1, -1, 2, 3, 7, 0.5, -0.5, 1e-9, 1e9, 1e300, -1e300, 0 / 0, math.huge, -math.huge,
  math.maxinteger, math.mininteger, 2 ^ 53, 1e-320, true, false,
  "", "left", "right", "worker", "box", "reach", "avoid", "left_link_7", "right_link_3",
  "robots/iiwa14.urdf", "robots/missing.urdf", "kinematic", "dynamic", "smallest", "depth", "all",
  "plot.png", "../escape.txt", "/proc/self/mem", "x.csv", "\0", string.rep("a", 300), "ü\255",
  function() return 0 end,
  function() error("a callback's error") end,
  function() return 0 / 0 end,
}

function fuzz_main(input)
  local pos = 0
  local function byte()
    pos = pos + 1
    return input:byte(pos) or 0
  end
  local pool = {}
  for i, v in ipairs(constants) do pool[i] = v end
  local objects = {}  -- userdata seen so far, in order

  local function remember(v)
    if v == nil then return end
    if #pool < 400 then pool[#pool + 1] = v end
    if type(v) == "userdata" and #objects < 64 then objects[#objects + 1] = v end
  end
  local function pick()
    local v = pool[(byte() | (byte() << 8)) % #pool + 1]
    if v == NIL then return nil end
    return v
  end

  local function finding(what, err)
    return "FINDING: " .. what .. ": " .. (type(err) == "string" and err or ("a " .. type(err) .. " as the error"))
  end
  -- Runs f(...) protected; returns nil to go on, "stop" when a budget ended the input, or a
  -- finding's text.
  local function call(what, f, ...)
    local r = table.pack(pcall(f, ...))
    if r[1] then
      for i = 2, r.n do remember(r[i]) end
      return nil
    end
    local err = r[2]
    if type(err) ~= "string" or err == "" then return finding(what, err) end
    if err:find("internal error", 1, true) then return finding(what, err) end
    if err:find("time limit", 1, true) or err:find("memory limit", 1, true) or err:find("out of memory", 1, true) then
      return "stop"
    end
    return nil
  end

  -- Optionally a ready scene first (most inputs then call methods of live objects).
  local first = byte()
  if first % 2 == 1 then
    local ok, sim, ctl = pcall(function()
      tg.add_robot { name = "left", urdf = "robots/iiwa14.urdf", visual_meshes = false }
      tg.add_human { name = "worker", xyz = { 1.2, 0, 0 }, heading_deg = 180 }
      tg.physics { rate = 500, mode = (first % 4 == 1) and "kinematic" or "dynamic" }
      local model = tg.compile()
      remember(model)
      local s = model:new_state()
      local c = tg.controller(model, {})
      c:pose_task { name = "reach", link = "left_link_7", reference = { 0.5, 0, 0.6 } }
      c:avoidance { name = "avoid", robot = "left" }
      return s, c
    end)
    if not ok then return "ok" end  -- a budget already (a tight limit from the harness)
    remember(sim)
    remember(ctl)
    remember(sim:human("worker"))
  end

  local fns = sorted_functions(tg)
  for _ = 1, 48 do
    if pos >= #input then break end
    local op = byte() % 8
    local r
    if op <= 2 then
      local name = fns[byte() % #fns + 1]
      local n = byte() % 5
      local args = {}
      for i = 1, n do args[i] = pick() end
      r = call("tg." .. name, tg[name], table.unpack(args, 1, n))
    elseif op <= 5 and #objects > 0 then
      local obj = objects[byte() % #objects + 1]
      local mt = getmetatable(obj)
      local methods = (type(mt) == "table" and type(mt.__index) == "table") and sorted_functions(mt.__index) or {}
      if #methods > 0 then
        local name = methods[byte() % #methods + 1]
        local n = byte() % 4
        local args = {}
        for i = 1, n do args[i] = pick() end
        r = call(tostring(mt.__name) .. ":" .. name, mt.__index[name], obj, table.unpack(args, 1, n))
      end
    elseif op == 6 then
      local i = byte() % #templates + 1
      local t = deep_copy(templates[i])
      for _ = 1, byte() % 4 do
        local keys = template_keys[i]
        local k
        if #keys > 0 and byte() % 4 ~= 0 then k = keys[byte() % #keys + 1] else k = other_keys[byte() % #other_keys + 1] end
        local v = pick()
        t[k] = v
      end
      remember(t)
    else
      local n = byte() % 9
      local list = {}
      for i = 1, n do
        if byte() % 2 == 0 then list[i] = pick() else list[i] = { pick(), pick(), pick() } end
      end
      remember(list)
    end
    if r == "stop" then return "ok" end
    if r then return r end
  end
  return "ok"
end
