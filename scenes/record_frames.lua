-- A recording for `twinguard perceive`: the three 320 x 240 cameras of the cell (with their
-- noise) record frame sets of the empty cell, then a worker walks in and reaches over the table
-- while the arms stay at home, and the cameras record the moment of the reach. Writes into the
-- output folder:
--   rec/background/set_<set>_camera_<camera>.png, .json   frame sets of the cell without the worker
--   rec/frame_<camera>.png, .json                        the frame set at the reach
-- and the metric hand_position (the worker's true right hand then). Perceive them offline with
--   twinguard perceive DIR/rec/frame_1.png DIR/rec/frame_2.png DIR/rec/frame_3.png --cameras 3 \
--       --background DIR/rec/background --out DIR/perceived
-- (a background folder is read in name order: set by set, camera 1 first, as --cameras wants).
local dual_arm = require("dual_arm")
local cameras = require("cameras")

local sets = tg.param("background_sets", { default = 5, min = 1, max = 50,
                                           doc = "frame sets of the empty cell" })
local noise = tg.param("noise", { default = true, doc = "sensor noise model on the cameras" })

local cell = dual_arm.build { mode = "kinematic" }
-- The worker starts behind every camera, out of their views.
tg.add_human { name = "worker", height = 1.75, xyz = { 5.0, -4.0, 0 }, heading_deg = 135 }
local model = tg.compile()
local sim = model:new_state()
sim:set_q(cell.home, "left")
sim:set_q(cell.home, "right")
local cams = cameras.three { noise = noise, seed = tg.seed(), images = "all" }

local human_pixels = cameras.human_pixels

local function save(f, name)
  if not tg.out_dir() then return end
  f:save_depth(tg.output("rec/" .. name .. ".png"))
  f:save_info(tg.output("rec/" .. name .. ".json"))
end

for s = 1, sets do
  for i, c in ipairs(cams) do
    local f = c:capture(sim)
    if human_pixels(f) > 0 then error("the worker is in view of camera " .. i .. " before walking in") end
    save(f, string.format("background/set_%02d_camera_%d", s, i))
  end
end

local worker = sim:human("worker")
worker:walk_to({ 1.55, -0.45 }, 1.6)
worker:turn(180, 0.6)
local reach_at = worker:reach("right", { 1.0, -0.25, 0.95 }, 1.0)
sim:run(reach_at + 0.05)

local seen = {}
for i, c in ipairs(cams) do
  local f = c:capture(sim)
  seen[i] = human_pixels(f)
  save(f, "frame_" .. i)
end
local hand = sim:human("worker"):point("hand_r")
tg.metric("hand_position", hand)
tg.metric("reach_at_s", reach_at)
tg.metric("human_pixels", seen)
print(string.format("record_frames: %d background sets and the reach at t = %.2f s (worker pixels per camera: %d, %d, %d)",
                    sets, reach_at, seen[1], seen[2], seen[3]))
