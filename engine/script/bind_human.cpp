// Humans from Lua: tg.add_human (scene building), sim:human(name) -> tg.Human, whose methods
// queue motions (walk_to, turn, reach, lower, stand, leave, play_bvh) on the simulation's
// timeline and read the ground-truth body (points, capsules, volumes); sim:human_distance()
// is the true human-robot distance that metrics and tests compare perception against.
#include <cmath>
#include <limits>

#include "model/bvh.h"
#include "script/lua_support.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg::script {
namespace {

constexpr const char* kHuman = "tg.Human";

struct HumanBox {
  std::weak_ptr<world::State> state;
  int human = -1;
  std::string name;
};

std::pair<world::State&, int> check_human(lua_State* L, int i) {
  HumanBox& b = *static_cast<HumanBox*>(luaL_checkudata(L, i, kHuman));
  auto s = b.state.lock();
  if (!s || !sim_is_open(L, s.get())) throw Error("human '" + b.name + "': its simulation was closed");
  return {*s, b.human};
}

// A point given as {x, y} (on the floor) or {x, y, z}.
Vec3 check_point(lua_State* L, int i, const char* fn) {
  luaL_checktype(L, i, LUA_TTABLE);
  const int n = static_cast<int>(luaL_len(L, i));
  if (n != 2 && n != 3) throw Error(std::string(fn) + ": expected a point {x, y} or {x, y, z}");
  const VecX v = check_vector(L, i, n, fn);
  if (!v.allFinite()) throw Error(std::string(fn) + ": the point has a non-finite coordinate");
  if (v.cwiseAbs().maxCoeff() > 1e4) throw Error(std::string(fn) + ": the point lies beyond 10 km of the origin");
  return Vec3(v[0], v[1], n == 3 ? v[2] : 0.0);
}

int check_arm(lua_State* L, int i, const char* fn) {
  try {
    return world::parse_arm(luaL_checkstring(L, i));
  } catch (const Error& e) {
    throw Error(std::string(fn) + ": " + e.what());
  }
}

double opt_duration(lua_State* L, int i, double fallback, const char* fn) {
  const double d = luaL_optnumber(L, i, fallback);
  if (!(std::isfinite(d) && d >= 0.0 && d <= 86400.0))
    throw Error(std::string(fn) + ": duration must be a number of seconds from 0 to 86400 (a day), got " + number_text(d));
  return d;
}

constexpr Option kHumanOptions[] = {
    {"name", Opt::String, "the human's name (required, unique)"},
    {"height", Opt::Number, "m; every length and radius scales with it", 1.75},
    {"xyz", Opt::Vec3, "start on the floor (z is ignored)"},
    {"heading_deg", Opt::Number, "yaw of the body's forward axis (degrees)"},
    {"color", Opt::Rgba, "skin colour {r, g, b[, a]}"},
    {"present", Opt::Bool, "in the cell from the start (false: arrives with a motion)", 1},
    {"box", Opt::Vec3, "a box it can carry (human:carry): {length along the forearm, width, height} in m"},
    {"box_hand", Opt::String, "the hand that holds the box: 'left' or 'right' (default)"},
    {"box_color", Opt::Rgba, "the box's colour {r, g, b[, a]}"},
};

// tg.add_human{name =, height = 1.75, xyz = {x, y, 0}, heading_deg = 0, color =, present = true}
int l_add_human(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const Options o(L, 1, "tg.add_human", kHumanOptions);
  if (runtime_of(L).options().worker_model) {
    lua_getfield(L, 1, "name");
    return 1;
  }
  world::HumanSpec h;
  h.name = o.string("name");
  h.height = o.number("height");
  h.start = o.vec3("xyz", Vec3::Zero());
  h.heading = o.number("heading_deg") * M_PI / 180.0;
  h.rgba = o.rgba("color", h.rgba);
  h.present = o.boolean("present");
  h.box = o.vec3("box", Vec3::Zero());
  if (o.has("box") && !h.has_box())
    throw Error("tg.add_human: human '" + h.name + "': box sides must be > 0 m ({length, width, height})");
  if (o.has("box_hand")) {
    try {
      h.box_hand = world::parse_arm(o.string("box_hand"));
    } catch (const Error& e) {
      throw Error("tg.add_human: box_hand: " + std::string(e.what()));
    }
  }
  h.box_rgba = o.rgba("box_color", h.box_rgba);
  runtime_of(L).impl().builder.add_human(h);
  lua_pushstring(L, h.name.c_str());
  return 1;
}

void push_human(lua_State* L, const std::shared_ptr<world::State>& s, int h) {
  void* mem = lua_newuserdatauv(L, sizeof(HumanBox), 0);
  HumanBox* box = new (mem) HumanBox();
  luaL_setmetatable(L, kHuman);
  box->state = s;
  box->human = h;
  box->name = s->model().humans[static_cast<std::size_t>(h)].name;
}

// sim:human(name) -> Human
int sim_human(lua_State* L) {
  const auto s = lua_check_state_ptr(L, 1);
  const std::string name = luaL_checkstring(L, 2);
  const int h = s->model().find_human(name);
  if (h < 0) {
    std::string known;
    for (const auto& spec : s->model().humans) known += (known.empty() ? "" : ", ") + spec.name;
    throw Error("unknown human '" + name + "'" + (known.empty() ? " (the scene has none)" : "; humans are: " + known));
  }
  push_human(L, s, h);
  return 1;
}

// sim:humans() -> {Human, ...}
int sim_humans(lua_State* L) {
  const auto s = lua_check_state_ptr(L, 1);
  lua_createtable(L, s->human_count(), 0);
  for (int h = 0; h < s->human_count(); ++h) {
    push_human(L, s, h);
    lua_rawseti(L, -2, h + 1);
  }
  return 1;
}

// sim:human_volumes() -> capsules of all present humans as volumes {points, radius, human, segment}
int sim_human_volumes(lua_State* L) {
  const world::State& s = lua_check_state(L, 1);
  std::vector<geometry::Volume> vols;
  std::vector<std::pair<int, int>> ids;
  world::human_volumes(s, vols, &ids);
  lua_createtable(L, static_cast<int>(vols.size()), 0);
  for (std::size_t i = 0; i < vols.size(); ++i) {
    lua_push_volume(L, vols[i]);
    lua_pushstring(L, s.model().humans[static_cast<std::size_t>(ids[i].first)].name.c_str());
    lua_setfield(L, -2, "human");
    lua_pushstring(L, world::human_part_name(ids[i].second));
    lua_setfield(L, -2, "segment");
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// sim:human_distance() -> {distance, link, human, segment, link_point, human_point}: the true
// smallest distance between any robot link volume and any present human capsule (distance =
// inf and no names when no human is present).
int sim_human_distance(lua_State* L) {
  const world::State& s = lua_check_state(L, 1);
  const world::HumanDistance best = world::nearest_human(lua_proximity(L, 1), s);
  lua_createtable(L, 0, 6);
  lua_pushnumber(L, best.distance);
  lua_setfield(L, -2, "distance");
  if (best.link >= 0) {
    lua_pushstring(L, s.model().tree.link(best.link).name.c_str());
    lua_setfield(L, -2, "link");
    lua_pushstring(L, s.model().humans[static_cast<std::size_t>(best.human)].name.c_str());
    lua_setfield(L, -2, "human");
    lua_pushstring(L, world::human_part_name(best.segment));
    lua_setfield(L, -2, "segment");
    push_vec3(L, best.link_point);
    lua_setfield(L, -2, "link_point");
    push_vec3(L, best.human_point);
    lua_setfield(L, -2, "human_point");
  }
  return 1;
}

// After editing a timeline: the human's pose at the current time (and its bodies) follow.
int finish(lua_State* L, world::State& s, double end) {
  s.refresh_humans();
  lua_pushnumber(L, end);
  return 1;
}

// human:walk_to({x, y}, speed = 1.6) -> time the walk ends
int human_walk_to(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const Vec3 p = check_point(L, 2, "human:walk_to");
  return finish(L, s, s.human_motion(h).walk_to(s.time(), p, luaL_optnumber(L, 3, 1.6)));
}

// human:leave({x, y}, speed = 1.6): walk there, then be gone (no body, not seen)
int human_leave(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const Vec3 p = check_point(L, 2, "human:leave");
  return finish(L, s, s.human_motion(h).leave(s.time(), p, luaL_optnumber(L, 3, 1.6)));
}

// human:turn(heading_deg, duration = 1)
int human_turn(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const double deg = luaL_checknumber(L, 2);
  return finish(L, s, s.human_motion(h).turn_to(s.time(), deg * M_PI / 180.0, opt_duration(L, 3, 1.0, "human:turn")));
}

// human:reach("left"|"right", {x, y, z}, duration = 1)
int human_reach(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const int arm = check_arm(L, 2, "human:reach");
  const Vec3 p = check_point(L, 3, "human:reach");
  return finish(L, s, s.human_motion(h).reach(s.time(), arm, p, opt_duration(L, 4, 1.0, "human:reach")));
}

// human:lower("left"|"right", duration = 1)
int human_lower(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const int arm = check_arm(L, 2, "human:lower");
  return finish(L, s, s.human_motion(h).lower(s.time(), arm, opt_duration(L, 3, 1.0, "human:lower")));
}

// human:stand(duration)
int human_stand(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  return finish(L, s, s.human_motion(h).stand(s.time(), opt_duration(L, 2, 1.0, "human:stand")));
}

// human:place({x, y}, heading_deg = 0): where the human is before its first action
int human_place(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const Vec3 p = check_point(L, 2, "human:place");
  const double heading = luaL_optnumber(L, 3, 0.0);
  s.human_motion(h).place(p, heading * M_PI / 180.0);
  return finish(L, s, s.time());
}

// human:carry(on = true) -> time: from the end of its timeline the human carries its box (false:
// puts it away); an error when tg.add_human declared no box
int human_carry(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const bool on = lua_isnoneornil(L, 2) ? true : (luaL_checktype(L, 2, LUA_TBOOLEAN), lua_toboolean(L, 2) != 0);
  try {
    return finish(L, s, s.human_motion(h).carry(s.time(), on));
  } catch (const Error& e) {
    throw Error(std::string("human:") + e.what());
  }
}

// human:box() -> {points, radius, center, size} of the box it carries now, or nil
int human_box(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  Pose X_WB;
  Vec3 half;
  if (!s.human_box(h, X_WB, half)) {
    lua_pushnil(L);
    return 1;
  }
  lua_push_volume(L, geometry::Volume::box(X_WB, 2.0 * half));
  push_vec3(L, X_WB.translation());
  lua_setfield(L, -2, "center");
  push_vec3(L, 2.0 * half);
  lua_setfield(L, -2, "size");
  return 1;
}

// human:stop(): drop what is queued, hold the current pose
int human_stop(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  s.human_motion(h).stop(s.time());
  return finish(L, s, s.time());
}

constexpr Option kBvhOptions[] = {
    {"xyz", Opt::Vec3, "where the clip is put on the floor"},
    {"yaw_deg", Opt::Number, "rotation of the clip about z (degrees)"},
    {"scale", Opt::Number, "clip units to metres (default 1)"},
    {"time_scale", Opt::Number, "playback speed (2: twice as fast)"},
    {"start", Opt::Number, "clip time to start at (s)"},
    {"stop", Opt::Number, "clip time to stop at (s; default: the end)"},
    {"y_up", Opt::Bool, "the clip's up axis is y (default true)"},
    {"anchor", Opt::Bool, "the clip's first root position is put at xyz (default true)"},
    {"joints", Opt::Table, "keypoint = BVH joint name, for clips with other joint names"},
};

// human:play_bvh(file, {xyz, yaw_deg, scale, time_scale, start, stop, y_up, anchor, joints})
int human_play_bvh(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const char* fn = "human:play_bvh";
  Runtime& rt = runtime_of(L);
  const std::string path = resolve_data_path(luaL_checkstring(L, 2), rt.impl().scene_dir, rt.options().root);
  const Options o(L, 3, fn, kBvhOptions);
  world::BvhPlacement pl;
  pl.xyz = o.vec3("xyz", pl.xyz);
  pl.yaw = o.number("yaw_deg") * M_PI / 180.0;
  pl.scale = o.number("scale", pl.scale);
  pl.time_scale = o.number("time_scale", pl.time_scale);
  pl.start = o.number("start", pl.start);
  pl.stop = o.number("stop", pl.stop);
  pl.y_up = o.boolean("y_up", pl.y_up);
  pl.anchor_start = o.boolean("anchor", pl.anchor_start);
  if (o.push("joints") == LUA_TTABLE) {
    lua_pushnil(L);
    while (lua_next(L, -2)) {
      const std::string key = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
      const int k = world::find_human_point(key);
      if (k < 0) {
        std::string names;
        for (int i = 0; i < world::kHumanPoints; ++i) names += std::string(i ? ", " : "") + world::human_point_name(i);
        throw Error(std::string(fn) + ": joints: '" + key + "' is not a keypoint; keypoints are: " + names);
      }
      if (lua_type(L, -1) != LUA_TSTRING) throw Error(std::string(fn) + ": joints." + key + " must be a BVH joint name");
      pl.joints[static_cast<std::size_t>(k)] = lua_tostring(L, -1);
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
  auto clip = std::make_shared<const model::BvhClip>(model::load_bvh(path));
  return finish(L, s, s.human_motion(h).play(s.time(), clip, pl));
}

int human_done_at(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  lua_pushnumber(L, s.human_motion(h).end_time());
  return 1;
}

int human_busy(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  lua_pushboolean(L, s.human_motion(h).end_time() > s.time());
  return 1;
}

int human_present(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  lua_pushboolean(L, s.human_pose(h).present);
  return 1;
}

int human_name(lua_State* L) {
  lua_pushstring(L, static_cast<HumanBox*>(luaL_checkudata(L, 1, kHuman))->name.c_str());
  return 1;
}

// The keypoints now, or at time t of the human's timeline (argument i: nil or a time).
world::HumanPose pose_of(lua_State* L, world::State& s, int h, int i, const char* fn) {
  if (lua_isnoneornil(L, i)) return s.human_pose(h);
  const double t = luaL_checknumber(L, i);
  if (!std::isfinite(t)) throw Error(std::string(fn) + ": the time must be a finite number of seconds");
  world::HumanPose pose;
  s.human_motion(h).pose_at(t, pose);
  return pose;
}

// human:point(name, [t]) -> {x, y, z}; human:points([t]) -> {name = {x, y, z}, ...}
int human_point(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const std::string name = luaL_checkstring(L, 2);
  const int k = world::find_human_point(name);
  if (k < 0) throw Error("human:point: unknown keypoint '" + name + "' (e.g. pelvis, head_top, hand_l, ankle_r)");
  push_vec3(L, pose_of(L, s, h, 3, "human:point").p_W[static_cast<std::size_t>(k)]);
  return 1;
}

int human_points(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  const world::HumanPose pose = pose_of(L, s, h, 2, "human:points");
  lua_createtable(L, 0, world::kHumanPoints);
  for (int k = 0; k < world::kHumanPoints; ++k) {
    push_vec3(L, pose.p_W[static_cast<std::size_t>(k)]);
    lua_setfield(L, -2, world::human_point_name(k));
  }
  return 1;
}

// human:capsules() -> {{name, a, b, radius}, ...} (also when absent: where the body was)
int human_capsules(lua_State* L) {
  auto [s, h] = check_human(L, 1);
  lua_createtable(L, world::kHumanSegments, 0);
  for (int seg = 0; seg < world::kHumanSegments; ++seg) {
    Vec3 a, b;
    double r;
    s.human_capsule(h, seg, a, b, r);
    lua_createtable(L, 0, 4);
    lua_pushstring(L, world::human_segments()[static_cast<std::size_t>(seg)].name);
    lua_setfield(L, -2, "name");
    push_vec3(L, a);
    lua_setfield(L, -2, "a");
    push_vec3(L, b);
    lua_setfield(L, -2, "b");
    lua_pushnumber(L, r);
    lua_setfield(L, -2, "radius");
    lua_rawseti(L, -2, seg + 1);
  }
  return 1;
}

int gc_human(lua_State* L) {
  static_cast<HumanBox*>(lua_touserdata(L, 1))->~HumanBox();
  return 0;
}

}  // namespace

void open_human_bindings(lua_State* L) {
  lua_getglobal(L, "tg");
  const luaL_Reg fns[] = {{"add_human", guarded<l_add_human>}, {nullptr, nullptr}};
  luaL_setfuncs(L, fns, 0);
  lua_pop(L, 1);
  const luaL_Reg sim[] = {{"human", guarded<sim_human>},
                          {"humans", guarded<sim_humans>},
                          {"human_volumes", guarded<sim_human_volumes>},
                          {"human_distance", guarded<sim_human_distance>},
                          {nullptr, nullptr}};
  add_methods(L, "tg.Sim", sim);
  const luaL_Reg methods[] = {{"walk_to", guarded<human_walk_to>}, {"leave", guarded<human_leave>},
                              {"turn", guarded<human_turn>},       {"reach", guarded<human_reach>},
                              {"lower", guarded<human_lower>},     {"stand", guarded<human_stand>},
                              {"stop", guarded<human_stop>},       {"play_bvh", guarded<human_play_bvh>},
                              {"place", guarded<human_place>},     {"carry", guarded<human_carry>},
                              {"box", guarded<human_box>},
                              {"done_at", guarded<human_done_at>}, {"busy", guarded<human_busy>},
                              {"present", guarded<human_present>}, {"name", guarded<human_name>},
                              {"point", guarded<human_point>},     {"points", guarded<human_points>},
                              {"capsules", guarded<human_capsules>}, {nullptr, nullptr}};
  define_type(L, kHuman, methods, gc_human);
}

}  // namespace tg::script
