// Rendering from Lua: RGB-D cameras (tg.camera) and screenshots (tg.screenshot, tg.view, and
// `twinguard run --screenshot`). The renderer sees a snapshot of the world: the robots' visual
// geometry and the props at their current poses, never the physics engine itself.
#include <fstream>
#include <random>

#include "core/json.h"
#include "render/renderer.h"
#include "report/png.h"
#include "script/lua_support.h"
#include "sensors/depth_noise.h"
#include "world/state.h"

namespace tg::script {

struct RenderCache {
  std::unique_ptr<render::GlContext> gl;
  std::unique_ptr<render::Renderer> renderer;
  std::string why;  // when no context could be made
  const world::Model* model = nullptr;
  render::Snapshot snapshot;
  std::vector<std::pair<int, Pose>> link_instances;  // tree link, X_LS per instance (robots)
  std::vector<std::pair<int, Pose>> prop_instances;  // prop index, X_PS
};

namespace {

constexpr const char* kCamera = "tg.Camera";
constexpr const char* kFrame = "tg.Frame";

struct CameraBox {
  render::Intrinsics K;
  Pose X_WC = Pose::Identity();
  sensors::DepthNoise noise;
  std::mt19937_64 rng;
};

struct FrameBox {
  render::Frame frame;
  render::Intrinsics K;
  Pose X_WC = Pose::Identity();
};

render::MeshData mesh_for(const model::Shape& s) {
  switch (s.kind) {
    case model::ShapeKind::Box: return render::box_mesh(s.box_size);
    // Tessellation: at sensor resolutions a 10 cm sphere spans a few dozen pixels.
    case model::ShapeKind::Cylinder: return render::cylinder_mesh(s.radius, s.length, 20);
    case model::ShapeKind::Sphere: return render::sphere_mesh(s.radius, 16);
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
  }
  std::size_t k = 0;
  for (const auto& [li, X_LS] : c.link_instances) c.snapshot.instances[k++].X_WM = s.link_pose(li) * X_LS;
  for (const auto& [p, unused] : c.prop_instances) {
    render::Instance& inst = c.snapshot.instances[k++];
    if (s.prop_removed(p)) inst.X_WM.translation() = Vec3(1e6, 1e6, 1e6);  // out of every view
    else inst.X_WM = s.prop_pose(p);
  }
  return c.snapshot;
}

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

// tg.camera{...camera table..., noise = true, seed = 1} -> Camera
int l_camera(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const char* fn = "tg.camera";
  void* mem = lua_newuserdatauv(L, sizeof(CameraBox), 0);
  CameraBox* c = new (mem) CameraBox();
  luaL_setmetatable(L, kCamera);
  read_camera(L, 1, fn, c->K, c->X_WC);
  c->noise.enabled = get_bool(L, 1, "noise", true, fn);
  c->rng.seed(static_cast<std::uint64_t>(get_number(L, 1, "seed", static_cast<double>(runtime_of(L).options().seed), fn)));
  return 1;
}

// cam:capture(sim) -> Frame (colour, depth with the noise model, object ids)
int camera_capture(lua_State* L) {
  CameraBox& c = *static_cast<CameraBox*>(luaL_checkudata(L, 1, kCamera));
  const world::State& s = lua_check_state(L, 2);
  RenderCache& rc = cache_of(L);
  render::Frame f;
  {
    ScopedStage stage(const_cast<world::State&>(s).timings(), Stage::Sense);
    rc.renderer->render(snapshot_of(rc, s), c.K, c.X_WC, f);
    sensors::apply_depth_noise(f, c.K, c.noise, c.rng);
  }
  push_frame(L, std::move(f), c.K, c.X_WC);
  return 1;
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

// tg.screenshot(sim, file, [{eye, target, width = 960, height = 720, fov_deg = 50}]); without an
// eye (or xyz) the default three-quarter view of the cell.
int l_screenshot(lua_State* L) {
  const world::State& s = lua_check_state(L, 1);
  const std::string file = luaL_checkstring(L, 2);
  lua_settop(L, 3);
  if (lua_isnil(L, 3)) {
    lua_newtable(L);
    lua_replace(L, 3);
  }
  luaL_checktype(L, 3, LUA_TTABLE);
  for (const auto& [key, value] : {std::pair{"width", 960.0}, std::pair{"height", 720.0}, std::pair{"fov_deg", 50.0}})
    if (!has_field(L, 3, key)) {
      lua_pushnumber(L, value);
      lua_setfield(L, 3, key);
    }
  const bool default_view = !has_field(L, 3, "eye") && !has_field(L, 3, "xyz");
  render::Intrinsics K;
  Pose X_WC;
  read_camera(L, 3, "tg.screenshot", K, X_WC);
  if (default_view) X_WC = look_at(Vec3(2.4, -1.9, 2.1), Vec3(0.55, 0.0, 0.95));
  RenderCache& rc = cache_of(L);
  render::Frame f;
  rc.renderer->render(snapshot_of(rc, s), K, X_WC, f);
  report::write_png_rgb(file, f.width, f.height, f.rgb.data());
  return 0;
}

template <class T>
int gc(lua_State* L) {
  static_cast<T*>(lua_touserdata(L, 1))->~T();
  return 0;
}

}  // namespace

namespace {

void write_view(lua_State* L, const world::State& s, const std::string& path) {
  render::Intrinsics K;
  K.width = 960;
  K.height = 720;
  K.fx = K.fy = 0.5 * K.width / std::tan(0.5 * 50.0 * M_PI / 180.0);
  K.cx = 0.5 * (K.width - 1);
  K.cy = 0.5 * (K.height - 1);
  K.far_m = 20.0;
  RenderCache& rc = cache_of(L);
  render::Frame f;
  rc.renderer->render(snapshot_of(rc, s), K, look_at(Vec3(2.4, -1.9, 2.1), Vec3(0.55, 0.0, 0.95)), f);
  report::write_png_rgb(path, f.width, f.height, f.rgb.data());
}

}  // namespace

void screenshot_last_sim(lua_State* L, const std::string& path) {
  const auto& sims = runtime_of(L).impl().sims;
  const world::State* s = nullptr;
  for (auto it = sims.rbegin(); it != sims.rend() && !s; ++it) s = it->state.get();
  if (!s) throw Error("--screenshot: the scene left no open simulation to draw");
  write_view(L, *s, path);
}

void maybe_write_frame(lua_State* L, const world::State& state) {
  Runtime& rt = runtime_of(L);
  const int every = rt.options().frames_every;
  if (every <= 0 || rt.options().frames_dir.empty() || state.steps() % every != 0) return;
  char name[32];
  std::snprintf(name, sizeof name, "/frame_%06lld.png", rt.impl().frames_written++);
  write_view(L, state, rt.options().frames_dir + name);
}

void open_render_bindings(lua_State* L) {
  const luaL_Reg fns[] = {{"camera", guarded<l_camera>}, {"screenshot", guarded<l_screenshot>}, {nullptr, nullptr}};
  luaL_setfuncs(L, fns, 0);
  const luaL_Reg cam[] = {{"capture", guarded<camera_capture>}, {nullptr, nullptr}};
  const luaL_Reg frame[] = {{"save_color", guarded<frame_save_color>}, {"save_depth", guarded<frame_save_depth>},
                            {"save_info", guarded<frame_save_info>},   {"depth", guarded<frame_depth>},
                            {"id", guarded<frame_id>},                 {"size", guarded<frame_size>},
                            {nullptr, nullptr}};
  define_type(L, kCamera, cam, gc<CameraBox>);
  define_type(L, kFrame, frame, gc<FrameBox>);
}

}  // namespace tg::script
