-- One arm on its own, as the robot figures of docs/benchmarks.md measure it: the URDF's load
-- time (meshes included), the compile time (the self-collision table is most of it: see
-- self_collision.json for its own time), and dynamic-mode tracking of joint 1 at 0.2 rad/s for
-- 1 s with the others commanded still (base 1 m up, so that no link reaches the floor).
--
--   twinguard run scripts/robot_check.lua --set urdf=robots/ur10.urdf --out out/ur10
local urdf = tg.param("urdf", { default = "robots/iiwa14.urdf", doc = "the arm's URDF" })
local t0 = tg.wall_time()
tg.add_robot { name = "arm", urdf = urdf, xyz = { 0, 0, 1.0 } }
local t1 = tg.wall_time()
tg.physics { mode = "dynamic" }
local model = tg.compile()
local t2 = tg.wall_time()
local sim = model:new_state()
local q0 = sim:q("arm")
local u = {}
for i = 1, #q0 do u[i] = i == 1 and 0.2 or 0.0 end
for _ = 1, 1000 do
  sim:command(u, "arm")
  sim:step()
end
local q = sim:q("arm")
local drift = 0.0
for i = 2, #q do drift = math.max(drift, math.abs(q[i] - q0[i])) end
local moved = q[1] - q0[1]
tg.metric("load_s", t1 - t0)
tg.metric("compile_s", t2 - t1)
tg.metric("joint1_moved_rad", moved)
tg.metric("joint1_error_percent", 100 * (moved / 0.2 - 1))
tg.metric("others_drift_mrad", 1000 * drift)
print(string.format("robot_check: %s: %d joints; load %.1f ms, compile %.1f ms; joint 1 moved %.5f rad (%+.2f %%), others drift %.3g mrad",
                    urdf, #q0, 1000 * (t1 - t0), 1000 * (t2 - t1), moved, 100 * (moved / 0.2 - 1), 1000 * drift))
