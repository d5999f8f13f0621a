// Humans and cameras through the scene API: capsules in the depth image at the projected pixels,
// frame ticks at the camera's rate, cameras mounted on links. Needs EGL (skips without it).
#include <gtest/gtest.h>

#include "scene_support.h"

namespace tg::script {
namespace {

using test::run_scene;


// A worker in front of the table, seen from behind by a camera looking along -x at its height.
const char* kScene = R"(
require("dual_arm").build{ mode = "kinematic" }
tg.add_human{ name = "worker", xyz = { 2.5, 0, 0 }, heading_deg = 180 }
SIM = tg.compile():new_state()
W = SIM:human("worker")
CAM = tg.camera{ width = 320, height = 240, fov_deg = 58, eye = { 4.5, 0, 1.2 }, target = { 2.5, 0, 1.2 }, noise = false }
F = 0.5 * 320 / math.tan(math.rad(29))
-- Pixel of a world point for this camera (x right = +y world, y down = -z world, depth along -x).
function PIXEL(p)
  local d = 4.5 - p[1]
  return math.floor(159.5 + F * p[2] / d + 0.5), math.floor(119.5 - F * (p[3] - 1.2) / d + 0.5), d
end
)";

TEST(HumanRender, CapsulesAppearAtTheirProjectedPixels) {
  TG_REQUIRE_GL();
  const std::string err = run_scene(std::string(kScene) + R"(
local f = CAM:capture(SIM)
-- The torso's axis passes through the image centre; its surface is r in front of the axis.
local torso
for _, c in ipairs(W:capsules()) do if c.name == "torso" then torso = c end end
local kind, human, segment = f:object(160, 120)
assert(kind == "human" and human == 1 and segment == "torso", "torso pixel shows " .. kind .. " " .. tostring(segment))
-- The capsule mesh encloses the true surface (10 segments around, 6 bands pole to pole: its
-- vertices lie up to 1 / (cos 18 deg cos 15 deg) = 1.088 radii out), so the rendered surface is
-- at most 8.8 % of the radius nearer than the true one, never farther.
local expect = 4.5 - 2.5 - torso.radius
local d = f:depth(160, 120)
assert(d > expect - 0.088 * torso.radius - 0.002 and d < expect + 0.002, "torso depth " .. d .. " vs " .. expect)
-- Every keypoint of the body projects onto that human, here or after a reach.
W:reach("right", { 2.45, 0.75, 1.35 }, 0.5)
SIM:run(0.6)
f = CAM:capture(SIM)
local p = W:points()
local function mid(a, b) return { (a[1] + b[1]) / 2, (a[2] + b[2]) / 2, (a[3] + b[3]) / 2 } end
for name, q in pairs({ head = mid(p.head_base, p.head_top), forearm_r = mid(p.elbow_r, p.wrist_r),
                       hand_r = mid(p.wrist_r, p.hand_r), thigh_l = mid(p.hip_l, p.knee_l) }) do
  local u, v = PIXEL(q)
  local k, h = f:object(u, v)
  assert(k == "human" and h == 1, name .. ": pixel " .. u .. "," .. v .. " shows " .. k)
end
local u, v = PIXEL(mid(p.wrist_r, p.hand_r))
local k, h, seg = f:object(u, v)
assert(k == "human" and seg == "hand_r", "hand_r pixel shows " .. k .. " " .. tostring(seg))
-- Gone after leaving: the same pixel shows what is behind.
W:leave({ 2.5, 3.5 }, 1.6)
SIM:run(W:done_at() - SIM:time() + 0.01)
assert(not W:present())
f = CAM:capture(SIM)
assert(f:object(160, 120) ~= "human", "still seen after leaving")
)");
  EXPECT_EQ(err, "");
}

// A carried box is drawn where its volume is, and the id image names it as the person's.
TEST(HumanRender, ACarriedBoxIsSeenAsPartOfThePerson) {
  TG_REQUIRE_GL();
  const std::string err = run_scene(R"(
require("dual_arm").build{ mode = "kinematic" }
tg.add_human{ name = "worker", xyz = { 2.5, 0, 0 }, heading_deg = 180, box = { 0.4, 0.2, 0.25 } }
SIM = tg.compile():new_state()
W = SIM:human("worker")
CAM = tg.camera{ width = 320, height = 240, fov_deg = 58, eye = { 4.5, 0, 1.2 }, target = { 2.5, 0, 1.2 }, noise = false }
F = 0.5 * 320 / math.tan(math.rad(29))
function PIXEL(p)
  local d = 4.5 - p[1]
  return math.floor(159.5 + F * p[2] / d + 0.5), math.floor(119.5 - F * (p[3] - 1.2) / d + 0.5), d
end
assert(W:box() == nil, "nothing carried yet")
W:carry(true)
SIM:run(0.01)
local b = W:box()
assert(b and #b.points == 8 and b.size[1] == 0.4, "the box is carried")
-- The box hangs from the right hand (facing -x, the right is +y), beside the thigh.
assert(b.center[2] > 0.1 and b.center[3] < 0.75, string.format("box at %.2f %.2f %.2f", b.center[1], b.center[2], b.center[3]))
local f = CAM:capture(SIM)
local u, v = PIXEL(b.center)
local kind, human, part = f:object(u, v)
assert(kind == "human" and human == 1 and part == "box", "box pixel shows " .. kind .. " " .. tostring(part))
local near = false
for _, vol in ipairs(SIM:human_volumes()) do near = near or vol.segment == "box" end
assert(near, "the box is one of the person's volumes")
-- Put away: the pixel shows what is behind it.
W:carry(false)
SIM:run(0.01)
assert(W:box() == nil)
f = CAM:capture(SIM)
kind, human, part = f:object(u, v)
assert(part ~= "box", "the box is still drawn")
)");
  EXPECT_EQ(err, "");
}

TEST(HumanRender, AttachedCamerasRenderOnTheirTicks) {
  TG_REQUIRE_GL();
  const std::string err = run_scene(std::string(kScene) + R"(
SIM:attach_camera(CAM)
assert(CAM:frame_count() == 1 and CAM:last_time() == 0)
local wrist = tg.camera{ width = 64, height = 48, link = "left_link_7", xyz = { 0, 0.1, 0.05 }, rate_hz = 10, noise = false }
SIM:attach_camera(wrist)
SIM:run(1.0)
-- A step senses at its start: the steps of 1 s start at t = 0 ... 0.999, so a 30 Hz camera
-- renders t = 0, 1/30, ..., 29/30 -> 30 frames; 10 Hz -> 10.
assert(CAM:frame_count() == 30, "frames " .. CAM:frame_count())
assert(wrist:frame_count() == 10, "wrist frames " .. wrist:frame_count())
assert(CAM:last_time() >= 29 / 30 and CAM:last_time() < 29 / 30 + 0.001, CAM:last_time())  -- the first step at the tick
-- The mounted camera moves with its link.
local link = SIM:link_pose("left_link_7").pos
local cam = wrist:pose(SIM).pos
local d = math.sqrt((link[1] - cam[1]) ^ 2 + (link[2] - cam[2]) ^ 2 + (link[3] - cam[3]) ^ 2)
assert(math.abs(d - math.sqrt(0.1 ^ 2 + 0.05 ^ 2)) < 1e-9, "mount offset " .. d)
SIM:sense()
assert(CAM:frame_count() == 31)
local ok, e = pcall(SIM.attach_camera, SIM, tg.camera{ link = "left_link_9" })
assert(not ok and e:find("unknown link 'left_link_9'"), e)
ok, e = pcall(tg.camera, { rate_hz = 0 })
assert(not ok and e:find("rate_hz must be in"), e)
-- A depth-only camera has no colour and no ids: asking for them is an error that says so.
local depth_only = tg.camera{ width = 64, height = 48, eye = { 3, 0, 1.5 }, target = { 1, 0, 0 }, noise = false, images = "depth" }
local f = depth_only:capture(SIM)
assert(f:depth(32, 24) > 0, "depth " .. f:depth(32, 24))
ok, e = pcall(f.object, f, 32, 24)
assert(not ok and e:find('this frame has depth only; its camera renders colour and object ids with images = "all"', 1, true), e)
ok, e = pcall(f.save_color, f, "x.png")
assert(not ok and e:find("depth only", 1, true), e)
)");
  EXPECT_EQ(err, "");
}

TEST(HumanRender, ScriptErrorsOnHumansAreClear) {
  const std::string err = run_scene(std::string(R"(
require("dual_arm").build{ mode = "kinematic" }
tg.add_human{ name = "worker", xyz = { 2.5, 0, 0 } }
local ok, e = pcall(tg.add_human, { name = "porter", box = { 0.4, 0, 0.2 } })
assert(not ok and e:find("tg.add_human: human 'porter': box sides must be > 0 m", 1, true), e)
ok, e = pcall(tg.add_human, { name = "porter", box = { 0.4, 0.2, 3 } })
assert(not ok and e:find("box sides must be between 0.02 and 2 m", 1, true), e)
ok, e = pcall(tg.add_human, { name = "porter", box = { 0.4, 0.2, 0.2 }, box_hand = "middle" })
assert(not ok and e:find("tg.add_human: box_hand: arm must be 'left' or 'right', got 'middle'", 1, true), e)
local sim = tg.compile():new_state()
ok, e = pcall(sim.human, sim, "visitor")
assert(not ok and e:find("unknown human 'visitor'; humans are: worker"), e)
local w = sim:human("worker")
ok, e = pcall(w.reach, w, "middle", { 1, 1, 1 })
assert(not ok and e:find("arm must be 'left' or 'right'"), e)
ok, e = pcall(w.walk_to, w, { 1 })
assert(not ok and e:find("expected a point"), e)
ok, e = pcall(w.carry, w, true)
assert(not ok and e:find("human:carry: human 'worker' has no box (declare one: tg.add_human{box = {length, width, height}}", 1, true), e)
ok, e = pcall(w.carry, w, "yes")
assert(not ok and e:find("boolean expected"), e)
ok, e = pcall(w.play_bvh, w, "no/such/walk.bvh")
assert(not ok and e:find("file not found: no/such/walk.bvh"), e)
sim:close()
ok, e = pcall(w.walk_to, w, { 1, 1 })
assert(not ok and e:find("its simulation was closed"), e)
)"));
  EXPECT_EQ(err, "");
}

}  // namespace
}  // namespace tg::script
