-- The paper's section 4.2.1 (Fig. 8): a few objects in the cell — a box, a chair-like shape and a
-- human — seen by the three 320 x 240 cameras, their point clouds clustered and turned into KCCD
-- volumes by Algorithm 1. Writes (with --out) fig8_top.png and fig8_side.png (each cluster's
-- points and the outline of its volume, from above and from the side), fig8_scene.png, and the
-- clusters' sizes, support points and radii in metrics.json.
local dual_arm = require("dual_arm")
local r_step = tg.param("r_step", { default = 0.005, min = 0.0001, max = 0.1, doc = "Algorithm 1 radius step (m)" })
local n_max = tg.param("n_max", { default = 16, min = 2, max = 200, doc = "Algorithm 1 support points at most" })

dual_arm.build { mode = "kinematic", table = false }
local objects = {}
local function prop(p) tg.add_prop(p); objects[#objects + 1] = p.name end
prop { name = "box", shape = "box", size = { 0.4, 0.3, 0.35 }, xyz = { 1.0, 0.75, 0.175 }, color = { 0.3, 0.5, 0.8 } }
-- A chair: seat, back and four legs.
local cx, cy = 1.05, -0.1
prop { name = "chair_seat", shape = "box", size = { 0.42, 0.42, 0.04 }, xyz = { cx, cy, 0.45 }, color = { 0.55, 0.35, 0.2 } }
prop { name = "chair_back", shape = "box", size = { 0.04, 0.42, 0.45 }, xyz = { cx + 0.19, cy, 0.695 }, color = { 0.55, 0.35, 0.2 } }
for i, o in ipairs { { 1, 1 }, { 1, -1 }, { -1, 1 }, { -1, -1 } } do
  prop { name = "chair_leg" .. i, shape = "cylinder", radius = 0.02, length = 0.43,
         xyz = { cx + 0.18 * o[1], cy + 0.18 * o[2], 0.215 }, color = { 0.55, 0.35, 0.2 } }
end
tg.add_human { name = "worker", xyz = { 1.3, -1.0, 0 }, heading_deg = 160 }
local sim = tg.compile():new_state()
sim:set_q(dual_arm.home, "left")
sim:set_q(dual_arm.home, "right")
local perc = tg.perception(sim, require("cameras").three { seed = tg.seed() },
                           { hide = objects, max_missed = 0, r_step = r_step, n_max = n_max, inflate = 0 })
sim:run(0.1)

-- The outline of a volume's projection onto two axes: for each direction d of the plane, the
-- support point furthest along d, pushed out by the radius.
local function outline(v, a, b)
  local xs, ys = {}, {}
  for k = 0, 72 do
    local th = 2 * math.pi * k / 72
    local d = { 0, 0, 0 }
    d[a], d[b] = math.cos(th), math.sin(th)
    local best, bp = -math.huge, nil
    for _, p in ipairs(v.points) do
      local h = p[a] * d[a] + p[b] * d[b]
      if h > best then best, bp = h, p end
    end
    xs[#xs + 1] = bp[a] + v.radius * d[a]
    ys[#ys + 1] = bp[b] + v.radius * d[b]
  end
  return xs, ys
end

local clusters, volumes = perc:clusters(), perc:obstacles()
print(string.format("fig8: %d clusters", #clusters))
local views = { { "top", 1, 2, "x (m)", "y (m)" }, { "side", 1, 3, "x (m)", "z (m)" } }
for _, view in ipairs(views) do
  local series = {}
  for k, c in ipairs(clusters) do
    local xs, ys = {}, {}
    for _, p in ipairs(c) do xs[#xs + 1], ys[#ys + 1] = p[view[2]], p[view[3]] end
    series[#series + 1] = { name = "cluster " .. k .. " points", x = xs, y = ys, markers = true, line = false }
  end
  for k, v in ipairs(volumes) do
    local xs, ys = outline(v, view[2], view[3])
    series[#series + 1] = { name = string.format("volume %d (%d pts, r %.3f m)", k, #v.points, v.radius), x = xs, y = ys }
  end
  if tg.out_dir() and #series > 0 then
    tg.plot { file = tg.output("fig8_" .. view[1] .. ".png"), title = "Clusters and KCCD volumes (" .. view[1] .. " view)",
              xlabel = view[4], ylabel = view[5], series = series, width = 900, height = 700 }
  end
end
for k, c in ipairs(clusters) do tg.metric("cluster_" .. k .. "_points", #c) end
for k, v in ipairs(volumes) do
  print(string.format("  volume %d (track %d): %d support points, radius %.3f m", k, v.id, #v.points, v.radius))
  tg.metric("volume_" .. k .. "_support_points", #v.points)
  tg.metric("volume_" .. k .. "_radius_m", v.radius)
end
tg.metric("clusters", #clusters)
if tg.out_dir() then tg.screenshot(sim, tg.output("fig8_scene.png"), { eye = { 2.8, -2.2, 2.0 }, target = { 1.0, 0, 0.5 } }) end
