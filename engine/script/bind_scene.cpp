// tg.* functions that declare parameters, assemble the scene spec and record metrics.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>

#include "core/clock.h"
#include "core/json.h"
#include "model/kinematic_tree.h"
#include "model/urdf_loader.h"
#include "world/link_volumes.h"
#include "world/model.h"
#include "script/lua_support.h"

namespace tg::script {
namespace {

std::string where(lua_State* L) {
  luaL_where(L, 1);
  std::string w = lua_tostring(L, -1);
  lua_pop(L, 1);
  while (!w.empty() && (w.back() == ' ' || w.back() == ':')) w.pop_back();
  return w.empty() ? "?" : w;
}

constexpr Option kParamOptions[] = {
    {"default", Opt::Any, "the value without --set: a number, an integer, a boolean or a string (its type is the parameter's)"},
    {"min", Opt::Number, "smallest value (numbers)"},
    {"max", Opt::Number, "largest value (numbers)"},
    {"choices", Opt::Strings, "the accepted strings"},
    {"doc", Opt::String, "one line for --help and params.json"},
    {"tune", Opt::Bool, "a parameter the genetic tuner varies (a number with min and max)"},
    {"live", Opt::Strings, "controller task parameters it sets (\"task.kp\"): twinguard serve changes them in a running episode"},
};

// tg.param(name, {default = v, min = a, max = b, choices = {...}, doc = "..."}) -> value
int l_param(lua_State* L) {
  const char* name = luaL_checkstring(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  ParamDecl d;
  d.name = name;
  d.where = where(L);
  const std::string fn = std::string("tg.param('") + name + "')";
  const Options o(L, 2, fn, kParamOptions);
  o.push("default");
  switch (lua_type(L, -1)) {
    case LUA_TNUMBER:
      if (lua_isinteger(L, -1)) {
        d.type = ParamType::Integer;
        d.default_value = static_cast<long long>(lua_tointeger(L, -1));
      } else {
        d.type = ParamType::Number;
        d.default_value = lua_tonumber(L, -1);
      }
      break;
    case LUA_TBOOLEAN:
      d.type = ParamType::Boolean;
      d.default_value = static_cast<bool>(lua_toboolean(L, -1));
      break;
    case LUA_TSTRING:
      d.type = ParamType::String;
      d.default_value = std::string(lua_tostring(L, -1));
      break;
    default: throw Error(fn + ": needs a default that is a number, an integer, a boolean or a string");
  }
  lua_pop(L, 1);
  if (o.has("min")) d.min = o.number("min");
  if (o.has("max")) d.max = o.number("max");
  if ((d.min || d.max) && d.type != ParamType::Number && d.type != ParamType::Integer)
    throw Error(fn + ": min and max apply to numbers only");
  d.doc = o.string("doc");
  d.tune = o.boolean("tune");
  if (d.tune && (!d.min || !d.max || d.type != ParamType::Number))
    throw Error(fn + ": a tunable parameter must be a number with min and max");
  d.choices = o.strings("choices");
  if (o.has("choices")) {
    if (d.type != ParamType::String) throw Error(fn + ": choices apply to a parameter whose default is a string");
    if (d.choices.empty()) throw Error(fn + ": choices is empty (leave it out for free text)");
    for (std::size_t i = 0; i < d.choices.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (d.choices[i] == d.choices[j]) throw Error(fn + ": choice '" + d.choices[i] + "' is listed twice");
  }
  d.live = o.strings("live");
  if (!d.live.empty() && !d.tune) throw Error(fn + ": live needs tune = true (the value is an episode parameter)");
  for (const std::string& target : d.live) {
    const std::size_t dot = target.rfind('.');
    static const char* const kFields[] = {"kp", "ybar", "w", "d0", "alpha", "ds", "xi"};
    bool known = false;
    if (dot != std::string::npos && dot > 0)
      for (const char* f : kFields) known = known || target.substr(dot + 1) == f;
    if (!known)
      throw Error(fn + ": live target '" + target + "' must be TASK.FIELD with FIELD one of kp, ybar, w, d0, alpha, ds, xi");
  }
  // declare's messages start with the declaration's place, which the error raised here gets
  // anyway: said once.
  ParamValue value;
  try {
    value = runtime_of(L).params_mut().declare(d);
  } catch (const ParamOverrideError& e) {
    throw Error(std::string(kUsageMark) + e.what());  // a bad command line: one line, exit status 2
  } catch (const Error& e) {
    const std::string msg = e.what(), place = d.where + ": ";
    throw Error(msg.rfind(place, 0) == 0 ? msg.substr(place.size()) : msg);
  }
  push_param_value(L, value);
  return 1;
}

// tg.params() -> {name = value, ...}
int l_params(lua_State* L) {
  push_param_values(L, runtime_of(L).params());
  return 1;
}

// tg.param_info() -> {{name, value, default, min, max, type, tune, live, doc, set}, ...} in
// declaration order (set: the command line's --set gave the value)
int l_param_info(lua_State* L) {
  const auto& all = runtime_of(L).params().resolved();
  lua_createtable(L, static_cast<int>(all.size()), 0);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const auto& p = all[i];
    lua_createtable(L, 0, 8);
    lua_pushstring(L, p.decl.name.c_str());
    lua_setfield(L, -2, "name");
    push_param_value(L, p.value);
    lua_setfield(L, -2, "value");
    push_param_value(L, p.decl.default_value);
    lua_setfield(L, -2, "default");
    if (p.decl.min) {
      lua_pushnumber(L, *p.decl.min);
      lua_setfield(L, -2, "min");
    }
    if (p.decl.max) {
      lua_pushnumber(L, *p.decl.max);
      lua_setfield(L, -2, "max");
    }
    lua_pushstring(L, param_type_name(p.decl.type));
    lua_setfield(L, -2, "type");
    lua_pushboolean(L, p.decl.tune);
    lua_setfield(L, -2, "tune");
    lua_createtable(L, static_cast<int>(p.decl.live.size()), 0);
    for (std::size_t k = 0; k < p.decl.live.size(); ++k) {
      lua_pushstring(L, p.decl.live[k].c_str());
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "live");
    lua_createtable(L, static_cast<int>(p.decl.choices.size()), 0);
    for (std::size_t k = 0; k < p.decl.choices.size(); ++k) {
      lua_pushstring(L, p.decl.choices[k].c_str());
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "choices");
    lua_pushstring(L, p.decl.doc.c_str());
    lua_setfield(L, -2, "doc");
    lua_pushboolean(L, p.overridden);
    lua_setfield(L, -2, "set");
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// `null_index`: the stack slot of the value a JSON null becomes (0: nil).
void push_json(lua_State* L, const JsonValue& v, int null_index) {
  luaL_checkstack(L, 4, "tg.read_json: document nested too deeply");
  switch (v.type()) {
    case JsonValue::Type::Null:
      if (null_index) lua_pushvalue(L, null_index);
      else lua_pushnil(L);
      break;
    case JsonValue::Type::Bool: lua_pushboolean(L, v.boolean()); break;
    case JsonValue::Type::Number: lua_pushnumber(L, v.number()); break;
    case JsonValue::Type::String: lua_pushlstring(L, v.string().data(), v.string().size()); break;
    case JsonValue::Type::Array:
      lua_createtable(L, static_cast<int>(v.array().size()), 0);
      for (std::size_t i = 0; i < v.array().size(); ++i) {
        push_json(L, v.array()[i], null_index);
        lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
      }
      break;
    case JsonValue::Type::Object:
      lua_createtable(L, 0, static_cast<int>(v.members().size()));
      for (const auto& [key, member] : v.members()) {
        push_json(L, member, null_index);
        lua_setfield(L, -2, key.c_str());
      }
      break;
  }
}

// tg.read_json(path[, {null = value}]) -> value: objects become tables with string keys, arrays
// lists, null nil (or the value given, so that a null is not taken for an absent key)
int l_read_json(lua_State* L) {
  const char* path = luaL_checkstring(L, 1);
  int null_index = 0;
  if (!lua_isnoneornil(L, 2)) {
    luaL_checktype(L, 2, LUA_TTABLE);
    lua_pushnil(L);
    while (lua_next(L, 2)) {
      lua_pop(L, 1);
      if (lua_type(L, -1) != LUA_TSTRING || std::string(lua_tostring(L, -1)) != "null")
        throw Error("tg.read_json: the options table takes only null (the value a JSON null becomes)");
    }
    lua_getfield(L, 2, "null");
    null_index = lua_gettop(L);
  }
  push_json(L, read_json_file(path), null_index);
  return 1;
}

int l_wall_time(lua_State* L) {
  lua_pushnumber(L, runtime_of(L).wall_time_s());
  return 1;
}

// tg.path("robots/iiwa14.urdf") -> resolved path
int l_path(lua_State* L) {
  Runtime& rt = runtime_of(L);
  const std::string p = resolve_data_path(luaL_checkstring(L, 1), rt.impl().scene_dir, rt.options().root);
  lua_pushstring(L, p.c_str());
  return 1;
}

// tg.robot_info(urdf) -> {name, dof, joints = {..}, types = {..}, lower = {..}, upper = {..},
//                        velocity = {..}, links = {..}, tool = link, lowest_z = m}: a URDF read
// without building anything (what scripts/dual_arm.lua derives a cell from). types: each moving
// joint's "revolute", "continuous" or "prismatic" (rad or m). lower/upper are -inf/inf and
// velocity is inf where the URDF gives none; lowest_z is the lowest collision point at q = 0
// in the root link's frame.
int l_robot_info(lua_State* L) {
  Runtime& rt = runtime_of(L);
  const std::string path = resolve_data_path(luaL_checkstring(L, 1), rt.impl().scene_dir, rt.options().root);
  model::UrdfOptions opt;
  opt.load_visual_meshes = false;
  const model::RobotModel r = model::load_urdf_file(path, opt);
  const double inf = std::numeric_limits<double>::infinity();
  lua_newtable(L);
  lua_pushstring(L, r.name.c_str());
  lua_setfield(L, -2, "name");
  lua_pushinteger(L, r.dof());
  lua_setfield(L, -2, "dof");
  lua_pushstring(L, path.c_str());
  lua_setfield(L, -2, "urdf");
  const char* fields[] = {"joints", "types", "lower", "upper", "velocity"};
  for (int f = 0; f < 5; ++f) {
    lua_newtable(L);
    for (int i = 0; i < r.dof(); ++i) {
      const model::Joint& j = r.joints[static_cast<std::size_t>(r.dof_joints[static_cast<std::size_t>(i)])];
      if (f == 0) lua_pushstring(L, j.name.c_str());
      else if (f == 1) lua_pushstring(L, model::joint_type_name(j.type));
      else if (f == 2) lua_pushnumber(L, j.has_limits ? j.lower : -inf);
      else if (f == 3) lua_pushnumber(L, j.has_limits ? j.upper : inf);
      else lua_pushnumber(L, j.velocity > 0.0 ? j.velocity : inf);
      lua_rawseti(L, -2, i + 1);
    }
    lua_setfield(L, -2, fields[f]);
  }
  lua_newtable(L);
  for (std::size_t i = 0; i < r.links.size(); ++i) {
    lua_pushstring(L, r.links[i].name.c_str());
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  lua_setfield(L, -2, "links");
  lua_pushstring(L, r.links[static_cast<std::size_t>(r.default_tool_link())].name.c_str());
  lua_setfield(L, -2, "tool");
  model::KinematicTree tree;
  tree.add_robot(r, Pose::Identity());
  model::KinematicsData kin;
  kin.resize(tree);
  model::forward_kinematics(tree, VecX::Zero(tree.dof()), kin);
  // The shapes themselves, not their collision volumes (a cylinder's capsule reaches its radius
  // below the cylinder's end, a mesh's volume its buffer below the mesh).
  double lowest = inf;
  for (int li = 0; li < tree.link_count(); ++li)
    for (const model::Shape& s : r.links[static_cast<std::size_t>(tree.link(li).robot_link)].collisions) {
      const Pose X = kin.X_WL[static_cast<std::size_t>(li)] * s.X_LS;
      switch (s.kind) {
        case model::ShapeKind::Box:
          for (int c = 0; c < 8; ++c) {
            const Vec3 corner(c & 1 ? 0.5 : -0.5, c & 2 ? 0.5 : -0.5, c & 4 ? 0.5 : -0.5);
            lowest = std::min(lowest, (X * corner.cwiseProduct(s.box_size)).z());
          }
          break;
        case model::ShapeKind::Sphere: lowest = std::min(lowest, X.translation().z() - s.radius); break;
        case model::ShapeKind::Cylinder: {
          // Its lowest rim point: the end the axis lowers, then the radius along the end disc.
          const double az = X.linear()(2, 2);
          lowest = std::min(lowest, X.translation().z() - std::fabs(az) * 0.5 * s.length -
                                        s.radius * std::sqrt(std::max(0.0, 1.0 - az * az)));
          break;
        }
        case model::ShapeKind::Mesh:
          for (const Vec3& p : s.points) lowest = std::min(lowest, (X * p).z());
          break;
      }
    }
  lua_pushnumber(L, lowest);
  lua_setfield(L, -2, "lowest_z");
  return 1;
}

constexpr Option kRobotOptions[] = {
    {"name", Opt::String, "the robot's name (required)"},
    {"urdf", Opt::String, "the URDF file, relative to the scene or the data root (required)"},
    {"prefix", Opt::String, "prepended to its link and joint names (default: name .. \"_\")"},
    {"visual_meshes", Opt::Bool, "load the visual meshes for rendering", 1},
    {"links_without_collision", Opt::Strings,
     "links (full names) accepted with visual but no collision geometry: the avoidance does not see them"},
    {"self_collision", Opt::String, "a self_collision.json (from an earlier run) to use instead of computing the table"},
    {"ignore_pairs", Opt::Table, "{{link_a, link_b}, ...}: also leave these pairs out of self-collision"},
    {"collide_pairs", Opt::Table, "{{link_a, link_b}, ...}: check these pairs even where the table leaves them out"},
};

// {{"link_a", "link_b"}, ...} of option `key`.
std::vector<std::pair<std::string, std::string>> link_pairs_option(const Options& o, const char* key) {
  std::vector<std::pair<std::string, std::string>> out;
  lua_State* L = o.state();
  if (o.push(key) == LUA_TNIL) {
    lua_pop(L, 1);
    return out;
  }
  const std::string what = std::string(o.fn()) + ": " + key;
  if (!lua_istable(L, -1)) throw Error(what + " must be a list of {link_a, link_b} pairs");
  const lua_Integer n = luaL_len(L, -1);
  for (lua_Integer i = 1; i <= n; ++i) {
    lua_rawgeti(L, -1, i);
    bool ok = lua_istable(L, -1) && luaL_len(L, -1) == 2;
    std::string names[2];
    for (int k = 0; ok && k < 2; ++k) {
      lua_rawgeti(L, -1, k + 1);
      ok = lua_type(L, -1) == LUA_TSTRING;
      if (ok) names[k] = lua_tostring(L, -1);
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
    if (!ok) throw Error(what + "[" + std::to_string(i) + "] must be a pair of link names {\"link_a\", \"link_b\"}");
    out.emplace_back(names[0], names[1]);
  }
  lua_pop(L, 1);
  return out;
}

// tg.add_robot{name = "left", urdf = "robots/iiwa14.urdf", prefix = "left_", xyz = {..}, rpy = {..}}
int l_add_robot(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const char* fn = "tg.add_robot";
  const Options o(L, 1, fn, {kRobotOptions, kPoseOptions});
  Runtime& rt = runtime_of(L);
  if (rt.options().worker_model) {  // a tuning worker reuses the model: nothing to build
    lua_getfield(L, 1, "name");
    return 1;
  }
  const std::string name = o.string("name");
  if (name.empty()) throw Error(std::string(fn) + ": needs a name");
  const std::string urdf = o.string("urdf");
  if (urdf.empty()) throw Error(std::string(fn) + ": needs a urdf file");
  model::UrdfOptions opt;
  opt.prefix = o.string("prefix", name + "_");
  opt.load_visual_meshes = o.boolean("visual_meshes");
  const Pose X_WB = o.pose();
  rt.impl().builder.require_open("add a robot");  // before the URDF is read
  const std::string path = resolve_data_path(urdf, rt.impl().scene_dir, rt.options().root);
  model::RobotModel robot = model::load_urdf_file(path, opt);
  for (const std::string& w : robot.warnings) std::cerr << "twinguard: warning: robot '" << name << "': " << w << "\n";
  // A link that is drawn but has no collision geometry is invisible to the distances and the
  // avoidance: an error, unless the scene accepts it by name (then a warning in every run).
  std::vector<std::string> uncovered;
  for (const model::Link& l : robot.links)
    if (!l.visuals.empty() && l.collisions.empty()) uncovered.push_back(l.name);
  const std::vector<std::string> accepted = o.strings("links_without_collision");
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const std::string& x : v) out += (out.empty() ? "" : ", ") + x;
    return out;
  };
  for (const std::string& a : accepted)
    if (std::find(uncovered.begin(), uncovered.end(), a) == uncovered.end())
      throw Error(std::string(fn) + ": links_without_collision names '" + a + "', which is not a link of " + path +
                  " with visual but no collision geometry (those are: " + (uncovered.empty() ? "none" : join(uncovered)) + ")");
  std::vector<std::string> refused;
  for (const std::string& u : uncovered)
    if (std::find(accepted.begin(), accepted.end(), u) == accepted.end()) refused.push_back(u);
  if (!refused.empty())
    throw Error(std::string(fn) + ": " + path + ": link(s) with visual but no collision geometry: " + join(refused) +
                " (the distances and the avoidance would not see them; accept them with links_without_collision = { ... })");
  if (!uncovered.empty())
    std::cerr << "twinguard: warning: robot '" << name << "': links without collision geometry, not seen by the distances "
              << "and the avoidance: " << join(uncovered) << "\n";
  // A moving joint whose URDF limit gives velocity or effort 0 (some files use 0 for "not
  // given") has no such limit here: the controller, the speed monitor and the metrics then
  // have no speed limit for it. Said in every run.
  std::vector<std::string> unlimited;
  for (int jn : robot.dof_joints) {
    const model::Joint& j = robot.joints[static_cast<std::size_t>(jn)];
    if (!(j.velocity > 0.0) || !(j.effort > 0.0))
      unlimited.push_back(j.name + (j.velocity > 0.0 ? " (effort)" : j.effort > 0.0 ? " (velocity)" : " (velocity, effort)"));
  }
  if (!unlimited.empty())
    std::cerr << "twinguard: warning: robot '" << name << "': joints whose URDF limit is 0 or missing, taken as unlimited: "
              << join(unlimited) << "\n";
  world::SelfCollisionOverride sc;
  if (const std::string file = o.string("self_collision", ""); !file.empty())
    sc = world::read_self_collision_json(resolve_data_path(file, rt.impl().scene_dir, rt.options().root), name);
  else
    sc.source = std::string(fn) + " '" + name + "'";
  for (auto& p : link_pairs_option(o, "ignore_pairs")) sc.disable.push_back(std::move(p));
  sc.enable = link_pairs_option(o, "collide_pairs");
  rt.impl().builder.add_robot(name, std::move(robot), X_WB, std::move(sc));
  lua_pushstring(L, name.c_str());
  return 1;
}

// tg.add_prop{name =, shape = "box"|"cylinder"|"sphere", size =, radius =, length =, xyz =, rpy =,
//             kind = "static"|"kinematic"|"dynamic", mass = 1 (dynamic), color = {r, g, b[, a]}}
constexpr Option kPropOptions[] = {
    {"name", Opt::String, "the prop's name (required, unique)"},
    {"shape", Opt::String, "box, cylinder or sphere", 0, "box"},
    {"size", Opt::Vec3, "box: full edge lengths (m)"},
    {"radius", Opt::Number, "cylinder, sphere (m)"},
    {"length", Opt::Number, "cylinder, along its z axis (m)"},
    {"kind", Opt::String, "static, kinematic (moved by the script) or dynamic (has mass)", 0, "static"},
    {"mass", Opt::Number, "kg, dynamic props (default 1 for them)"},
    {"color", Opt::Rgba, "{r, g, b[, a]} in [0, 1]"},
};

int l_add_prop(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const char* fn = "tg.add_prop";
  const Options o(L, 1, fn, {kPropOptions, kPoseOptions});
  if (runtime_of(L).options().worker_model) {
    lua_getfield(L, 1, "name");
    return 1;
  }
  world::PropSpec p;
  p.name = o.string("name");
  p.shape = o.parse("shape", world::parse_prop_shape);
  p.size = o.vec3("size", Vec3::Zero());
  p.radius = o.number("radius");
  p.length = o.number("length");
  p.X_WP = o.pose();
  p.kind = o.parse("kind", world::parse_prop_kind);
  p.mass = o.number("mass", p.kind == world::PropKind::Dynamic ? 1.0 : 0.0);
  p.rgba = o.rgba("color", p.rgba);
  runtime_of(L).impl().builder.add_prop(p);
  lua_pushstring(L, p.name.c_str());
  return 1;
}

// tg.physics{rate = 1000, mode = "dynamic"|"kinematic", gravity = {..}, floor = true, self_collision = true}
constexpr Option kPhysicsOptions[] = {
    {"rate", Opt::Number, "physics and control rate (Hz; default 1000)"},
    {"mode", Opt::String, "dynamic (Bullet steps the arms) or kinematic (joints follow the command)"},
    {"gravity", Opt::Vec3, "m/s^2 (default {0, 0, -9.81})"},
    {"floor", Opt::Bool, "a static plane at z = 0 (default true)"},
    {"self_collision", Opt::Bool, "between the link pairs each arm's self-collision table checks, and between arms (default true)"},
    {"self_collision_samples", Opt::Integer, "random poses for the self-collision tables (default 10000, 0..1000000)"},
};

int l_physics(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const Options o(L, 1, "tg.physics", kPhysicsOptions);
  if (runtime_of(L).options().worker_model) return 0;
  auto& builder = runtime_of(L).impl().builder;
  world::PhysicsSettings s = builder.settings();
  s.rate_hz = o.number("rate", s.rate_hz);
  s.mode = o.parse("mode", world::sim_mode_name(s.mode), world::parse_sim_mode);
  s.gravity = o.vec3("gravity", s.gravity);
  s.floor = o.boolean("floor", s.floor);
  s.self_collision = o.boolean("self_collision", s.self_collision);
  s.self_collision_samples = o.integer("self_collision_samples", s.self_collision_samples);
  builder.set_settings(s);
  return 0;
}

// tg.compile() -> Model
int l_compile(lua_State* L) {
  Runtime& rt = runtime_of(L);
  // Catch a mistyped --set before a long run starts: parameters come before tg.compile(). A bad
  // command line (exit status 2, one line).
  try {
    rt.params().check_all_overrides_used(" before tg.compile()");
  } catch (const Error& e) {
    throw Error(std::string(kUsageMark) + e.what());
  }
  if (rt.options().worker_model) {
    // A worker's builder stays empty; compiling it freezes it, so that a second tg.compile
    // fails as it does in the scene's own run.
    rt.impl().builder.compile();
    rt.impl().model = rt.options().worker_model;
  } else {
    rt.impl().model = rt.impl().builder.compile();
  }
  push_model(L, rt.impl().model);
  return 1;
}

// tg.metric(name, value): number, boolean, string or list of numbers, into metrics.json
int l_metric(lua_State* L) {
  const std::string name = luaL_checkstring(L, 1);
  Metrics& m = runtime_of(L).metrics_mut();
  switch (lua_type(L, 2)) {
    case LUA_TNUMBER: m.set(name, lua_tonumber(L, 2)); break;
    case LUA_TBOOLEAN: m.set(name, static_cast<bool>(lua_toboolean(L, 2))); break;
    case LUA_TSTRING: m.set(name, std::string(lua_tostring(L, 2))); break;
    case LUA_TTABLE: {
      const VecX v = check_vector(L, 2, -1, "tg.metric");
      m.set(name, std::vector<double>(v.data(), v.data() + v.size()));
      break;
    }
    default: throw Error("tg.metric('" + name + "'): value must be a number, boolean, string or list of numbers");
  }
  return 0;
}

// tg.log(time, name, value): a trace.csv value at an explicit time (a number or a boolean)
int l_log(lua_State* L) {
  const double t = luaL_checknumber(L, 1);
  const std::string name = luaL_checkstring(L, 2);
  // The row's time: a NaN would never equal the open row's and start a row per value.
  if (!std::isfinite(t)) throw Error("tg.log('" + name + "'): the time must be a finite number");
  if (name.empty() || name == "time") throw Error("tg.log: the column needs a name other than '' and 'time'");
  double v = 0.0;
  if (lua_type(L, 3) == LUA_TNUMBER) v = lua_tonumber(L, 3);
  else if (lua_isboolean(L, 3)) v = lua_toboolean(L, 3) ? 1.0 : 0.0;
  else throw Error("tg.log('" + name + "'): value must be a number or a boolean");
  runtime_of(L).trace_mut().log(t, name, v);
  return 0;
}

int l_seed(lua_State* L) {
  lua_pushinteger(L, static_cast<lua_Integer>(runtime_of(L).options().seed));
  return 1;
}

// tg.out_dir() -> the run's output folder (created), or nil when the run writes none
int l_out_dir(lua_State* L) {
  const std::string& dir = runtime_of(L).options().out_dir;
  if (dir.empty()) {
    lua_pushnil(L);
    return 1;
  }
  std::filesystem::create_directories(dir);
  lua_pushstring(L, dir.c_str());
  return 1;
}

// tg.output("plots/x.png") -> a path in the output folder, its folders created; nil without one
int l_output(lua_State* L) {
  const std::string rel = luaL_checkstring(L, 1);
  const std::string& dir = runtime_of(L).options().out_dir;
  if (dir.empty()) {
    lua_pushnil(L);
    return 1;
  }
  if (rel.empty() || rel[0] == '/' || rel.find("..") != std::string::npos)
    throw Error("tg.output: '" + rel + "' must be a relative path inside the output folder");
  const std::filesystem::path p = std::filesystem::path(dir) / rel;
  std::filesystem::create_directories(p.parent_path());
  lua_pushstring(L, p.string().c_str());
  return 1;
}

constexpr Option kLimitOptions[] = {
    {"time", Opt::Number, "wall-clock seconds the scene may run, from its start", 0, "", 1e-3},
    {"memory_mb", Opt::Number, "MiB the scene's Lua heap may hold", 0, "", 1},
};

// tg.limits{time = s, memory_mb = m}: the scene's own budget; it only tightens what the command
// line set (--time-limit, --memory-limit). Returns {time = s left or nil, memory_mb = limit or nil}.
int l_limits(lua_State* L) {
  Runtime& rt = runtime_of(L);
  Runtime::Impl& impl = rt.impl();
  if (!lua_isnoneornil(L, 1)) {
    const Options o(L, 1, "tg.limits", kLimitOptions);
    if (o.has("time"))
      tighten_time_limit(impl, now_seconds() + o.number("time"),
                         "time limit of " + param_value_text(ParamValue(o.number("time"))) + " s reached (tg.limits)");
    if (o.has("memory_mb")) {
      const auto bytes = static_cast<std::size_t>(o.number("memory_mb") * 1024.0 * 1024.0);
      if (bytes < impl.heap.used)
        throw Error("tg.limits: memory_mb = " + param_value_text(ParamValue(o.number("memory_mb"))) +
                    " is below what the scene's Lua already holds (" +
                    param_value_text(ParamValue(static_cast<double>(impl.heap.used) / (1024.0 * 1024.0))) + " MiB)");
      if (impl.heap.limit == 0 || bytes < impl.heap.limit) impl.heap.limit = bytes;
    }
  }
  lua_createtable(L, 0, 2);
  if (impl.run_deadline > 0.0) {
    lua_pushnumber(L, std::max(0.0, impl.run_deadline - now_seconds()));
    lua_setfield(L, -2, "time");
  }
  if (impl.heap.limit > 0) {
    lua_pushnumber(L, static_cast<double>(impl.heap.limit) / (1024.0 * 1024.0));
    lua_setfield(L, -2, "memory_mb");
  }
  return 1;
}

// tg.write_file(path, text): writes (replaces) a text file; under --sandbox only inside the
// output folder. What scripts/serialize.lua writes with.
int l_write_file(lua_State* L) {
  const std::string path = writable_path(L, luaL_checkstring(L, 1), "tg.write_file");
  std::size_t len = 0;
  const char* text = luaL_checklstring(L, 2, &len);
  write_text_file(path, std::string(text, len));
  return 0;
}

// tg.json_quote(s) -> s as a JSON string, quotes included (control characters escaped,
// invalid UTF-8 replaced by U+FFFD): what scripts/serialize.lua writes strings with.
int l_json_quote(lua_State* L) {
  std::size_t len = 0;
  const char* s = luaL_checklstring(L, 1, &len);
  const std::string q = json_escape(std::string_view(s, len));
  lua_pushlstring(L, q.data(), q.size());
  return 1;
}

// tg.usage_error(message): ends the command as a bad command line (one line, exit status 2),
// for a command's script that finds its options wrong.
int l_usage_error(lua_State* L) {
  const char* msg = luaL_checkstring(L, 1);
  lua_pushfstring(L, "%s%s", std::string(kUsageMark).c_str(), msg);
  return lua_error(L);
}

int l_root(lua_State* L) {
  lua_pushstring(L, runtime_of(L).options().root.c_str());
  return 1;
}

}  // namespace

void open_scene_bindings(lua_State* L) {
  const luaL_Reg fns[] = {{"param", guarded<l_param>},     {"params", guarded<l_params>},
                          {"path", guarded<l_path>}, {"robot_info", guarded<l_robot_info>},       {"add_robot", guarded<l_add_robot>},
                          {"add_prop", guarded<l_add_prop>}, {"physics", guarded<l_physics>},
                          {"compile", guarded<l_compile>}, {"metric", guarded<l_metric>},
                          {"log", guarded<l_log>},         {"param_info", guarded<l_param_info>},
                          {"wall_time", guarded<l_wall_time>}, {"read_json", guarded<l_read_json>},
                          {"seed", guarded<l_seed>},       {"root", guarded<l_root>},
                          {"out_dir", guarded<l_out_dir>}, {"output", guarded<l_output>},
                          {"limits", guarded<l_limits>},   {"write_file", guarded<l_write_file>},
                          {"json_quote", guarded<l_json_quote>}, {"usage_error", l_usage_error},
                          {nullptr, nullptr}};
  luaL_setfuncs(L, fns, 0);
}

}  // namespace tg::script
