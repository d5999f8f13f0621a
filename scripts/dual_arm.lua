-- The dual-arm cell of the paper's Fig. 7: two KUKA LBR iiwa 14 on a common stand, both
-- reaching a shared table in front of them. Call before tg.compile().
--
--   local cell = require("dual_arm").build{ mode = "dynamic" }
--   cell.left, cell.right   -- robot names: links "left_link_7", joints "right_joint_2", ...
local M = {}

M.stand = { size = { 0.40, 1.00, 0.90 }, xyz = { 0.0, 0.0, 0.45 } }
M.table = { size = { 0.80, 1.40, 0.75 }, xyz = { 0.90, 0.0, 0.375 } }
M.bases = {
  left = { xyz = { 0.0, 0.30, 0.90 }, rpy = { 0, 0, 0 } },
  right = { xyz = { 0.0, -0.30, 0.90 }, rpy = { 0, 0, 0 } },
}
-- A relaxed pose with the flange above the table, elbows out.
M.home = { 0.0, 0.50, 0.0, -1.40, 0.0, 1.00, 0.0 }

-- opts: urdf (default robots/iiwa14.urdf), mode, rate, table (bool, default true)
function M.build(opts)
  opts = opts or {}
  local urdf = opts.urdf or "robots/iiwa14.urdf"
  tg.physics { rate = opts.rate or 1000, mode = opts.mode or "dynamic" }
  tg.add_prop { name = "stand", shape = "box", size = M.stand.size, xyz = M.stand.xyz,
                color = { 0.25, 0.25, 0.28 } }
  if opts.table ~= false then
    tg.add_prop { name = "table", shape = "box", size = M.table.size, xyz = M.table.xyz,
                  color = { 0.72, 0.62, 0.48 } }
  end
  for _, side in ipairs { "left", "right" } do
    local b = M.bases[side]
    tg.add_robot { name = side, urdf = urdf, xyz = b.xyz, rpy = b.rpy }
  end
  return { left = "left", right = "right", home = M.home }
end

return M
