// Perception from Lua: tg.perception(sim, cameras, {...}) runs the chain of the paper's section
// 3.1 (engine/perception) on every frame set the simulation renders of those cameras. Only the
// depth images reach it; the robot's own link volumes (from its joint state) are what the
// self-filter removes. Its obstacles are plain volumes for the distance queries and controller.
#include <algorithm>
#include <cmath>

#include "perception/pipeline.h"
#include "recorded/perceive.h"
#include "recorded/recorded.h"
#include "script/lua_support.h"
#include "script/render_state.h"
#include "twin/twin.h"

namespace tg::script {
namespace {

constexpr const char* kPerception = "tg.Perception";

struct PerceptionUd {
  std::shared_ptr<twin::PerceptionUnit> unit;
  std::weak_ptr<twin::Twin> twin;
};

struct Checked {
  twin::PerceptionUnit& unit;
  twin::Twin& twin;
};

Checked check(lua_State* L, int i) {
  PerceptionUd& u = *static_cast<PerceptionUd*>(luaL_checkudata(L, i, kPerception));
  auto t = u.twin.lock();
  if (!t || !sim_is_open(L, &t->state())) throw Error("perception: its simulation was closed");
  return {*u.unit, *t};
}

// The perception parameters by their names (perception::set_param and validate hold their rules).
OptionList param_options() {
  static const std::vector<Option> options = [] {
    std::vector<Option> o;
    for (const std::string& name : perception::param_names())
      o.push_back({name.c_str(), Opt::Number, "a perception parameter (docs/perception.md)"});
    return o;
  }();
  return options;
}

constexpr Option kPerceptionOptions[] = {
    {"background_frames", Opt::Integer, "noisy frames of the empty cell per camera", 10},
    {"hide", Opt::Strings, "props left out of the background (objects to perceive)"},
};

constexpr Option kPerceiveOptions[] = {
    {"inputs", Opt::Strings, "depth PNGs and PCD clouds, one frame each (required)"},
    {"out", Opt::String, "folder for the clusters, volumes and overlays (required)"},
    {"intrinsics", Opt::String, "JSON for every PNG without an X.json beside it"},
    {"depth_scale", Opt::Number, "depth units per metre, overriding the JSON's"},
    {"trajectory", Opt::String, "Redwood .log: the pose of each depth frame"},
    {"background", Opt::Strings, "depth PNGs (or folders of them) of the scene without the obstacles"},
    {"independent", Opt::Bool, "unrelated frames: no tracking from one to the next"},
    {"cameras", Opt::Integer, "the PNGs come in frame sets of this many cameras", 1},
    {"crop", Opt::Numbers, "{xmin, xmax, ymin, ymax, zmin, zmax}: keep the points inside this box (m)"},
    {"crop_frame", Opt::String, "the crop box's frame: 'cloud' (default: as stored, the camera's) or 'world'"},
    {"remove_plane", Opt::Number, "remove planes (PCL's RANSAC) of the points within this distance (m)"},
    {"planes", Opt::Integer, "with remove_plane: how many planes at most (default 1)"},
    {"plane_min_points", Opt::Integer, "with remove_plane: a plane of fewer points stays (default 1000)"},
    {"top_view", Opt::String, "a cloud's top view: 'cloud' or 'world' (default: world with a VIEWPOINT)"},
};

void read_params(const Options& o, perception::PerceptionParams& p) {
  for (const Option& k : param_options())
    if (o.has(k.key)) perception::set_param(p, k.key, o.number(k.key));
}

// tg.perception(sim, {cameras}, {background_frames = 10, bg_threshold = 0.03, bg_threshold_z2 =
// 0.012, min_depth = 0.3, max_depth = 6, voxel = 0.02, self_margin = 0.03, self_margin_z2 =
// 0.008, tolerance = 0.05, min_points = 20, max_points = 1e6, r_init, r_step, n_max,
// match_distance, drop_distance, max_missed, inflate = 0.02, hide = {prop names}}) -> Perception:
// the chain runs in the simulation's step on every frame set of those cameras.
int l_perception(lua_State* L) {
  const auto t = lua_check_twin_ptr(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  const Options o(L, 3, "tg.perception", {kPerceptionOptions, param_options()});
  twin::PerceptionSetup setup;
  read_params(o, setup.params);
  setup.background_frames = o.integer("background_frames");
  for (const std::string& name : o.strings("hide")) {
    const int prop = t->model().find_prop(name);
    if (prop < 0) throw Error("tg.perception: hide: unknown prop '" + name + "'");
    setup.hidden_props.push_back(prop);
  }
  twin::validate(setup);
  std::vector<std::shared_ptr<sensors::Camera>> cams;
  const int n = static_cast<int>(luaL_len(L, 2));
  if (n < 1) throw Error("tg.perception: needs a list of at least one camera");
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, 2, i);
    cams.push_back(check_camera(L, -1));
    lua_pop(L, 1);
  }
  rendering_twin(L, 1);
  auto unit = t->attach_perception(std::move(cams), setup);
  PerceptionUd* ud = new_box<PerceptionUd>(L, kPerception);
  ud->unit = std::move(unit);
  ud->twin = t;
  return 1;
}

// perc:update(): the chain now on the cameras' latest frames
int perc_update(lua_State* L) {
  Checked c = check(L, 1);
  c.twin.perceive(c.unit);
  return 0;
}

// perc:obstacles() -> {{points, radius, id, speed, coasting}, ...}: this frame's tracked volumes
// (inflated); speed in m/s (nil for a track born this frame set), coasting when the self-filter
// hides the track's cluster
int perc_obstacles(lua_State* L) {
  twin::PerceptionUnit& b = check(L, 1).unit;
  const auto& obs = b.chain().obstacles();
  const auto speeds = b.chain().obstacle_speeds();
  lua_createtable(L, static_cast<int>(obs.size()), 0);
  for (std::size_t k = 0; k < obs.size(); ++k) {
    lua_push_volume(L, obs[k]);
    lua_pushinteger(L, b.chain().tracks()[k].id);
    lua_setfield(L, -2, "id");
    if (std::isfinite(speeds[k])) {
      lua_pushnumber(L, speeds[k]);
      lua_setfield(L, -2, "speed");
    }
    lua_pushboolean(L, b.chain().tracks()[k].coasting);
    lua_setfield(L, -2, "coasting");
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  return 1;
}

// perc:filter_stats() -> {removed_near_person, removed_near_person_total, coasting,
// coasting_tracks, hidden_s}: the self-filter's accounting (this frame set, and so far)
int perc_filter_stats(lua_State* L) {
  const perception::Perception& c = check(L, 1).unit.chain();
  lua_createtable(L, 0, 5);
  lua_pushinteger(L, c.removed_near_person());
  lua_setfield(L, -2, "removed_near_person");
  lua_pushinteger(L, c.removed_near_person_total());
  lua_setfield(L, -2, "removed_near_person_total");
  lua_pushboolean(L, c.coasting());
  lua_setfield(L, -2, "coasting");
  lua_pushinteger(L, c.coasting_tracks());
  lua_setfield(L, -2, "coasting_tracks");
  lua_pushnumber(L, c.hidden_s());
  lua_setfield(L, -2, "hidden_s");
  return 1;
}

void push_points(lua_State* L, std::span<const Vec3> pts) {
  lua_createtable(L, static_cast<int>(pts.size()), 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    push_vec3(L, pts[i]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
}

// perc:clusters() -> {{points}, ...}; perc:cloud() -> {points} (after the self-filter)
int perc_clusters(lua_State* L) {
  twin::PerceptionUnit& b = check(L, 1).unit;
  const auto& cl = b.chain().clusters();
  lua_createtable(L, cl.cluster_count(), 0);
  for (int k = 0; k < cl.cluster_count(); ++k) {
    lua_createtable(L, static_cast<int>(cl.cluster(k).size()), 0);
    int j = 1;
    for (int i : cl.cluster(k)) {
      push_vec3(L, b.chain().cloud()[static_cast<std::size_t>(i)]);
      lua_rawseti(L, -2, j++);
    }
    lua_rawseti(L, -2, k + 1);
  }
  return 1;
}

int perc_cloud(lua_State* L) {
  push_points(L, check(L, 1).unit.chain().cloud());
  return 1;
}

// {name = {mean_ms, std_ms, max_ms, count}} of each stage.
void push_stages(lua_State* L, std::span<const std::pair<std::string, const StageStats*>> stages) {
  lua_newtable(L);
  for (const auto& [name, st] : stages) {
    lua_createtable(L, 0, 4);
    lua_pushnumber(L, st->mean_s() * 1e3);
    lua_setfield(L, -2, "mean_ms");
    lua_pushnumber(L, st->stddev_s() * 1e3);
    lua_setfield(L, -2, "std_ms");
    lua_pushnumber(L, st->max_s * 1e3);
    lua_setfield(L, -2, "max_ms");
    lua_pushinteger(L, st->count);
    lua_setfield(L, -2, "count");
    lua_setfield(L, -2, name.c_str());
  }
}

// perc:timings() -> {background, self_filter, cloud, clustering, volumes, total = {mean_ms, std_ms, max_ms, count}}
void push_timings(lua_State* L, const perception::PerceptionTimings& t) {
  const std::pair<std::string, const StageStats*> stages[] = {{"background", &t.background}, {"self_filter", &t.self_filter},
                                                              {"cloud", &t.cloud},           {"clustering", &t.clustering},
                                                              {"volumes", &t.volumes},       {"total", &t.total}};
  push_stages(L, stages);
}

int perc_timings(lua_State* L) {
  push_timings(L, check(L, 1).unit.chain().timings());
  return 1;
}

// perc:stats() -> {updates, foreground_pixels, points, filtered_points, clusters, tracks}
int perc_stats(lua_State* L) {
  twin::PerceptionUnit& b = check(L, 1).unit;
  lua_createtable(L, 0, 6);
  lua_pushinteger(L, b.updates());
  lua_setfield(L, -2, "updates");
  lua_pushinteger(L, b.chain().foreground_pixels());
  lua_setfield(L, -2, "foreground_pixels");
  lua_pushinteger(L, b.chain().points_before_filter());
  lua_setfield(L, -2, "points");
  lua_pushinteger(L, static_cast<lua_Integer>(b.chain().cloud().size()));
  lua_setfield(L, -2, "filtered_points");
  lua_pushinteger(L, b.chain().clusters().cluster_count());
  lua_setfield(L, -2, "clusters");
  lua_pushinteger(L, static_cast<lua_Integer>(b.chain().tracks().size()));
  lua_setfield(L, -2, "tracks");
  return 1;
}

void set_integer(lua_State* L, const char* key, long long v) {
  lua_pushinteger(L, static_cast<lua_Integer>(v));
  lua_setfield(L, -2, key);
}

// tg.perceive{inputs = {files}, out = DIR, intrinsics, depth_scale, trajectory, background =
// {files}, independent, crop = {xmin, xmax, ymin, ymax, zmin, zmax}, crop_frame, remove_plane,
// planes, plane_min_points, top_view, <tg.perception options>} -> {frames = {{input, counts...,
// planes = {{points, coefficients}}, clusters = {sizes, largest first}, volumes = {{points,
// radius, id, cluster}}, total_ms}}, timings = {the stages that ran}}: `twinguard perceive`
// (cameras = N: the depth PNGs are frame sets of N cameras)
int l_perceive(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const Options opt(L, 1, "tg.perceive", {kPerceiveOptions, param_options()});
  recorded::PerceiveOptions o;
  o.inputs = opt.strings("inputs");
  o.background = opt.strings("background");
  o.out_dir = opt.string("out");
  if (!o.out_dir.empty()) writable_path(L, o.out_dir, "tg.perceive");
  o.intrinsics = opt.string("intrinsics");
  o.trajectory = opt.string("trajectory");
  if (opt.has("depth_scale")) o.depth_scale = opt.number("depth_scale");
  o.independent = opt.boolean("independent");
  o.cameras = opt.integer("cameras");
  if (opt.has("crop")) {
    const std::vector<double> b = opt.numbers("crop");
    if (b.size() != 6) throw Error("tg.perceive: crop must be {xmin, xmax, ymin, ymax, zmin, zmax}, got " + std::to_string(b.size()) + " numbers");
    o.crop = recorded::CropBox{Vec3(b[0], b[2], b[4]), Vec3(b[1], b[3], b[5])};
  }
  if (opt.has("crop_frame")) o.crop_frame = recorded::parse_frame(opt.string("crop_frame"), "tg.perceive: crop_frame");
  if (opt.has("top_view")) o.top_view = recorded::parse_frame(opt.string("top_view"), "tg.perceive: top_view");
  if (opt.has("remove_plane")) o.plane_tolerance = opt.number("remove_plane");
  if (opt.has("planes")) o.planes = opt.integer("planes");
  if (opt.has("plane_min_points")) o.plane_min_points = opt.integer("plane_min_points");
  o.min_depth_given = opt.has("min_depth");
  o.max_depth_given = opt.has("max_depth");
  read_params(opt, o.params);
  for (const Option& k : param_options())
    if (opt.has(k.key)) o.params_given.emplace_back(k.key);
  const recorded::PerceiveResult r = recorded::perceive(o, nullptr);  // recorded::validate(o) first
  lua_createtable(L, 0, 2);
  lua_createtable(L, static_cast<int>(r.frames.size()), 0);
  for (std::size_t f = 0; f < r.frames.size(); ++f) {
    const recorded::FrameResult& fr = r.frames[f];
    lua_createtable(L, 0, 12);
    lua_pushstring(L, fr.input.c_str());
    lua_setfield(L, -2, "input");
    if (fr.cloud_file) {
      set_integer(L, "points_read", fr.points_read);
      set_integer(L, "non_finite", fr.non_finite);
    } else {
      set_integer(L, "valid_pixels", fr.valid_pixels);
      set_integer(L, "foreground_pixels", fr.foreground);
    }
    set_integer(L, "outside_depth", fr.outside_depth);
    set_integer(L, "outside_crop", fr.outside_crop);
    set_integer(L, "voxels", fr.voxels);
    set_integer(L, "clustered_points", fr.clustered);
    lua_createtable(L, static_cast<int>(fr.planes.size()), 0);
    for (std::size_t k = 0; k < fr.planes.size(); ++k) {
      lua_createtable(L, 0, 2);
      set_integer(L, "points", fr.planes[k].points);
      lua_createtable(L, 4, 0);
      for (int i = 0; i < 4; ++i) {
        lua_pushnumber(L, fr.planes[k].coefficients[i]);
        lua_rawseti(L, -2, i + 1);
      }
      lua_setfield(L, -2, "coefficients");
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "planes");
    lua_pushnumber(L, fr.total_ms);
    lua_setfield(L, -2, "total_ms");
    lua_createtable(L, static_cast<int>(fr.cluster_sizes.size()), 0);
    for (std::size_t k = 0; k < fr.cluster_sizes.size(); ++k) {
      lua_pushinteger(L, fr.cluster_sizes[k]);
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "clusters");
    lua_createtable(L, static_cast<int>(fr.volumes.size()), 0);
    for (std::size_t k = 0; k < fr.volumes.size(); ++k) {
      lua_push_volume(L, fr.volumes[k]);
      set_integer(L, "id", fr.track_ids[k]);
      set_integer(L, "cluster", fr.volume_labels[k]);
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "volumes");
    lua_rawseti(L, -2, static_cast<lua_Integer>(f + 1));
  }
  lua_setfield(L, -2, "frames");
  std::vector<std::pair<std::string, const StageStats*>> stages;
  for (const recorded::NamedStage& s : r.stages) stages.emplace_back(s.name, &s.stats);
  push_stages(L, stages);
  lua_setfield(L, -2, "timings");
  return 1;
}

// tg.read_pcd(path) -> {points}, dropped, viewpoint: a PCD cloud through PCL's IO, its points
// as stored (the sensor's frame; non-finite points left out) and its VIEWPOINT {tx, ty, tz, qw,
// qx, qy, qz}, the sensor's pose in the world
int l_read_pcd(lua_State* L) {
  const recorded::Cloud c = recorded::read_pcd(luaL_checkstring(L, 1));
  push_points(L, c.points);
  lua_pushinteger(L, c.dropped);
  const Eigen::Quaterniond q(c.X_WS.linear());
  const double vp[7] = {c.X_WS.translation().x(), c.X_WS.translation().y(), c.X_WS.translation().z(), q.w(), q.x(), q.y(), q.z()};
  lua_createtable(L, 7, 0);
  for (int k = 0; k < 7; ++k) {
    lua_pushnumber(L, vp[k]);
    lua_rawseti(L, -2, k + 1);
  }
  return 3;
}

}  // namespace

std::shared_ptr<twin::PerceptionUnit> lua_check_perception(lua_State* L, int index) {
  check(L, index);
  return static_cast<PerceptionUd*>(luaL_checkudata(L, index, kPerception))->unit;
}

void open_perception_bindings(lua_State* L) {
  lua_getglobal(L, "tg");
  const luaL_Reg fns[] = {{"perception", guarded<l_perception>},
                          {"perceive", guarded<l_perceive>},
                          {"read_pcd", guarded<l_read_pcd>},
                          {nullptr, nullptr}};
  luaL_setfuncs(L, fns, 0);
  lua_pop(L, 1);
  const luaL_Reg methods[] = {{"update", guarded<perc_update>},     {"obstacles", guarded<perc_obstacles>},
                              {"clusters", guarded<perc_clusters>}, {"cloud", guarded<perc_cloud>},
                              {"timings", guarded<perc_timings>},   {"stats", guarded<perc_stats>},
                              {"filter_stats", guarded<perc_filter_stats>},
                              {nullptr, nullptr}};
  define_type(L, kPerception, methods, gc_box<PerceptionUd>);
}

}  // namespace tg::script
