-- Demo of the twin's senses: both arms move through joint waypoints over the table while a
-- worker walks into the shared workspace, turns to the table and reaches toward it with the
-- right hand, then leaves. The three 320 x 240 cameras of the paper (section 4.2.2) run at
-- 30 Hz with the structured-light noise model. Writes into the output folder:
--   screenshot.png           the cell at the moment of the reach (three-quarter view; at the
--                            run's end if that comes first, said on the console)
--   depth_1..3.png           the three depth images at that moment (16-bit, millimetres)
--   color_1..3.png, camera_1..3.json   their colour images, intrinsics and poses
--   human_demo.mp4           a real-time video of the whole run (video = false: none)
-- and metrics: the smallest true human-robot distance, camera frames, human pixels seen.
local dual_arm = require("dual_arm")
local motion = require("joint_motion")
local cameras = require("cameras")

local mode = tg.param("mode", { default = "dynamic", choices = { "dynamic", "kinematic" }, doc = "physics mode" })
local walk_speed = tg.param("walk_speed", { default = 1.6, min = 0.2, max = 2.5,
                                            doc = "walking speed (m/s; ISO 13855 assumes 1.6)" })
local video = tg.param("video", { default = true, doc = "write human_demo.mp4" })
local noise = tg.param("noise", { default = true, doc = "sensor noise model on the cameras" })
local duration = tg.param("duration", { default = 9.0, min = 1, max = 60, doc = "simulated time (s)" })

local cell = dual_arm.build { mode = mode }
tg.add_human { name = "worker", height = 1.75, xyz = { 2.6, -1.7, 0 }, heading_deg = 135 }
local model = tg.compile()
local sim = model:new_state()
sim:set_q(cell.home, "left")
sim:set_q(cell.home, "right")

local cams = cameras.three { noise = noise, seed = tg.seed(), images = "all" }
for _, c in ipairs(cams) do sim:attach_camera(c) end
if video and tg.out_dir() then tg.video(tg.output("human_demo.mp4"), { width = 640, height = 480 }) end

-- The worker's day: walk in, face the table, reach over it, hold, lower the arm, walk out.
local worker = sim:human("worker")
worker:walk_to({ 1.55, -0.45 }, walk_speed)
worker:turn(180, 0.6)
local reach_at = worker:reach("right", { 1.0, -0.25, 0.95 }, 1.0)
worker:stand(1.5)
worker:lower("right", 0.8)
worker:leave({ 2.8, 1.9 }, walk_speed)

-- The arms: the tour of the default scene, slowed down.
local left_wps = { { 0.60, 0.90, 0.00, -1.00, 0.00, 1.20, 0.00 }, { -0.30, 1.10, 0.30, -0.80, -0.30, 1.10, 0.50 }, cell.home }
local function mirror(q) return { -q[1], q[2], -q[3], q[4], -q[5], q[6], -q[7] } end
local right_wps = {}
for i, q in ipairs(left_wps) do right_wps[i] = mirror(q) end
local opts = { kp = 3.0, vmax = 0.3, tolerance = 0.005, dwell = 0.3 }
local left = motion.follower(sim, "left", left_wps, opts)
local right = motion.follower(sim, "right", right_wps, opts)

local min_d, min_at = math.huge, 0
local saved_at = nil
local human_pixels = {}
-- What the cameras see (their latest frames) and a screenshot, at time s:time().
local function save(s)
  saved_at = s:time()
  for i, c in ipairs(cams) do
    local f = c:frame()
    f:save_depth(tg.output("depth_" .. i .. ".png"))
    f:save_color(tg.output("color_" .. i .. ".png"))
    f:save_info(tg.output("camera_" .. i .. ".json"))
    human_pixels[i] = cameras.human_pixels(f)
  end
  tg.screenshot(s, tg.output("screenshot.png"), { overlay = true })
end
sim:run(duration, function(s)
  left.update()
  right.update()
  if s:steps() % 10 == 0 then
    local d = s:human_distance()
    if d.distance < min_d then min_d, min_at = d.distance, s:time() end
    s:log("human_distance", d.distance)
  end
  -- The moment of the reach (hand at the target, cameras just refreshed): save what they see.
  if not saved_at and s:time() >= reach_at + 0.05 and tg.out_dir() then save(s) end
end)
-- A run that ends before the reach (a short duration, a slow walk): the images of its end,
-- said as such.
if not saved_at and tg.out_dir() then
  save(sim)
  print(string.format("human_demo: the run ended at %.2f s, before the reach (%.2f s): screenshot.png and the camera images " ..
                      "are of the run's end", sim:time(), reach_at + 0.05))
end
tg.metric("images_at_s", saved_at or 0 / 0)

tg.metric("min_human_distance_m", min_d)
tg.metric("min_human_distance_at_s", min_at)
tg.metric("camera_frames", cams[1]:frame_count())
for i = 1, #cams do tg.metric("human_pixels_camera_" .. i, human_pixels[i] or 0) end
print(string.format("human_demo: %.1f s simulated; nearest the worker came to an arm: %.3f m at t = %.2f s; " ..
                    "%d frames per camera", sim:time(), min_d, min_at, cams[1]:frame_count()))
