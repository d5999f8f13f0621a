-- One arm on its own, as the robot figures of docs/benchmarks.md measure it: the URDF's load
-- time (meshes included), the compile time (the self-collision table is most of it: see
-- self_collision.json for its own time), and dynamic-mode tracking of joint 1 at 0.2 rad/s
-- (0.2 m/s for a prismatic joint) for 1 s with the others commanded still (base 1 m up, so that
-- no link reaches the floor). Each joint's figures are in its own unit: rad and mrad for a
-- revolute or continuous joint, m and mm for a prismatic one (tg.robot_info's types).
--
--   twinguard run scripts/robot_check.lua --set urdf=robots/ur10.urdf --out out/ur10
local urdf = tg.param("urdf", { default = "robots/iiwa14.urdf", doc = "the arm's URDF" })
-- The joints' types (an engine whose tg.robot_info gives none: taken as revolute, unnamed).
local types = tg.robot_info(urdf).types or {}
local function prismatic(i) return types[i] == "prismatic" end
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
-- The others' largest drift, per unit: revolute (rad) and prismatic (m) joints apart.
local drift, drift_m, any_prismatic = 0.0, 0.0, false
for i = 2, #q do
  if prismatic(i) then
    any_prismatic = true
    drift_m = math.max(drift_m, math.abs(q[i] - q0[i]))
  else
    drift = math.max(drift, math.abs(q[i] - q0[i]))
  end
end
local moved = q[1] - q0[1]
local unit = prismatic(1) and "m" or "rad"
tg.metric("load_s", t1 - t0)
tg.metric("compile_s", t2 - t1)
if types[1] then tg.metric("joint1_type", types[1]) end
tg.metric("joint1_moved_" .. unit, moved)
tg.metric("joint1_error_percent", 100 * (moved / 0.2 - 1))
tg.metric("others_drift_mrad", 1000 * drift)
if any_prismatic then tg.metric("others_drift_mm", 1000 * drift_m) end
print(string.format("robot_check: %s: %d joints; load %.1f ms, compile %.1f ms; joint 1%s moved %.5f %s (%+.2f %%), " ..
                    "others drift %.3g mrad%s", urdf, #q0, 1000 * (t1 - t0), 1000 * (t2 - t1),
                    types[1] and " (" .. types[1] .. ")" or "", moved,
                    unit, 100 * (moved / 0.2 - 1), 1000 * drift,
                    any_prismatic and string.format(" (prismatic ones %.3g mm)", 1000 * drift_m) or ""))
