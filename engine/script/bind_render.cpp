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
#include "twin/object_id.h"
#include "twin/twin.h"
#include "world/human.h"
#include "world/state.h"

namespace tg::script {

namespace {

constexpr const char* kCamera = "tg.Camera";
constexpr const char* kFrame = "tg.Frame";

}  // namespace


namespace {

struct CameraBox {
  std::shared_ptr<sensors::Camera> camera;
};

struct FrameBox {
  render::Frame frame;
  render::Intrinsics K;
  Pose X_WC = Pose::Identity();
};

}  // namespace

RenderCache& render_state(lua_State* L) {
  Runtime& rt = runtime_of(L);
  Runtime::Impl& impl = rt.impl();
  if (!impl.render) {
    impl.render = std::make_shared<RenderCache>();
    impl.render->view = std::make_shared<twin::ViewRecorder>();
    const RunOptions& o = rt.options();
    if (o.frames_every > 0 && !o.frames_dir.empty()) impl.render->view->frames(o.frames_dir, o.frames_every);
    if (!o.video_path.empty()) impl.render->view->force_video(o.video_path);
  }
  return *impl.render;
}

const std::shared_ptr<twin::RenderDevice>& device_of(lua_State* L) {
  RenderCache& c = render_state(L);
  if (!c.device && c.why.empty()) c.device = twin::RenderDevice::create(&c.why);
  if (!c.device) throw Error("rendering is not available: " + c.why);
  return c.device;
}

twin::Twin& rendering_twin(lua_State* L, int index) {
  twin::Twin& t = lua_check_twin(L, index);
  if (!t.device()) t.set_device(device_of(L));
  return t;
}

void provide_view_device(lua_State* L, twin::Twin& t) {
  if (!t.device() && render_state(L).view->active()) t.set_device(device_of(L));
}

namespace {

// The keys of a camera or a view: intrinsics (fx/fy/cx/cy or fov_deg), and a pose from
// eye + target or the pose keys (the camera frame: x right, y down, z forward).
constexpr Option kViewOptions[] = {
    {"width", Opt::Integer, "image width (px)"},
    {"height", Opt::Integer, "image height (px)"},
    {"fov_deg", Opt::Number, "horizontal field of view (degrees), when fx is not given", 0, "", 1, 179},
    {"fx", Opt::Number, "focal length in x (px)"},
    {"fy", Opt::Number, "focal length in y (px; default fx)"},
    {"cx", Opt::Number, "principal point x (px; default the centre)"},
    {"cy", Opt::Number, "principal point y (px; default the centre)"},
    {"near", Opt::Number, "near clipping distance (m)", 0.1},
    {"far", Opt::Number, "far clipping distance (m)", 20.0},
    {"eye", Opt::Vec3, "camera position, looking at target"},
    {"target", Opt::Vec3, "the point looked at (with eye)"},
};

constexpr Option kCameraOptions[] = {
    {"name", Opt::String, "the camera's name (in messages and frame files)"},
    {"link", Opt::String, "mount link: the pose is in that link's frame (default: fixed in the world)"},
    {"rate_hz", Opt::Number, "frame rate (Hz)", 30.0},
    {"noise", Opt::Bool, "the structured-light depth noise model", 1},
    {"seed", Opt::Number, "noise seed, a whole number (default: the run's --seed)", 0, "", 0},
    {"images", Opt::String, "\"all\" (colour, depth and object ids) or \"depth\" (depth alone, faster)", 0, "all"},
    {"faults", Opt::Table, "sensor faults {{kind, from, to, value}, ...} (see cam:fault)"},
};

constexpr Option kFaultOptions[] = {
    {"kind", Opt::String, "dropout, frozen, latency, nan_burst or noise (required)"},
    {"from", Opt::Number, "start time (s)", 0.0},
    {"to", Opt::Number, "end time (s, required): active for from <= t < to"},
    {"value", Opt::Number, "latency: delay (s, 0..1); nan_burst: fraction of pixels (0..1); noise: factor on sigma (1..100)"},
};

constexpr Option kScreenshotOptions[] = {
    {"overlay", Opt::Bool, "draw the time and the nearest human's distance"},
};

constexpr Option kVideoOptions[] = {
    {"every", Opt::Integer, "steps per frame (0: a real-time 30 fps video)", 0, "", 0, 1e7},
};

// Intrinsics and pose of a camera or view table; `K` holds the defaults of width and height,
// `fov_deg` that of the field of view.
void read_camera(const Options& o, double fov_deg, render::Intrinsics& K, Pose& X_WC) {
  K.width = o.integer("width", K.width);
  K.height = o.integer("height", K.height);
  const double fov = o.number("fov_deg", fov_deg);
  const double f = 0.5 * K.width / std::tan(0.5 * fov * M_PI / 180.0);
  K.fx = o.number("fx", f);
  K.fy = o.number("fy", K.fx);
  K.cx = o.number("cx", 0.5 * (K.width - 1));
  K.cy = o.number("cy", 0.5 * (K.height - 1));
  K.near_m = o.number("near");
  K.far_m = o.number("far");
  render::validate(K);
  if (o.has("eye")) {
    const Vec3 eye = o.vec3("eye", Vec3::Zero()), target = o.vec3("target", Vec3(1, 0, 0));
    if ((target - eye).norm() < 1e-9) throw Error(std::string(o.fn()) + ": eye and target must differ");
    X_WC = twin::look_at(eye, target);
  } else {
    X_WC = o.pose();
  }
}

// One fault table {kind, from = 0, to, value} at `index`; `fn` names it in messages.
sensors::Fault read_fault(lua_State* L, int index, const std::string& fn) {
  if (!lua_istable(L, index)) throw Error(fn + ": expected a table {kind, from, to, value}, got " + luaL_typename(L, index));
  const Options o(L, index, fn, kFaultOptions);
  if (!o.has("kind")) throw Error(fn + ": needs kind (dropout, frozen, latency, nan_burst or noise)");
  sensors::Fault f;
  f.kind = o.parse("kind", [](const std::string& k) { return sensors::parse_fault_kind(k); });
  if (!o.has("to")) throw Error(fn + ": needs to, the end time (s)");
  f.from_s = o.number("from");
  f.to_s = o.number("to");
  if (sensors::fault_has_value(f.kind)) {
    if (!o.has("value"))
      throw Error(fn + ": a " + sensors::fault_kind_name(f.kind) + " fault needs a value (" +
                  sensors::fault_value_doc(f.kind) + ")");
    f.value = o.number("value");
  }
  return f;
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
  const Options o(L, 1, "tg.camera", {kViewOptions, kPoseOptions, kCameraOptions});
  sensors::CameraSpec spec;
  read_camera(o, 58.0, spec.K, spec.X_MC);  // the Xtion's horizontal field of view
  spec.name = o.string("name");
  spec.link = o.string("link");
  spec.rate_hz = o.number("rate_hz");
  spec.noise.enabled = o.boolean("noise");
  const std::string images = o.string("images");
  if (images != "all" && images != "depth")
    throw Error("tg.camera: images must be \"all\" or \"depth\", got \"" + images + "\"");
  spec.images = images == "all" ? render::Images::All : render::Images::Depth;
  spec.seed = o.has("seed") ? static_cast<std::uint64_t>(o.number("seed")) : runtime_of(L).options().seed;
  if (o.push("faults") != LUA_TNIL) {
    const int list = lua_gettop(L);
    const lua_Integer n = luaL_len(L, list);
    for (lua_Integer i = 1; i <= n; ++i) {
      lua_geti(L, list, i);
      spec.faults.push_back(read_fault(L, -1, "tg.camera: faults[" + std::to_string(i) + "]"));
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
  void* mem = lua_newuserdatauv(L, sizeof(CameraBox), 0);
  CameraBox* c = new (mem) CameraBox();
  luaL_setmetatable(L, kCamera);
  c->camera = std::make_shared<sensors::Camera>(std::move(spec));
  return 1;
}

sensors::Camera& camera_arg(lua_State* L, int i) { return *static_cast<CameraBox*>(luaL_checkudata(L, i, kCamera))->camera; }

// cam:capture(sim) -> Frame now (colour, depth with the noise model, object ids), as the camera's
// faults deliver it (nil while none was delivered yet)
int camera_capture(lua_State* L) {
  sensors::Camera& c = camera_arg(L, 1);
  rendering_twin(L, 2).capture(c);
  if (c.frame_count() == 0) {
    lua_pushnil(L);
    return 1;
  }
  render::Frame copy = c.frame();
  push_frame(L, std::move(copy), c.spec().K, c.last_pose());
  return 1;
}

// cam:render(sim): a new frame into the camera's own buffers (read it with cam:frame())
int camera_render(lua_State* L) {
  rendering_twin(L, 2).capture(camera_arg(L, 1));
  return 0;
}

// cam:frame() -> the latest Frame (nil before the first)
int camera_frame(lua_State* L) {
  sensors::Camera& c = camera_arg(L, 1);
  if (c.frame_count() == 0) {
    lua_pushnil(L);
    return 1;
  }
  render::Frame copy = c.frame();
  push_frame(L, std::move(copy), c.spec().K, c.last_pose());
  return 1;
}

int camera_frame_count(lua_State* L) {
  lua_pushinteger(L, camera_arg(L, 1).frame_count());
  return 1;
}

int camera_last_time(lua_State* L) {
  lua_pushnumber(L, camera_arg(L, 1).last_time());
  return 1;
}

// cam:stamp() -> render time of the latest frame (-1 before the first); cam:fresh() -> whether
// it carries a new image (false while a frozen fault resends the last one)
int camera_stamp(lua_State* L) {
  lua_pushnumber(L, camera_arg(L, 1).stamp());
  return 1;
}

int camera_fresh(lua_State* L) {
  lua_pushboolean(L, camera_arg(L, 1).fresh());
  return 1;
}

// cam:fault{kind, from = 0, to, value}: one more fault for the camera's schedule
int camera_fault(lua_State* L) {
  sensors::Camera& c = camera_arg(L, 1);
  c.add_fault(read_fault(L, 2, "cam:fault"));
  return 0;
}

// cam:faults() -> {{kind, from, to, value}, ...}: the schedule (value only for the kinds that take one)
int camera_faults(lua_State* L) {
  const auto faults = camera_arg(L, 1).faults();
  lua_createtable(L, static_cast<int>(faults.size()), 0);
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const sensors::Fault& f = faults[i];
    lua_createtable(L, 0, 4);
    lua_pushstring(L, sensors::fault_kind_name(f.kind));
    lua_setfield(L, -2, "kind");
    lua_pushnumber(L, f.from_s);
    lua_setfield(L, -2, "from");
    lua_pushnumber(L, f.to_s);
    lua_setfield(L, -2, "to");
    if (sensors::fault_has_value(f.kind)) {
      lua_pushnumber(L, f.value);
      lua_setfield(L, -2, "value");
    }
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// cam:fault_counts() -> {dropped, frozen, late, nan_pixels, noisy}
int camera_fault_counts(lua_State* L) {
  const sensors::FaultCounts& n = camera_arg(L, 1).fault_counts();
  lua_createtable(L, 0, 5);
  for (const auto& [name, v] : {std::pair<const char*, long long>{"dropped", n.dropped}, {"frozen", n.frozen}, {"late", n.late},
                                {"nan_pixels", n.nan_pixels}, {"noisy", n.noisy}}) {
    lua_pushinteger(L, v);
    lua_setfield(L, -2, name);
  }
  return 1;
}

// cam:pose(sim) -> its pose in the world for that simulation's state
int camera_pose_l(lua_State* L) {
  sensors::Camera& c = camera_arg(L, 1);
  push_pose(L, lua_check_twin(L, 2).camera_pose(c));
  return 1;
}

// sim:sense(): renders every attached camera now, whether or not a frame is due, and runs the
// perception of those cameras on them
int sim_sense(lua_State* L) {
  rendering_twin(L, 1).sense_and_perceive(true);
  return 0;
}

// sim:attach_camera(cam): the simulation renders it on every frame tick (rate_hz) as it steps
int sim_attach_camera(lua_State* L) {
  twin::Twin& t = lua_check_twin(L, 1);
  const auto cam = check_camera(L, 2);
  twin::mount_link(t.model(), cam->spec());  // an unknown link fails before EGL is asked for
  rendering_twin(L, 1).attach_camera(cam);   // fails clearly without EGL
  return 0;
}

FrameBox& check_frame(lua_State* L, int i) { return *static_cast<FrameBox*>(luaL_checkudata(L, i, kFrame)); }

// A frame's colour and object ids, which a depth-only camera does not render.
void require_all_images(const FrameBox& b, const char* fn) {
  if (b.frame.rgb.empty() || b.frame.ids.empty())
    throw Error(std::string(fn) + ": this frame has depth only; its camera renders colour and object ids with images = \"all\" (tg.camera)");
}

int frame_save_color(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  require_all_images(b, "frame:save_color");
  report::write_png_rgb(writable_path(L, luaL_checkstring(L, 2), "frame:save_color"), b.frame.width, b.frame.height,
                        b.frame.rgb.data());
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
  report::write_png_gray16(writable_path(L, luaL_checkstring(L, 2), "frame:save_depth"), b.frame.width, b.frame.height,
                           mm.data());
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
  write_text_file(writable_path(L, luaL_checkstring(L, 2), "frame:save_info"), j.str());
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

// frame:object(u, v) -> kind ("background", "link", "floor", "prop", "human"), index (1-based
// tree link, prop or human; nil for the background and the floor), segment (a human's capsule
// by name, "torso", "hand_r", ...)
int frame_object(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  require_all_images(b, "frame:object");
  const twin::ObjectId id = twin::decode_object(b.frame.ids[pixel(L, b)]);
  lua_pushstring(L, twin::object_kind_name(id.kind));
  if (id.index >= 0) lua_pushinteger(L, id.index + 1);
  else lua_pushnil(L);
  if (id.kind == twin::ObjectKind::Human && id.segment >= 0 && id.segment <= world::kHumanBoxSegment)
    lua_pushstring(L, world::human_part_name(id.segment));
  else lua_pushnil(L);
  return 3;
}

int frame_size(lua_State* L) {
  FrameBox& b = check_frame(L, 1);
  lua_pushinteger(L, b.frame.width);
  lua_pushinteger(L, b.frame.height);
  return 2;
}

// A view for screenshots, frame sequences and videos: width = 960, height = 720, fov_deg = 50 and
// eye/target (or xyz + rpy|quat); without eye or xyz, `fallback_X`.
void read_view(const Options& o, render::Intrinsics& K, Pose& X_WC, const Pose fallback_X) {
  K.width = 960;
  K.height = 720;
  const bool own_pose = o.has("eye") || o.has("xyz") || o.has("pos");
  read_camera(o, 50.0, K, X_WC);
  if (!own_pose) X_WC = fallback_X;
}

// tg.screenshot(sim, file, [{eye, target, width, height, fov_deg, overlay = false}]): without a
// pose, the tg.view pose (the default three-quarter view of the cell unless a scene set one).
int l_screenshot(lua_State* L) {
  const std::string file = writable_path(L, luaL_checkstring(L, 2), "tg.screenshot");
  const Options o(L, 3, "tg.screenshot", {kViewOptions, kPoseOptions, kScreenshotOptions});
  twin::Twin& t = rendering_twin(L, 1);
  twin::ViewRecorder& view = *render_state(L).view;
  render::Intrinsics K;
  Pose X_WC;
  read_view(o, K, X_WC, view.view_pose());
  const bool overlay = o.boolean("overlay");
  render::Frame f;
  view.draw(*t.device(), t.model_ptr(), t.state(), K, X_WC, overlay, f);
  report::write_png_rgb(file, f.width, f.height, f.rgb.data());
  return 0;
}

// tg.view{eye, target, width = 960, height = 720, fov_deg = 50}: the view of --screenshot,
// --frames and --video
int l_view(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const Options o(L, 1, "tg.view", {kViewOptions, kPoseOptions});
  render::Intrinsics K;
  Pose X_WC;
  read_view(o, K, X_WC, twin::default_view_pose());
  render_state(L).view->set_view(K, X_WC);
  return 0;
}

// tg.video(file, {every = steps per frame (a real-time 30 fps video by default), width, height,
// eye, target, fov_deg}): a video of the simulation as it steps; `--video FILE` overrides the file.
int l_video(lua_State* L) {
  const std::string file = writable_path(L, luaL_checkstring(L, 1), "tg.video");
  const Options o(L, 2, "tg.video", {kViewOptions, kPoseOptions, kVideoOptions});
  twin::ViewRecorder& view = *render_state(L).view;
  const bool has_view = o.has("eye") || o.has("xyz") || o.has("width");
  render::Intrinsics K = view.view_K();
  Pose X_WC = view.view_pose();
  if (has_view) read_view(o, K, X_WC, X_WC);
  view.video(file, o.integer("every"));
  if (has_view) view.set_view(K, X_WC);
  return 0;
}

// tg.video_stop() -> frames: finishes the video now (tg.video's or --video's); later steps of
// any simulation add nothing to it (a scene's second episode, say)
int l_video_stop(lua_State* L) {
  twin::ViewRecorder& view = *render_state(L).view;
  const lua_Integer frames = view.video_frames();
  view.stop_video();
  lua_pushinteger(L, frames);
  return 1;
}

template <class T>
int gc(lua_State* L) {
  static_cast<T*>(lua_touserdata(L, 1))->~T();
  return 0;
}

}  // namespace

std::shared_ptr<sensors::Camera> check_camera(lua_State* L, int i) {
  return static_cast<CameraBox*>(luaL_checkudata(L, i, kCamera))->camera;
}

void screenshot_last_sim(lua_State* L, const std::string& path) {
  const Runtime::Impl& impl = runtime_of(L).impl();
  std::shared_ptr<twin::Twin> t;
  for (auto it = impl.sims.rbegin(); it != impl.sims.rend() && !t; ++it) t = it->twin;
  if (!t) t = impl.last_closed;
  if (!t) throw Error("--screenshot: the scene ran no simulation to draw");
  render_state(L).view->screenshot(*device_of(L), t->model_ptr(), t->state(), path, false);
}

std::string close_video_file(lua_State* L) {
  const auto& rc = runtime_of(L).impl().render;
  return rc ? rc->view->finish() : std::string();
}

long long frames_written_of(lua_State* L) {
  const auto& rc = runtime_of(L).impl().render;
  return rc ? rc->view->frames_written() : 0;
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
                          {"stamp", guarded<camera_stamp>},             {"fresh", guarded<camera_fresh>},
                          {"fault", guarded<camera_fault>},             {"faults", guarded<camera_faults>},
                          {"fault_counts", guarded<camera_fault_counts>},
                          {nullptr, nullptr}};
  const luaL_Reg frame[] = {{"save_color", guarded<frame_save_color>}, {"save_depth", guarded<frame_save_depth>},
                            {"save_info", guarded<frame_save_info>},   {"depth", guarded<frame_depth>},
                            {"object", guarded<frame_object>},         {"size", guarded<frame_size>},
                            {nullptr, nullptr}};
  define_type(L, kCamera, cam, gc<CameraBox>);
  define_type(L, kFrame, frame, gc<FrameBox>);
}

void open_render_sim_bindings(lua_State* L) {
  const luaL_Reg sim[] = {{"attach_camera", guarded<sim_attach_camera>}, {"sense", guarded<sim_sense>}, {nullptr, nullptr}};
  add_methods(L, "tg.Sim", sim);
}

}  // namespace tg::script
