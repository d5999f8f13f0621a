-- Camera set-ups of the paper (section 4.2.2) around the dual-arm cell: three ASUS Xtion Pro
-- Live at 320 x 240 covering the workspace, or a single one at 640 x 480.
--
--   local cams = require("cameras").three()      -- list of tg.camera objects
--   for i, c in ipairs(cams) do c:capture(sim):save_depth(tg.output("depth_" .. i .. ".png")) end
local M = {}

-- Where the sensors look: the shared table in front of the arms.
M.target = { 0.7, 0.0, 1.05 }
M.poses = {
  { eye = { 2.2, 0.0, 1.8 } },    -- facing the cell over the table
  { eye = { 1.1, 1.9, 1.9 } },    -- left side
  { eye = { 1.1, -1.9, 1.9 } },   -- right side
}

local function make(pose, width, height, opts)
  opts = opts or {}
  return tg.camera { width = width, height = height, fov_deg = 58, eye = pose.eye, target = opts.target or M.target,
                     near = 0.3, far = 8.0, noise = opts.noise ~= false, seed = opts.seed,
                     images = opts.images or "depth" }
end

-- opts: noise (default true), seed, target, images ("depth", the default: what perception
-- reads; "all" adds colour and object ids, for frame:save_color and frame:object)
function M.three(opts)
  local cams = {}
  for i, p in ipairs(M.poses) do
    local o = {}
    for k, v in pairs(opts or {}) do o[k] = v end
    if o.seed then o.seed = o.seed + i end
    cams[i] = make(p, 320, 240, o)
  end
  return cams
end

function M.single(opts) return make(M.poses[1], 640, 480, opts) end

-- Pixels of a frame that show a human (frame:object), counted on every second row
-- and column (times 4): a quick check of what a camera sees of the people.
function M.human_pixels(frame)
  local w, h = frame:size()
  local n = 0
  for v = 0, h - 1, 2 do
    for u = 0, w - 1, 2 do
      if frame:object(u, v) == "human" then n = n + 1 end
    end
  end
  return 4 * n
end

return M
