// Rendering from Lua: RGB-D cameras (tg.camera) and screenshots (tg.screenshot, tg.view, and
// `twinguard run --screenshot`). The renderer sees a snapshot of the world: the robots' visual
// geometry and the props at their current poses, never the physics engine itself.
#include <fstream>
#include <random>

#include <limits>

#include "core/json.h"
#include "render/renderer.h"
#include "report/plot.h"
#include "report/png.h"
#include "report/video.h"
#include "script/lua_support.h"
#include "script/render_state.h"
#include "sensors/camera.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg::script {

namespace {

constexpr const char* kCamera = "tg.Camera";
constexpr const char* kFrame = "tg.Frame";

}  // namespace


namespace {

struct CameraBox {
  std::shared_ptr<CameraBoxShared> shared;
};

struct FrameBox {
  render::Frame frame;
  render::Intrinsics K;
  Pose X_WC = Pose::Identity();
};

render::MeshData mesh_for(const model::Shape& s) {
  switch (s.kind) {
    case model::ShapeKind::Box: return render::box_mesh(s.box_size);
    // Tessellation: at sensor resolutions a 10 cm sphere spans a few dozen pixels; on llvmpipe
    // the triangle count is what a frame costs. Enclosing meshes never render smaller than true.
    case model::ShapeKind::Cylinder: return render::cylinder_mesh(s.radius, s.length, 16, true);
    case model::ShapeKind::Sphere: return render::sphere_mesh(s.radius, 10, true);
    case model::ShapeKind::Mesh: {
      render::MeshData m;
      for (const Vec3& p : s.points) m.vertices.push_back(p.cast<float>());
      m.normals.assign(m.vertices.size(), Eigen::Vector3f::Zero());
      for (const auto& t : s.triangles) {
        const Eigen::Vector3f n = (m.vertices[static_cast<std::size_t>(t[1])] - m.vertices[static_cast<std::size_t>(t[0])])
                                      .cross(m.vertices[static_cast<std::size_t>(t[2])] - m.vertices[static_cast<std::size_t>(t[0])]);
        for (int k : t) {
          m.normals[static_cast<std::size_t>(k)] += n;
          m.indices.push_back(static_cast<std::uint32_t>(k));
        }
      }
      for (auto& n : m.normals) n = n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::UnitZ();
      return m;
    }
  }
  return {};
}

}  // namespace

RenderCache& cache_of(lua_State* L) {
  Runtime::Impl& impl = runtime_of(L).impl();
  if (!impl.render) impl.render = std::make_shared<RenderCache>();
  RenderCache& c = *impl.render;
  if (!c.gl && c.why.empty()) {
    c.gl = render::GlContext::create(&c.why);
    if (c.gl) c.renderer = std::make_unique<render::Renderer>(*c.gl);
  }
  if (!c.gl) throw Error("rendering is not available: " + c.why);
  return c;
}

// Meshes of the model (once), instances at the state's poses (every call).
const render::Snapshot& snapshot_of(RenderCache& c, const world::State& s) {
  const world::Model& m = s.model();
  if (c.model != &m) {
    c.snapshot = {};
    c.link_instances.clear();
    c.prop_instances.clear();
    for (int li = 0; li < m.tree.link_count(); ++li) {
      const auto& tl = m.tree.link(li);
      const auto& link = m.robots[static_cast<std::size_t>(tl.robot)].robot.links[static_cast<std::size_t>(tl.robot_link)];
      for (const model::Shape& v : link.visuals) {
        if (v.kind == model::ShapeKind::Mesh && v.triangles.empty()) continue;  // not loaded
        c.snapshot.meshes.push_back(mesh_for(v));
        render::Instance inst;
        inst.mesh = static_cast<int>(c.snapshot.meshes.size() - 1);
        inst.color = v.rgba.head<3>().cast<float>();
        inst.object_id = 1 + li;
        c.snapshot.instances.push_back(inst);
        c.link_instances.emplace_back(li, v.X_LS);
      }
    }
    for (std::size_t p = 0; p < m.props.size(); ++p) {
      model::Shape s;
      s.kind = m.props[p].shape;
      s.box_size = m.props[p].size;
      s.radius = m.props[p].radius;
      s.length = m.props[p].length;
      c.snapshot.meshes.push_back(mesh_for(s));
      render::Instance inst;
      inst.mesh = static_cast<int>(c.snapshot.meshes.size() - 1);
      inst.color = m.props[p].rgba.head<3>().cast<float>();
      inst.object_id = 1000 + static_cast<int>(p);
      c.snapshot.instances.push_back(inst);
      c.prop_instances.emplace_back(static_cast<int>(p), Pose::Identity());
    }
    // Humans: per segment a unit-length cylinder stretched to the capsule's axis and two spheres.
    for (std::size_t h = 0; h < m.humans.size(); ++h) {
      for (int seg = 0; seg < world::kHumanSegments; ++seg) {
        const double r = m.humans[h].radius(seg);
        c.snapshot.meshes.push_back(render::cylinder_mesh(r, 1.0, 12, true));
        c.snapshot.meshes.push_back(render::sphere_mesh(r, 10, true));
        const int core = static_cast<int>(c.snapshot.meshes.size() - 2);
        for (int k = 0; k < 3; ++k) {
          render::Instance inst;
          inst.mesh = k == 0 ? core : core + 1;
          inst.color = m.humans[h].rgba.head<3>().cast<float>();
          inst.object_id = 2000 + static_cast<int>(h) * 100 + seg;
          c.snapshot.instances.push_back(inst);
        }
      }
    }
    if (m.settings.floor) {
      c.snapshot.meshes.push_back(render::box_mesh(Vec3(8.0, 8.0, 0.01)));
      render::Instance inst;
      inst.mesh = static_cast<int>(c.snapshot.meshes.size() - 1);
      inst.X_WM.translation() = Vec3(0, 0, -0.005);
      inst.color = Eigen::Vector3f(0.78f, 0.78f, 0.76f);
      inst.object_id = 999;
      c.snapshot.instances.push_back(inst);
    }
    c.model = &m;
    c.posed_revision = 0;
  }
  // Three cameras of one frame set see the same poses: set them once per State revision.
  if (c.posed_revision == s.revision()) return c.snapshot;
  c.posed_revision = s.revision();
  c.snapshot.revision = s.revision();
  std::size_t k = 0;
  for (const auto& [li, X_LS] : c.link_instances) c.snapshot.instances[k++].X_WM = s.link_pose(li) * X_LS;
  for (const auto& [p, unused] : c.prop_instances) {
    render::Instance& inst = c.snapshot.instances[k++];
    if (s.prop_removed(p)) inst.X_WM.translation() = Vec3(1e6, 1e6, 1e6);  // out of every view
    else inst.X_WM = s.prop_pose(p);
  }
  for (int h = 0; h < s.human_count(); ++h) {
    const bool present = s.human_pose(h).present;
    for (int seg = 0; seg < world::kHumanSegments; ++seg) {
      Vec3 a, b;
      double r;
      s.human_capsule(h, seg, a, b, r);
      const Vec3 axis = b - a;
      const double len = axis.norm();
      const Mat3 R = len > 1e-9 ? Quat::FromTwoVectors(Vec3::UnitZ(), axis).toRotationMatrix() : Mat3::Identity();
      render::Instance* inst = &c.snapshot.instances[k];
      k += 3;
      const Vec3 away(1e6, 1e6, 1e6);  // out of every view
      inst[0].X_WM = make_pose(present ? Vec3(0.5 * (a + b)) : away, R);
      inst[0].scale = Eigen::Vector3f(1.0f, 1.0f, static_cast<float>(std::max(len, 1e-6)));
      inst[1].X_WM = make_pose(present ? a : away, Mat3::Identity());
      inst[2].X_WM = make_pose(present ? b : away, Mat3::Identity());
    }
  }
  return c.snapshot;
}

namespace {

Pose look_at(const Vec3& eye, const Vec3& target) {
  const Vec3 z = (target - eye).normalized();
  Vec3 up = Vec3::UnitZ();
  if (std::abs(z.dot(up)) > 0.999) up = Vec3::UnitX();
  const Vec3 x = z.cross(up).normalized();
  const Vec3 y = z.cross(x);
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return make_pose(eye, R);
}

// Intrinsics and pose from a camera table: width, height, fx/fy/cx/cy or fov_deg, near, far,
// and eye + target or xyz + rpy | quat (the camera frame: x right, y down, z forward).
void read_camera(lua_State* L, int t, const char* fn, render::Intrinsics& K, Pose& X_WC) {
  K.width = static_cast<int>(get_number(L, t, "width", K.width, fn));
  K.height = static_cast<int>(get_number(L, t, "height", K.height, fn));
  if (K.width < 1 || K.height < 1 || K.width > 8192 || K.height > 8192) throw Error(std::string(fn) + ": width and height must be 1..8192");
  const double fov = get_number(L, t, "fov_deg", 58.0, fn);  // the Xtion's horizontal field of view
  if (!(fov > 1 && fov < 179)) throw Error(std::string(fn) + ": fov_deg must be between 1 and 179");
  const double f = 0.5 * K.width / std::tan(0.5 * fov * M_PI / 180.0);
  K.fx = get_number(L, t, "fx", f, fn);
  K.fy = get_number(L, t, "fy", K.fx, fn);
  K.cx = get_number(L, t, "cx", 0.5 * (K.width - 1), fn);
  K.cy = get_number(L, t, "cy", 0.5 * (K.height - 1), fn);
  K.near_m = get_number(L, t, "near", 0.1, fn);
  K.far_m = get_number(L, t, "far", 20.0, fn);
  if (!(K.fx > 0 && K.fy > 0 && K.near_m > 0 && K.far_m > K.near_m))
    throw Error(std::string(fn) + ": needs fx, fy > 0 and 0 < near < far");
  if (has_field(L, t, "eye")) {
    const Vec3 eye = get_vec3(L, t, "eye", Vec3::Zero(), fn), target = get_vec3(L, t, "target", Vec3(1, 0, 0), fn);
    if ((target - eye).norm() < 1e-9) throw Error(std::string(fn) + ": eye and target must differ");
    X_WC = look_at(eye, target);
  } else {
    X_WC = get_pose(L, t, fn);
  }
}

void push_frame(lua_State* L, render::Frame&& f, const render::Intrinsics& K, const Pose& X_WC) {
  void* mem = lua_newuserdatauv(L, sizeof(FrameBox), 0);
  FrameBox* b = new (mem) FrameBox();
  luaL_setmetatable(L, kFrame);
  b->frame = std::move(f);
  b->K = K;
  b->X_WC = X_WC;
}

// tg.camera{...camera table..., noise = true, seed = 1, rate_hz = 30, link = name, name = ""}
// -> Camera. With a link, the pose (eye/target or xyz/rpy) is in that link's frame.
int l_camera(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const char* fn = "tg.camera";
  sensors::CameraSpec spec;
  read_camera(L, 1, fn, spec.K, spec.X_MC);
  spec.name = get_string(L, 1, "name", "", fn);
  spec.link = get_string(L, 1, "link", "", fn);
  spec.rate_hz = get_number(L, 1, "rate_hz", 30.0, fn);
  spec.noise.enabled = get_bool(L, 1, "noise", true, fn);
  spec.seed = static_cast<std::uint64_t>(get_number(L, 1, "seed", static_cast<double>(runtime_of(L).options().seed), fn));
  void* mem = lua_newuserdatauv(L, sizeof(CameraBox), 0);
  CameraBox* c = new (mem) CameraBox();
  luaL_setmetatable(L, kCamera);
  c->shared = std::make_shared<CameraBoxShared>(std::move(spec));
  return 1;
}

}  // namespace

CameraBoxShared& check_camera(lua_State* L, int i) { return *static_cast<CameraBox*>(luaL_checkudata(L, i, kCamera))->shared; }
std::shared_ptr<CameraBoxShared> check_camera_ptr(lua_State* L, int i) {
  return static_cast<CameraBox*>(luaL_checkudata(L, i, kCamera))->shared;
}

// Camera pose in the world for a state: fixed, or on its link.
Pose camera_pose(CameraBoxShared& c, const world::State& s) {
  const auto& spec = c.camera.spec();
  if (spec.link.empty()) return spec.X_MC;
  if (c.model != &s.model()) {
    c.link = s.model().link_index(spec.link);
    c.model = &s.model();
  }
  return s.link_pose(c.link) * spec.X_MC;
}

namespace {

void render_camera(RenderCache& rc, CameraBoxShared& c, const world::State& s) {
  ScopedStage stage(const_cast<world::State&>(s).timings(), Stage::Sense);
  c.camera.capture(*rc.renderer, snapshot_of(rc, s), camera_pose(c, s), s.time());
}

// cam:capture(sim) -> Frame now (colour, depth with the noise model, object ids)
int camera_capture(lua_State* L) {
  CameraBoxShared& c = check_camera(L, 1);
  const world::State& s = lua_check_state(L, 2);
  render_camera(cache_of(L), c, s);
  render::Frame copy = c.camera.frame();
  push_frame(L, std::move(copy), c.camera.spec().K, c.camera.last_pose());
  return 1;
}

// cam:render(sim): a new frame into the camera's own buffers (read it with cam:frame())
int camera_render(lua_State* L) {
  CameraBoxShared& c = check_camera(L, 1);
  render_camera(cache_of(L), c, lua_check_state(L, 2));
  return 0;
}

// cam:frame() -> the latest Frame (nil before the first)
int camera_frame(lua_State* L) {
  CameraBoxShared& c = check_camera(L, 1);
  if (c.camera.frame_count() == 0) {
    lua_pushnil(L);
    return 1;
  }
  render::Frame copy = c.camera.frame();
  push_frame(L, std::move(copy), c.camera.spec().K, c.camera.last_pose());
  return 1;
}

int camera_frame_count(lua_State* L) {
  lua_pushinteger(L, check_camera(L, 1).camera.frame_count());
  return 1;
}

int camera_last_time(lua_State* L) {
  lua_pushnumber(L, check_camera(L, 1).camera.last_time());
  return 1;
}

// cam:pose(sim) -> its pose in the world for that simulation's state
int camera_pose_l(lua_State* L) {
  CameraBoxShared& c = check_camera(L, 1);
  push_pose(L, camera_pose(c, lua_check_state(L, 2)));
  return 1;
}

}  // namespace

void attach_camera(RenderCache& rc, const std::shared_ptr<world::State>& s, const std::shared_ptr<CameraBoxShared>& cam) {
  camera_pose(*cam, *s);  // an unknown link fails here
  for (const auto& a : rc.attached)
    if (a.camera == cam && a.state.lock() == s) return;
  rc.attached.push_back({s, cam});
  if (cam->camera.due(s->time())) render_camera(rc, *cam, *s);
}

void render_attached(RenderCache& rc, const world::State& s, bool all) {
  rc.due_cameras.clear();
  rc.due_poses.clear();
  for (auto& a : rc.attached) {
    if (a.state.lock().get() != &s || !(all || a.camera->camera.due(s.time()))) continue;
    rc.due_cameras.push_back(&a.camera->camera);
    rc.due_poses.push_back(camera_pose(*a.camera, s));
  }
  if (rc.due_cameras.empty()) return;
  {
    ScopedStage stage(const_cast<world::State&>(s).timings(), Stage::Sense);
    sensors::capture_set(*rc.renderer, snapshot_of(rc, s), rc.due_cameras, rc.due_poses, s.time());
  }
  for (std::size_t k = 0; k < rc.listeners.size(); ++k) {
    auto l = rc.listeners[k].lock();
    if (l) l->on_frame_set(rc, s);
  }
}

namespace {

// sim:sense(): renders every attached camera now, whether or not a frame is due
int sim_sense(lua_State* L) {
  const world::State& s = lua_check_state(L, 1);
  render_attached(cache_of(L), s, true);
  return 0;
}

// sim:attach_camera(cam): the simulation renders it on every frame tick (rate_hz) as it steps
int sim_attach_camera(lua_State* L) {
  const auto s = lua_check_state_ptr(L, 1);
  attach_camera(cache_of(L), s, check_camera_ptr(L, 2));  // cache_of fails clearly without EGL
  return 0;
}

FrameBox& check_frame(lua_State* L, int i) { return *static_cast<FrameBox*>(luaL_checkudata(L, i, kFrame)); }

int frame_save_color(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  report::write_png_rgb(luaL_checkstring(L, 2), b.frame.width, b.frame.height, b.frame.rgb.data());
  return 0;
}

// 16-bit PNG in millimetres, 0 = no measurement (the TUM / Redwood convention)
int frame_save_depth(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  std::vector<std::uint16_t> mm(b.frame.depth.size());
  for (std::size_t i = 0; i < mm.size(); ++i) {
    const double d = b.frame.depth[i];
    mm[i] = d > 0.0 && std::isfinite(d) ? static_cast<std::uint16_t>(std::min(65535.0, std::round(d * 1000.0))) : 0;
  }
  report::write_png_gray16(luaL_checkstring(L, 2), b.frame.width, b.frame.height, mm.data());
  return 0;
}

// Intrinsics and pose as JSON
int frame_save_info(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  JsonWriter j;
  j.begin_object();
  j.key("width").value(static_cast<long long>(b.K.width));
  j.key("height").value(static_cast<long long>(b.K.height));
  j.key("fx").value(b.K.fx);
  j.key("fy").value(b.K.fy);
  j.key("cx").value(b.K.cx);
  j.key("cy").value(b.K.cy);
  j.key("depth_scale").value(1000.0);
  j.key("camera_to_world").begin_array();
  for (int r = 0; r < 4; ++r) {
    j.begin_array();
    for (int c = 0; c < 4; ++c) j.value(b.X_WC.matrix()(r, c));
    j.end_array();
  }
  j.end_array();
  j.end_object();
  write_text_file(luaL_checkstring(L, 2), j.str());
  return 0;
}

std::size_t pixel(lua_State* L, FrameBox& b) {
  const lua_Integer u = luaL_checkinteger(L, 2), v = luaL_checkinteger(L, 3);
  if (u < 0 || v < 0 || u >= b.frame.width || v >= b.frame.height)
    throw Error("frame: pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") is outside " +
                std::to_string(b.frame.width) + " x " + std::to_string(b.frame.height));
  return static_cast<std::size_t>(v) * static_cast<std::size_t>(b.frame.width) + static_cast<std::size_t>(u);
}

int frame_depth(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  lua_pushnumber(L, b.frame.depth[pixel(L, b)]);
  return 1;
}

int frame_id(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  lua_pushinteger(L, b.frame.ids[pixel(L, b)]);
  return 1;
}

int frame_size(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  lua_pushinteger(L, b.frame.width);
  lua_pushinteger(L, b.frame.height);
  return 2;
}

// A view for screenshots, frame sequences and videos: width = 960, height = 720, fov_deg = 50 and
// eye/target (or xyz + rpy|quat) from the table at t; without eye or xyz, `fallback_X`.
void read_view(lua_State* L, int t, const char* fn, render::Intrinsics& K, Pose& X_WC, const Pose fallback_X) {
  for (const auto& [key, value] : {std::pair{"width", 960.0}, std::pair{"height", 720.0}, std::pair{"fov_deg", 50.0}})
    if (!has_field(L, t, key)) {
      lua_pushnumber(L, value);
      lua_setfield(L, t, key);
    }
  const bool own_pose = has_field(L, t, "eye") || has_field(L, t, "xyz");
  read_camera(L, t, fn, K, X_WC);
  if (!own_pose) X_WC = fallback_X;
}

const Pose& default_view_pose() {
  static const Pose X = look_at(Vec3(2.4, -1.9, 2.1), Vec3(0.55, 0.0, 0.95));
  return X;
}

// The render state without a GL context (views and videos can be set up before one exists).
RenderCache& render_state(lua_State* L) {
  Runtime::Impl& impl = runtime_of(L).impl();
  if (!impl.render) impl.render = std::make_shared<RenderCache>();
  RenderCache& c = *impl.render;
  if (!c.view_set) {
    c.view_K.width = 960;
    c.view_K.height = 720;
    c.view_K.fx = c.view_K.fy = 0.5 * c.view_K.width / std::tan(0.5 * 50.0 * M_PI / 180.0);
    c.view_K.cx = 0.5 * (c.view_K.width - 1);
    c.view_K.cy = 0.5 * (c.view_K.height - 1);
    c.view_K.far_m = 20.0;
    c.view_X_WC = default_view_pose();
    c.view_set = true;
  }
  return c;
}

// Time and the true distance to the nearest human, top left.
void draw_overlay(RenderCache& rc, const world::State& s, render::Frame& f) {
  char line[160];
  std::snprintf(line, sizeof line, "t = %.2f s", s.time());
  report::overlay_text(f.rgb.data(), f.width, f.height, 0, line);
  if (s.human_count() == 0) return;
  if (!rc.overlay_proximity || rc.overlay_proximity_model != &s.model()) {
    rc.overlay_proximity = std::make_unique<world::Proximity>(s.model_ptr());
    rc.overlay_proximity_model = &s.model();
  }
  const world::HumanDistance near = world::nearest_human(*rc.overlay_proximity, s);
  if (near.link < 0) {
    report::overlay_text(f.rgb.data(), f.width, f.height, 1, "no human in the cell");
    return;
  }
  const double best = near.distance;
  std::snprintf(line, sizeof line, "nearest human: %.3f m", best);
  report::overlay_text(f.rgb.data(), f.width, f.height, 1, line);
}

// tg.screenshot(sim, file, [{eye, target, width, height, fov_deg, overlay = false}]): without a
// pose, the tg.view pose (the default three-quarter view of the cell unless a scene set one).
int l_screenshot(lua_State* L) {
  const world::State& s = lua_check_state(L, 1);
  const std::string file = luaL_checkstring(L, 2);
  opt_table(L, 3);
  RenderCache& view = render_state(L);
  render::Intrinsics K;
  Pose X_WC;
  read_view(L, 3, "tg.screenshot", K, X_WC, view.view_X_WC);
  const bool overlay = get_bool(L, 3, "overlay", false, "tg.screenshot");
  RenderCache& rc = cache_of(L);
  render::Frame f;
  rc.renderer->render(snapshot_of(rc, s), K, X_WC, f);
  if (overlay) draw_overlay(rc, s, f);
  report::write_png_rgb(file, f.width, f.height, f.rgb.data());
  return 0;
}

// tg.view{eye, target, width = 960, height = 720, fov_deg = 50}: the view of --screenshot,
// --frames and --video
int l_view(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  RenderCache& rc = render_state(L);
  read_view(L, 1, "tg.view", rc.view_K, rc.view_X_WC, default_view_pose());
  return 0;
}

// tg.video(file, {every = steps per frame (a real-time 30 fps video by default), width, height,
// eye, target, fov_deg}): a video of the simulation as it steps; `--video FILE` overrides the file.
int l_video(lua_State* L) {
  const std::string file = luaL_checkstring(L, 1);
  opt_table(L, 2);
  RenderCache& rc = render_state(L);
  if (rc.video) throw Error("tg.video: a video is already being written ('" + rc.video->path() + "')");
  const bool has_view = has_field(L, 2, "eye") || has_field(L, 2, "xyz") || has_field(L, 2, "width");
  if (has_view) read_view(L, 2, "tg.video", rc.view_K, rc.view_X_WC, rc.view_X_WC);
  const double every = get_number(L, 2, "every", 0, "tg.video");
  if (!(every >= 0 && every < 1e7)) throw Error("tg.video: every must be a number of steps >= 1");
  rc.video_every = static_cast<int>(every);
  rc.video_path = file;
  rc.video_done = false;
  return 0;
}

// tg.video_stop() -> frames: finishes the video now (tg.video's or --video's); later steps of
// any simulation add nothing to it (a scene's second episode, say)
int l_video_stop(lua_State* L) {
  RenderCache& rc = render_state(L);
  lua_Integer frames = 0;
  if (rc.video) {
    frames = rc.video->frames();
    rc.video_note = rc.video->path() + " (" + std::to_string(rc.video->frames()) + " frames)";
    rc.video.reset();
  }
  rc.video_done = true;
  lua_pushinteger(L, frames);
  return 1;
}

template <class T>
int gc(lua_State* L) {
  static_cast<T*>(lua_touserdata(L, 1))->~T();
  return 0;
}

void write_view(lua_State* L, const world::State& s, const std::string& path, bool overlay) {
  RenderCache& view = render_state(L);
  RenderCache& rc = cache_of(L);
  rc.renderer->render(snapshot_of(rc, s), view.view_K, view.view_X_WC, rc.view_frame);
  if (overlay) draw_overlay(rc, s, rc.view_frame);
  report::write_png_rgb(path, rc.view_frame.width, rc.view_frame.height, rc.view_frame.rgb.data());
}

int video_every(const RenderCache& rc, const world::State& s) {
  return rc.video_every > 0 ? rc.video_every : std::max(1, static_cast<int>(std::lround(s.model().settings.rate_hz / 30.0)));
}

void write_video_frame(lua_State* L, RenderCache& rc, const world::State& s, const std::string& path) {
  cache_of(L);
  // Codecs want even sizes: the last row / column of an odd view is cropped.
  const int w = rc.view_K.width & ~1, h = rc.view_K.height & ~1;
  if (!rc.video) rc.video = std::make_unique<report::VideoWriter>(path, w, h, s.model().settings.rate_hz / video_every(rc, s));
  rc.renderer->render(snapshot_of(rc, s), rc.view_K, rc.view_X_WC, rc.view_frame);
  draw_overlay(rc, s, rc.view_frame);
  if (w != rc.view_frame.width || h != rc.view_frame.height) {
    std::vector<std::uint8_t> even(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
    for (int r = 0; r < h; ++r)
      std::copy_n(rc.view_frame.rgb.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(rc.view_frame.width) * 3,
                  static_cast<std::size_t>(w) * 3, even.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(w) * 3);
    rc.video->write(even.data());
  } else {
    rc.video->write(rc.view_frame.rgb.data());
  }
}

}  // namespace

void screenshot_last_sim(lua_State* L, const std::string& path) {
  const auto& sims = runtime_of(L).impl().sims;
  const world::State* s = nullptr;
  for (auto it = sims.rbegin(); it != sims.rend() && !s; ++it) s = it->state.get();
  if (!s) throw Error("--screenshot: the scene left no open simulation to draw");
  write_view(L, *s, path, false);
}

void after_step(lua_State* L, const world::State& state) {
  Runtime& rt = runtime_of(L);
  Runtime::Impl& impl = rt.impl();
  const int every = rt.options().frames_every;
  const bool frames = every > 0 && !rt.options().frames_dir.empty();
  if (!impl.render && !frames && rt.options().video_path.empty()) return;
  RenderCache& rc = render_state(L);
  if (!rc.attached.empty()) render_attached(cache_of(L), state, false);
  if (frames && state.steps() % every == 0) {
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%06lld.png", impl.frames_written++);
    write_view(L, state, rt.options().frames_dir + name, true);
  }
  const std::string& video = rt.options().video_path.empty() ? rc.video_path : rt.options().video_path;
  if (!video.empty() && !rc.video_done && state.steps() % video_every(rc, state) == 0)
    write_video_frame(L, rc, state, video);
}

std::string close_video_file(lua_State* L) {
  const auto& rc = runtime_of(L).impl().render;
  if (rc && !rc->video && !rc->video_note.empty()) return rc->video_note;
  if (!rc || !rc->video) return "";
  const std::string note = rc->video->path() + " (" + std::to_string(rc->video->frames()) + " frames)";
  rc->video.reset();
  return note;
}

void open_render_bindings(lua_State* L) {
  const luaL_Reg fns[] = {{"camera", guarded<l_camera>}, {"screenshot", guarded<l_screenshot>},
                          {"view", guarded<l_view>},     {"video", guarded<l_video>},
                          {"video_stop", guarded<l_video_stop>},
                          {nullptr, nullptr}};
  luaL_setfuncs(L, fns, 0);
  const luaL_Reg cam[] = {{"capture", guarded<camera_capture>},         {"render", guarded<camera_render>},
                          {"frame", guarded<camera_frame>},             {"frame_count", guarded<camera_frame_count>},
                          {"last_time", guarded<camera_last_time>},     {"pose", guarded<camera_pose_l>},
                          {nullptr, nullptr}};
  const luaL_Reg frame[] = {{"save_color", guarded<frame_save_color>}, {"save_depth", guarded<frame_save_depth>},
                            {"save_info", guarded<frame_save_info>},   {"depth", guarded<frame_depth>},
                            {"id", guarded<frame_id>},                 {"size", guarded<frame_size>},
                            {nullptr, nullptr}};
  define_type(L, kCamera, cam, gc<CameraBox>);
  define_type(L, kFrame, frame, gc<FrameBox>);
}

void open_render_sim_bindings(lua_State* L) {
  const luaL_Reg sim[] = {{"attach_camera", guarded<sim_attach_camera>}, {"sense", guarded<sim_sense>}, {nullptr, nullptr}};
  add_methods(L, "tg.Sim", sim);
}

}  // namespace tg::script
