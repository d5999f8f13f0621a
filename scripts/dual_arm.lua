-- The dual-arm cell of the paper's Fig. 7: two arms on a common stand, both reaching a shared
-- table in front of them; two KUKA LBR iiwa 14 unless a scene asks for another arm. Call before
-- tg.compile().
--
--   local cell = require("dual_arm").build{ mode = "dynamic", robot = dual_arm.robot_param() }
--   cell.left, cell.right            -- robot names: links "left_link_7", joints "right_joint_2", ...
--   cell.left_tool, cell.right_tool  -- the links the tasks move ("left_tool" for the iiwa)
--   cell.home                        -- the arm's home pose (also dual_arm.home after build)
--
-- An arm is NAME (robots/NAME.json: urdf, tool, home, mount, tour, mirror) or a URDF file. For
-- a URDF without a table: the tool is the end of its longest chain of moving joints (followed
-- through fixed joints), home is q = 0 clamped into the joint limits, the base stands on the
-- stand's top with its lowest collision point there, and the tour moves joints 1 and 2 by
-- +-0.3 rad around home, clamped into the joint limits (mirrored by flipping joint 1; the
-- mirror image is clamped into the right arm's limits by M.mirror(arm, q, limits)).
local M = {}

M.stand = { size = { 0.40, 1.00, 0.90 }, xyz = { 0.0, 0.0, 0.45 } }
M.table = { size = { 0.80, 1.40, 0.75 }, xyz = { 0.90, 0.0, 0.375 } }
M.bases = {
  left = { xyz = { 0.0, 0.30, 0.90 }, rpy = { 0, 0, 0 } },
  right = { xyz = { 0.0, -0.30, 0.90 }, rpy = { 0, 0, 0 } },
}
M.default_robot = "iiwa14"

-- The arms with a table in robots/ (their names).
local function known_robots()
  local names = {}
  for _, n in ipairs { "iiwa14", "ur10" } do
    if pcall(tg.path, "robots/" .. n .. ".json") then names[#names + 1] = n end
  end
  return table.concat(names, ", ")
end

-- The cell's description of an arm: NAME (robots/NAME.lua) or a URDF file (derived, see above).
function M.arm(spec)
  spec = spec or M.default_robot
  if spec:match("%.[uU][rR][dD][fF]$") then
    local info = tg.robot_info(spec)
    local home, tour, mirror = {}, {}, {}
    for i = 1, info.dof do
      home[i] = math.max(info.lower[i], math.min(info.upper[i], 0.0))
      mirror[i] = i == 1 and -1 or 1
    end
    for _, d in ipairs { { 0.3, 0.3 }, { -0.3, -0.3 } } do
      local q = {}
      for i = 1, info.dof do
        q[i] = home[i] + ((i <= 2) and d[i] or 0.0)
        q[i] = math.max(info.lower[i], math.min(info.upper[i], q[i]))
      end
      tour[#tour + 1] = q
    end
    return { urdf = spec, tool = info.tool, home = home, mount = -info.lowest_z, tour = tour, mirror = mirror,
             derived = true }
  end
  local found, path = pcall(tg.path, "robots/" .. spec .. ".json")
  if not found then
    error(string.format("robot '%s': no robots/%s.json (arms with a table: %s), and not a .urdf file", spec, spec,
                        known_robots()), 0)
  end
  local arm = tg.read_json(path)
  for _, k in ipairs { "urdf", "tool", "home" } do
    if arm[k] == nil then error(string.format("%s: needs '%s'", path, k), 0) end
  end
  arm.mount = arm.mount or 0.0
  arm.name = spec
  return arm
end

-- The `robot` parameter of the cell's scenes (--set robot=NAME|FILE.urdf).
function M.robot_param()
  return tg.param("robot", { default = M.default_robot,
    doc = "the arm: a name with a table robots/NAME.json (iiwa14, ur10) or a URDF file (tool, home and mount derived)" })
end

-- The iiwa's home until build() picks the arm.
M.home = { 0.0, 0.50, 0.0, -1.40, 0.0, 1.00, 0.0 }

-- opts: robot (NAME or URDF; default iiwa14), urdf (a URDF, as robot), mode, rate, table (bool, default true)
function M.build(opts)
  opts = opts or {}
  local arm = M.arm(opts.robot or opts.urdf)
  local urdf = arm.urdf
  tg.physics { rate = opts.rate or 1000, mode = opts.mode or "dynamic" }
  tg.add_prop { name = "stand", shape = "box", size = M.stand.size, xyz = M.stand.xyz,
                color = { 0.25, 0.25, 0.28 } }
  if opts.table ~= false then
    tg.add_prop { name = "table", shape = "box", size = M.table.size, xyz = M.table.xyz,
                  color = { 0.72, 0.62, 0.48 } }
  end
  for _, side in ipairs { "left", "right" } do
    local b = M.bases[side]
    tg.add_robot { name = side, urdf = urdf, xyz = { b.xyz[1], b.xyz[2], b.xyz[3] + arm.mount }, rpy = b.rpy }
  end
  M.home = arm.home
  return { left = "left", right = "right", home = arm.home, arm = arm,
           left_tool = "left_" .. arm.tool, right_tool = "right_" .. arm.tool }
end

-- q clamped into `limits` ({lower, upper}, as model:limits(robot) gives them), and the joints
-- that were outside them: {{joint = i, value = q[i], lower, upper}, ...} (empty when none).
function M.clamp(q, limits)
  local out, moved = {}, {}
  for i = 1, #q do
    local lo, hi = limits.lower[i] or -math.huge, limits.upper[i] or math.huge
    out[i] = math.max(lo, math.min(hi, q[i]))
    if out[i] ~= q[i] then moved[#moved + 1] = { joint = i, value = q[i], lower = lo, upper = hi } end
  end
  return out, moved
end

-- q mirrored across the cell's x-z plane (the right arm's copy of a left arm's pose). A joint
-- whose limits are not symmetric about 0 can take a mirrored value outside them: with `limits`
-- (the right arm's model:limits("right")) the copy is clamped into them, and the second result
-- lists the joints that were (M.clamp's list; empty when the mirror image is within them).
function M.mirror(arm, q, limits)
  local out = {}
  for i = 1, #q do out[i] = q[i] * (arm.mirror and arm.mirror[i] or 1) end
  if limits then return M.clamp(out, limits) end
  return out, {}
end

return M
