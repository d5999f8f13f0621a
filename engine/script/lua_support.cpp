#include "script/lua_support.h"

#include <cmath>
#include <cstring>
#include <string_view>
#include <filesystem>

#include "script/interrupt.h"
#include "world/state.h"

namespace tg::script {
namespace {

[[noreturn]] void bad_field(const char* fn, const char* key, const char* expected, lua_State* L, int index) {
  throw Error(std::string(fn) + ": field '" + key + "' must be " + expected + ", got " + luaL_typename(L, index));
}

// Pushes t[key] and returns its type.
int push_field(lua_State* L, int table, const char* key) {
  return lua_getfield(L, table, key);
}

}  // namespace

Runtime& runtime_of(lua_State* L) {
  return **static_cast<Runtime**>(lua_getextraspace(L));
}

int raise_error(lua_State* L, const std::string& message) {
  luaL_where(L, 1);
  lua_pushlstring(L, message.data(), message.size());
  lua_concat(L, 2);
  return lua_error(L);
}

bool has_field(lua_State* L, int table, const char* key) {
  const bool present = push_field(L, table, key) != LUA_TNIL;
  lua_pop(L, 1);
  return present;
}

const Option kPoseOptions[4] = {
    {"xyz", Opt::Vec3, "position {x, y, z} (m)"},
    {"pos", Opt::Vec3, "the same as xyz (the name sim:link_pose returns)"},
    {"rpy", Opt::Vec3, "roll, pitch, yaw (rad), instead of quat"},
    {"quat", Opt::Numbers, "a quaternion {w, x, y, z}"},
};

namespace {

const char* expected(Opt type) {
  switch (type) {
    case Opt::Number: return "a number";
    case Opt::Integer: return "a whole number";
    case Opt::Bool: return "a boolean";
    case Opt::String: return "a string";
    case Opt::Vec3: return "a list of 3 numbers";
    case Opt::Rgba: return "a list of 3 or 4 numbers in [0, 1]";
    case Opt::Pose: return "a pose {xyz =, rpy = | quat =}";
    case Opt::Numbers: return "a list of numbers";
    case Opt::Strings: return "a string or a list of strings";
    case Opt::Gain: return "a number or a list of numbers";
    case Opt::Table: return "a table";
    case Opt::Any: return "a value";
  }
  return "a value";
}

bool type_fits(Opt type, int t) {
  switch (type) {
    case Opt::Number:
    case Opt::Integer: return t == LUA_TNUMBER;
    case Opt::Bool: return t == LUA_TBOOLEAN;
    case Opt::String: return t == LUA_TSTRING;
    case Opt::Strings: return t == LUA_TSTRING || t == LUA_TTABLE;
    case Opt::Gain: return t == LUA_TNUMBER || t == LUA_TTABLE;
    case Opt::Any: return true;
    default: return t == LUA_TTABLE;
  }
}

// "fn: field 'key' must be between lo and hi, got v" for a number outside [lo, hi].
void check_range(const std::string& fn, const Option& o, double v) {
  if (o.type == Opt::Integer && v != std::floor(v))
    throw Error(fn + ": field '" + o.key + "' must be a whole number, got " + number_text(v));
  const double lo = o.lo, hi = o.hi;
  if (!(v >= lo && v <= hi)) {
    const std::string range = std::isinf(lo) ? "<= " + number_text(hi)
                              : std::isinf(hi) ? ">= " + number_text(lo)
                                               : "between " + number_text(lo) + " and " + number_text(hi);
    throw Error(fn + ": field '" + o.key + "' must be " + range + ", got " + number_text(v));
  }
  if (o.type == Opt::Integer && std::abs(v) > 2147483647.0)
    throw Error(fn + ": field '" + o.key + "' is too large, got " + number_text(v));
}

[[noreturn]] void unknown_option(const std::string& fn, const std::string& key, std::span<const OptionList> lists) {
  std::string list;
  for (const OptionList& l : lists)
    for (const Option& o : l) list += (list.empty() ? "" : ", ") + std::string(o.key);
  throw Error(fn + ": unknown option '" + (key.empty() ? "(not a name)" : key) + "' (known: " + list + ")");
}

}  // namespace

Options::Options(lua_State* L, int index, std::string fn, std::initializer_list<OptionList> lists)
    : L_(L), index_(lua_isnoneornil(L, index) ? 0 : lua_absindex(L, index)), fn_(std::move(fn)) {
  TG_ASSERT(lists.size() <= lists_.size(), "Options: too many option lists");
  for (const OptionList& l : lists) lists_[nlists_++] = l;
  if (index_ == 0) return;
  if (!lua_istable(L, index_)) throw Error(fn_ + ": expected a table of options, got " + luaL_typename(L, index_));
  const std::span<const OptionList> all(lists_.data(), nlists_);
  lua_pushnil(L);
  while (lua_next(L, index_) != 0) {
    const char* key = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : nullptr;
    const Option* opt = nullptr;
    for (const OptionList& l : all)
      for (const Option& o : l)
        if (key && std::strcmp(o.key, key) == 0) opt = &o;
    if (!opt) {
      const std::string k = key ? key : "";
      lua_pop(L, 2);
      unknown_option(fn_, k, all);
    }
    const int t = lua_type(L, -1);
    if (!type_fits(opt->type, t)) {
      const std::string got = luaL_typename(L, -1);
      lua_pop(L, 2);
      throw Error(fn_ + ": field '" + opt->key + "' must be " + expected(opt->type) + ", got " + got);
    }
    if (opt->type == Opt::Number || opt->type == Opt::Integer) {
      const double v = lua_tonumber(L, -1);
      if (!std::isfinite(v)) throw Error(fn_ + ": field '" + opt->key + "' must be finite");
      check_range(fn_, *opt, v);
    }
    lua_pop(L, 1);
  }
}

const Option& Options::find(const char* key, Opt type) const {
  for (std::size_t i = 0; i < nlists_; ++i)
    for (const Option& o : lists_[i])
      if (std::strcmp(o.key, key) == 0) {
        TG_ASSERT(o.type == type || type == Opt::Any, "Options: an option read as another type than declared");
        return o;
      }
  TG_ASSERT(false, "Options: a key read that the table does not declare");
  return lists_[0][0];
}

bool Options::has(const char* key) const {
  find(key, Opt::Any);
  return index_ != 0 && has_field(L_, index_, key);
}

int Options::push(const char* key) const {
  find(key, Opt::Any);
  if (index_ == 0) {
    lua_pushnil(L_);
    return LUA_TNIL;
  }
  return lua_getfield(L_, index_, key);
}

double Options::number(const char* key) const { return number(key, find(key, Opt::Number).def); }
double Options::number(const char* key, double fallback) const {
  find(key, Opt::Number);
  return index_ ? get_number(L_, index_, key, fallback, fn()) : fallback;
}

int Options::integer(const char* key) const { return integer(key, static_cast<int>(find(key, Opt::Integer).def)); }
int Options::integer(const char* key, int fallback) const {
  find(key, Opt::Integer);
  return index_ ? static_cast<int>(get_number(L_, index_, key, fallback, fn())) : fallback;
}

bool Options::boolean(const char* key) const { return boolean(key, find(key, Opt::Bool).def != 0.0); }
bool Options::boolean(const char* key, bool fallback) const {
  find(key, Opt::Bool);
  return index_ ? get_bool(L_, index_, key, fallback, fn()) : fallback;
}

std::string Options::string(const char* key) const { return string(key, find(key, Opt::String).text); }
std::string Options::string(const char* key, const std::string& fallback) const {
  find(key, Opt::String);
  return index_ ? get_string(L_, index_, key, fallback, fn()) : fallback;
}

Vec3 Options::vec3(const char* key, const Vec3& fallback) const {
  find(key, Opt::Vec3);
  return index_ ? get_vec3(L_, index_, key, fallback, fn()) : fallback;
}

Eigen::Vector4d Options::rgba(const char* key, const Eigen::Vector4d& fallback) const {
  find(key, Opt::Rgba);
  return index_ ? get_rgba(L_, index_, key, fallback, fn()) : fallback;
}

std::vector<double> Options::numbers(const char* key) const {
  find(key, Opt::Numbers);
  std::vector<double> out;
  if (push(key) == LUA_TTABLE) {
    const std::string what = fn_ + " " + key;
    const VecX v = check_vector(L_, -1, -1, what.c_str());
    out.assign(v.data(), v.data() + v.size());
  }
  lua_pop(L_, 1);
  return out;
}

std::vector<std::string> Options::strings(const char* key) const {
  find(key, Opt::Strings);
  std::vector<std::string> out;
  const int t = push(key);
  if (t == LUA_TSTRING) out.emplace_back(lua_tostring(L_, -1));
  if (t == LUA_TTABLE)
    for (int i = 1; i <= static_cast<int>(luaL_len(L_, -1)); ++i) {
      if (lua_geti(L_, -1, i) != LUA_TSTRING) {
        lua_pop(L_, 2);
        throw Error(fn_ + ": " + key + "[" + std::to_string(i) + "] must be a string");
      }
      out.emplace_back(lua_tostring(L_, -1));
      lua_pop(L_, 1);
    }
  lua_pop(L_, 1);
  return out;
}

VecX Options::gain_values(const char* key, int n, const VecX& fallback) const {
  find(key, Opt::Gain);
  VecX v = fallback;
  const int t = push(key);
  if (t == LUA_TNUMBER) v.setConstant(lua_tonumber(L_, -1));
  if (t == LUA_TTABLE) {
    const std::string what = fn_ + " " + key;
    v = check_vector(L_, -1, n, what.c_str());
  }
  lua_pop(L_, 1);
  return v;
}

Pose Options::pose() const {
  for (const Option& o : kPoseOptions) find(o.key, o.type);
  return index_ ? get_pose(L_, index_, fn()) : Pose::Identity();
}

Pose Options::pose(const char* key) const {
  find(key, Opt::Pose);
  if (push(key) != LUA_TTABLE) {
    lua_pop(L_, 1);
    throw Error(fn_ + ": needs " + key + " (a pose {xyz =, rpy = | quat =})");
  }
  const Options p(L_, -1, fn_ + " " + key, kPoseOptions);
  const Pose X = p.pose();
  lua_pop(L_, 1);
  return X;
}

double get_number(lua_State* L, int table, const char* key, double fallback, const char* fn) {
  const int t = push_field(L, table, key);
  double v = fallback;
  if (t == LUA_TNUMBER) v = lua_tonumber(L, -1);
  else if (t != LUA_TNIL) bad_field(fn, key, "a number", L, -1);
  lua_pop(L, 1);
  if (t == LUA_TNUMBER && !std::isfinite(v)) throw Error(std::string(fn) + ": field '" + key + "' must be finite");
  return v;
}

bool get_bool(lua_State* L, int table, const char* key, bool fallback, const char* fn) {
  const int t = push_field(L, table, key);
  bool v = fallback;
  if (t == LUA_TBOOLEAN) v = lua_toboolean(L, -1);
  else if (t != LUA_TNIL) bad_field(fn, key, "a boolean", L, -1);
  lua_pop(L, 1);
  return v;
}

std::string get_string(lua_State* L, int table, const char* key, const std::string& fallback, const char* fn) {
  const int t = push_field(L, table, key);
  std::string v = fallback;
  if (t == LUA_TSTRING) v = lua_tostring(L, -1);
  else if (t != LUA_TNIL) bad_field(fn, key, "a string", L, -1);
  lua_pop(L, 1);
  return v;
}

VecX check_vector(lua_State* L, int index, int n, const char* fn) {
  index = lua_absindex(L, index);
  if (!lua_istable(L, index))
    throw Error(std::string(fn) + ": expected a list of numbers, got " + luaL_typename(L, index));
  const int len = static_cast<int>(luaL_len(L, index));
  if (n >= 0 && len != n)
    throw Error(std::string(fn) + ": expected " + std::to_string(n) + " numbers, got " + std::to_string(len));
  VecX v(len);
  for (int i = 0; i < len; ++i) {
    if (lua_geti(L, index, i + 1) != LUA_TNUMBER) {
      const std::string type = luaL_typename(L, -1);
      lua_pop(L, 1);
      throw Error(std::string(fn) + ": element " + std::to_string(i + 1) + " must be a number, got " + type);
    }
    v[i] = lua_tonumber(L, -1);
    lua_pop(L, 1);
  }
  return v;
}

Vec3 get_vec3(lua_State* L, int table, const char* key, const Vec3& fallback, const char* fn) {
  const int t = push_field(L, table, key);
  if (t == LUA_TNIL) {
    lua_pop(L, 1);
    return fallback;
  }
  if (t != LUA_TTABLE) bad_field(fn, key, "a list of 3 numbers", L, -1);
  const std::string what = std::string(fn) + " " + key;
  VecX v = check_vector(L, -1, 3, what.c_str());
  lua_pop(L, 1);
  if (!v.allFinite()) throw Error(what + ": values must be finite");
  return v;
}

Eigen::Vector4d get_rgba(lua_State* L, int table, const char* key, const Eigen::Vector4d& fallback, const char* fn) {
  const int t = push_field(L, table, key);
  if (t == LUA_TNIL) {
    lua_pop(L, 1);
    return fallback;
  }
  if (t != LUA_TTABLE) bad_field(fn, key, "a list of 3 or 4 numbers in [0, 1]", L, -1);
  const std::string what = std::string(fn) + " " + key;
  VecX v = check_vector(L, -1, -1, what.c_str());
  lua_pop(L, 1);
  if ((v.size() != 3 && v.size() != 4) || (v.array() < 0.0).any() || (v.array() > 1.0).any())
    throw Error(what + ": expected 3 or 4 numbers in [0, 1]");
  return {v[0], v[1], v[2], v.size() == 4 ? v[3] : 1.0};
}

Pose get_pose(lua_State* L, int table, const char* fn) {
  // "pos" is accepted for "xyz", so that the tables sim:link_pose returns can be passed back.
  const Vec3 xyz = get_vec3(L, table, "xyz", get_vec3(L, table, "pos", Vec3::Zero(), fn), fn);
  Mat3 R = Mat3::Identity();
  if (has_field(L, table, "quat")) {
    if (has_field(L, table, "rpy") && !has_field(L, table, "pos"))
      throw Error(std::string(fn) + ": give either rpy or quat, not both");
    lua_getfield(L, table, "quat");
    const std::string what = std::string(fn) + " quat";
    VecX q = check_vector(L, -1, 4, what.c_str());
    lua_pop(L, 1);
    const Quat quat(q[0], q[1], q[2], q[3]);
    if (!q.allFinite() || quat.norm() < 1e-9) throw Error(what + ": expected a finite non-zero quaternion {w, x, y, z}");
    R = quat.normalized().toRotationMatrix();
  } else {
    const Vec3 rpy = get_vec3(L, table, "rpy", Vec3::Zero(), fn);
    R = rpy_to_matrix(rpy.x(), rpy.y(), rpy.z());
  }
  return make_pose(xyz, R);
}

void define_type(lua_State* L, const char* name, const luaL_Reg* methods, lua_CFunction gc) {
  luaL_newmetatable(L, name);
  lua_newtable(L);
  luaL_setfuncs(L, methods, 0);
  lua_setfield(L, -2, "__index");
  lua_pushcfunction(L, gc);
  lua_setfield(L, -2, "__gc");
  lua_pushstring(L, name);
  lua_setfield(L, -2, "__name");
  lua_pop(L, 1);
}

void add_methods(lua_State* L, const char* type, const luaL_Reg* methods) {
  luaL_getmetatable(L, type);
  TG_ASSERT(lua_istable(L, -1), "add_methods: the type is not defined yet");
  lua_getfield(L, -1, "__index");
  luaL_setfuncs(L, methods, 0);
  lua_pop(L, 2);
}

void push_vector(lua_State* L, const double* v, int n) {
  lua_createtable(L, n, 0);
  for (int i = 0; i < n; ++i) {
    lua_pushnumber(L, v[i]);
    lua_rawseti(L, -2, i + 1);
  }
}

void push_vec3(lua_State* L, const Vec3& v) { push_vector(L, v.data(), 3); }

void push_pose(lua_State* L, const Pose& X) {
  lua_createtable(L, 0, 3);
  push_vec3(L, X.translation());
  lua_setfield(L, -2, "pos");
  const Quat q(X.linear());
  const double wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
  push_vector(L, wxyz, 4);
  lua_setfield(L, -2, "quat");
  push_vec3(L, matrix_to_rpy(X.linear()));
  lua_setfield(L, -2, "rpy");
}

void push_param_value(lua_State* L, const ParamValue& v) {
  if (const double* d = std::get_if<double>(&v)) lua_pushnumber(L, *d);
  else if (const long long* i = std::get_if<long long>(&v)) lua_pushinteger(L, *i);
  else if (const bool* b = std::get_if<bool>(&v)) lua_pushboolean(L, *b);
  else lua_pushstring(L, std::get<std::string>(v).c_str());
}

void push_param_values(lua_State* L, const ParamSet& params) {
  lua_newtable(L);
  for (const auto& r : params.resolved()) {
    push_param_value(L, r.value);
    lua_setfield(L, -2, r.decl.name.c_str());
  }
}

const char* budget_exceeded(const Runtime::Impl& impl) {
  if (impl.deadline <= 0.0 && impl.run_deadline <= 0.0 && !impl.stop_on_interrupt) return nullptr;
  const double now = now_seconds();
  if (impl.deadline > 0.0 && now > impl.deadline) return "episode timed out (wall-clock limit reached)";
  if (impl.run_deadline > 0.0 && now > impl.run_deadline) return impl.run_deadline_why.c_str();
  if (impl.stop_on_interrupt && interrupted())
    return std::string_view(interrupt_cause()) == "SIGTERM" ? "interrupted (SIGTERM)" : "interrupted (Ctrl-C)";
  return nullptr;
}

void check_deadline(lua_State* L) {
  if (const char* why = budget_exceeded(runtime_of(L).impl())) throw Error(why);
}

std::string writable_path(lua_State* L, const std::string& path, const char* fn) {
  Runtime& rt = runtime_of(L);
  if (!rt.sandboxed()) return path;
  namespace fs = std::filesystem;
  const std::string& out = rt.options().out_dir;
  if (out.empty()) throw Error(std::string(fn) + ": a confined run (--sandbox, or an evaluated episode) writes no files here");
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::absolute(out), ec);
  const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  const auto rel = p.lexically_relative(root);
  if (ec || rel.empty() || *rel.begin() == "..")
    throw Error(std::string(fn) + ": '" + path + "' is outside the output folder " + out +
                " (--sandbox writes only there: use tg.output(\"name\"))");
  return path;
}

void tighten_time_limit(Runtime::Impl& impl, double deadline, const std::string& why) {
  if (deadline <= 0.0 || (impl.run_deadline > 0.0 && impl.run_deadline <= deadline)) return;
  impl.run_deadline = deadline;
  impl.run_deadline_why = why;
}

SimSummary summarize(const world::State& state) {
  SimSummary s;
  s.sim_time = state.time();
  s.steps = state.steps();
  s.mode = world::sim_mode_name(state.model().settings.mode);
  s.warnings_non_finite_command = state.warnings().non_finite_command;
  s.warnings_non_finite_state = state.warnings().non_finite_state;
  s.warnings_velocity_clamped = state.warnings().velocity_clamped;
  s.warnings_joint_overspeed = state.warnings().joint_overspeed;
  s.warnings_joint_pushed = state.warnings().joint_pushed;
  s.warnings_overspeed_max_ratio = state.warnings().overspeed_max_ratio;
  for (std::size_t i = 0; i < kStageNames.size(); ++i) {
    const StageStats& st = state.timings()[i];
    if (st.count == 0) continue;
    s.stages.emplace_back(std::string(kStageNames[i]),
                          std::array<double, 4>{st.mean_s(), st.stddev_s(), st.max_s, static_cast<double>(st.count)});
  }
  return s;
}

}  // namespace tg::script
