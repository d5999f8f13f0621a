#include "script/runtime.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "core/clock.h"
#include "core/cpu.h"
#include "core/json.h"
#include "script/interrupt.h"
#include "script/lua_support.h"
#include "script/render_state.h"
#include "twin/twin.h"
#include "world/model.h"
#include "world/state.h"

#ifndef TWINGUARD_VERSION
#define TWINGUARD_VERSION "unknown"
#endif

namespace tg::script {
namespace {

namespace fs = std::filesystem;

// Message handler: the error text plus a traceback, as the user will read it (a usage error,
// kUsageMark and its message, without one).
int traceback(lua_State* L) {
  if (lua_type(L, 1) == LUA_TSTRING) {
    std::size_t len = 0;
    const char* s = lua_tolstring(L, 1, &len);
    const std::size_t at = std::string_view(s, len).find(kUsageMark);
    if (at != std::string_view::npos) {
      lua_pushlstring(L, s + at, len - at);
      return 1;
    }
  }
  const char* msg = lua_tostring(L, 1);
  if (!msg && luaL_getmetafield(L, 1, "__tostring") != LUA_TNIL) {
    lua_pop(L, 1);
    msg = luaL_tolstring(L, 1, nullptr);
  }
  // error({}) or error(nil): say so, not 'table: 0x55d0c3a1'.
  if (!msg)
    msg = lua_pushfstring(L, "an error was raised with a %s value, not a message (error(\"...\") takes a string)",
                          luaL_typename(L, 1));
  luaL_traceback(L, L, msg, 1);
  return 1;
}

// Count hook of every state: ends Lua that runs past an episode's deadline or the run's time
// limit (a loop in Lua), or that Ctrl-C should stop.
void budget_hook(lua_State* L, lua_Debug*) {
  if (const char* why = budget_exceeded(runtime_of(L).impl())) luaL_error(L, "%s", why);
}

// The Lua heap, counted against its limit: an allocation beyond it fails (Lua raises a memory
// error, which the runtime reports as the limit).
void* counted_alloc(void* ud, void* ptr, std::size_t osize, std::size_t nsize) {
  auto* heap = static_cast<Runtime::Impl::Heap*>(ud);
  const std::size_t old = ptr ? osize : 0;
  if (nsize == 0) {
    std::free(ptr);
    heap->used -= old;
    return nullptr;
  }
  if (heap->limit > 0 && nsize > old && heap->used - old + nsize > heap->limit) {
    heap->exceeded = true;
    return nullptr;
  }
  void* p = std::realloc(ptr, nsize);
  if (p) heap->used = heap->used - old + nsize;
  return p;
}

// os.exit([code]) in a scene: true/none is 0, false is 1, a number is itself (0..255).
int scene_exit(lua_State* L) {
  int code = 0;
  if (lua_isboolean(L, 1)) code = lua_toboolean(L, 1) ? 0 : 1;
  else if (!lua_isnoneornil(L, 1)) code = static_cast<int>(std::clamp<lua_Integer>(luaL_checkinteger(L, 1), 0, 255));
  Runtime::Impl& impl = runtime_of(L).impl();
  impl.exit_code = code;
  return luaL_error(L, "the scene called os.exit(%d)", code);
}

// The console, the only file a confined scene can write to.
int console_write(lua_State* L) {
  const int n = lua_gettop(L);
  for (int i = 1; i <= n; ++i) {
    std::size_t len = 0;
    const char* text = luaL_checklstring(L, i, &len);
    std::fwrite(text, 1, len, stdout);
  }
  return 0;
}

int console_flush(lua_State*) {
  std::fflush(stdout);
  return 0;
}

// --sandbox (and every tuning worker): no debug library (it could lift the budgets), no
// dofile/loadfile, no io but the console, no os.execute/remove/rename/tmpname/getenv, no C
// libraries for require, no binary chunks for load; files are written only under --out
// (writable_path).
void confine(lua_State* L) {
  for (const char* name : {"debug", "dofile", "loadfile"}) {
    lua_pushnil(L);
    lua_setglobal(L, name);
  }
  const luaL_Reg console[] = {{"write", console_write}, {"flush", console_flush}, {nullptr, nullptr}};
  luaL_newlib(L, console);
  lua_setglobal(L, "io");
  lua_getglobal(L, "os");
  for (const char* name : {"execute", "remove", "rename", "tmpname", "getenv", "setlocale"}) {
    lua_pushnil(L);
    lua_setfield(L, -2, name);
  }
  lua_pop(L, 1);
  lua_getglobal(L, "package");
  lua_pushnil(L);
  lua_setfield(L, -2, "loadlib");
  lua_pushstring(L, "");
  lua_setfield(L, -2, "cpath");
  lua_getfield(L, -1, "searchers");  // keep the preload and the Lua searchers; drop the C ones
  lua_pushnil(L);
  lua_rawseti(L, -2, 4);
  lua_pushnil(L);
  lua_rawseti(L, -2, 3);
  lua_pop(L, 2);
  lua_getglobal(L, "string");
  lua_pushnil(L);
  lua_setfield(L, -2, "dump");
  lua_pop(L, 1);
  const char* text_only_load =
      "local real = load\n"
      "load = function(chunk, name, _, ...)\n"
      "  if select('#', ...) > 0 then return real(chunk, name, 't', ...) end\n"
      "  return real(chunk, name, 't')\n"
      "end\n";
  if (luaL_dostring(L, text_only_load) != LUA_OK) throw Error("sandbox: " + std::string(lua_tostring(L, -1)));
}

int open_twinguard(lua_State* L) {
  lua_getglobal(L, "tg");
  return 1;
}

void push_table(lua_State* L, const LuaTable& t) {
  lua_createtable(L, 0, static_cast<int>(t.fields.size()));
  for (const auto& [name, v] : t.fields) {
    if (const bool* b = std::get_if<bool>(&v)) lua_pushboolean(L, *b);
    else if (const long long* i = std::get_if<long long>(&v)) lua_pushinteger(L, static_cast<lua_Integer>(*i));
    else if (const double* d = std::get_if<double>(&v)) lua_pushnumber(L, *d);
    else if (const std::string* s = std::get_if<std::string>(&v)) lua_pushlstring(L, s->data(), s->size());
    else {
      const auto& items = std::get<std::vector<LuaTable>>(v);
      lua_createtable(L, static_cast<int>(items.size()), 0);
      for (std::size_t k = 0; k < items.size(); ++k) {
        push_table(L, items[k]);
        lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
      }
    }
    lua_setfield(L, -2, name.c_str());
  }
}

// In protected mode: (module, function, LuaTable*) -> require(module)[function](options).
int call_module_function(lua_State* L) {
  const char* module = luaL_checkstring(L, 1);
  const char* function = luaL_checkstring(L, 2);
  const auto* options = static_cast<const LuaTable*>(lua_touserdata(L, 3));
  lua_getglobal(L, "require");
  lua_pushvalue(L, 1);
  lua_call(L, 1, 1);
  if (lua_getfield(L, -1, function) != LUA_TFUNCTION) return luaL_error(L, "module '%s' has no function '%s'", module, function);
  push_table(L, *options);
  lua_call(L, 1, 0);
  return 0;
}

// The parameter table of an episode: the parameters are kept out of the table itself (upvalue
// 1 holds them) and read through __index, which notes each read in the set of upvalue 2;
// writes to them go to upvalue 1, other keys into the table; pairs() gives the whole table (and
// counts as reading them all). The scene sees the same values and keys as in a plain table,
// except through rawget and next.
int tracked_index(lua_State* L) {
  lua_pushvalue(L, 2);
  if (lua_rawget(L, lua_upvalueindex(1)) != LUA_TNIL) {
    lua_pushvalue(L, 2);
    lua_pushboolean(L, 1);
    lua_rawset(L, lua_upvalueindex(2));
  }
  return 1;
}
int tracked_newindex(lua_State* L) {
  lua_pushvalue(L, 2);
  const bool tracked = lua_rawget(L, lua_upvalueindex(1)) != LUA_TNIL;
  lua_pop(L, 1);
  lua_settop(L, 3);
  if (tracked) lua_rawset(L, lua_upvalueindex(1));
  else lua_rawset(L, 1);
  return 0;
}
int tracked_pairs(lua_State* L) {
  lua_newtable(L);  // a copy of the whole table, to iterate
  const int copy = lua_gettop(L);
  for (int from : {1, lua_upvalueindex(1)}) {
    lua_pushnil(L);
    while (lua_next(L, from)) {
      if (from != 1) {
        lua_pushvalue(L, -2);
        lua_pushboolean(L, 1);
        lua_rawset(L, lua_upvalueindex(2));
      }
      lua_pushvalue(L, -2);
      lua_insert(L, -2);
      lua_rawset(L, copy);
    }
  }
  lua_pushcfunction(L, [](lua_State* S) {
    luaL_checktype(S, 1, LUA_TTABLE);
    lua_settop(S, 2);
    if (lua_next(S, 1)) return 2;
    lua_pushnil(S);
    return 1;
  });
  lua_pushvalue(L, copy);
  lua_pushnil(L);
  return 3;
}

}  // namespace

std::string resolve_data_path(const std::string& path, const std::string& scene_dir, const std::string& root) {
  if (path.empty()) throw Error("empty file name");
  const fs::path p(path);
  if (p.is_absolute()) {
    if (!fs::exists(p)) throw Error("file not found: " + path);
    return path;
  }
  std::vector<fs::path> tried = {p};
  if (!scene_dir.empty()) tried.push_back(fs::path(scene_dir) / p);
  if (!root.empty()) tried.push_back(fs::path(root) / p);
  for (const fs::path& c : tried)
    if (fs::exists(c)) return c.lexically_normal().string();
  std::string list;
  for (const fs::path& c : tried) list += (list.empty() ? "" : ", ") + c.lexically_normal().string();
  throw Error("file not found: " + path + " (looked in: " + list + ")");
}

Runtime::Runtime(RunOptions options)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()), start_time_(now_seconds()) {
  for (const auto& s : options_.sets) params_.add_override(s);
  impl_->scene_dir = fs::path(options_.scene_path).parent_path().string();
  if (!(options_.memory_limit_mb >= 0.0 && options_.memory_limit_mb < 1e9) || !(options_.time_limit_s >= 0.0))
    throw Error("time and memory limits must be >= 0 (0: none)");
  // The heap limit applies once the state is set up (below): the libraries and bindings open
  // unprotected, where running out of memory could only abort.
  impl_->heap.limit = 0;
  impl_->stop_on_interrupt = options_.stop_on_interrupt;
  if (options_.time_limit_s > 0.0)
    tighten_time_limit(*impl_, start_time_ + options_.time_limit_s,
                       "time limit of " + param_value_text(ParamValue(options_.time_limit_s)) + " s reached (--time-limit)");
  if (options_.deadline > 0.0) tighten_time_limit(*impl_, options_.deadline, "time limit of the batch reached");
  L_ = lua_newstate(counted_alloc, &impl_->heap);
  if (!L_) throw Error("cannot create a Lua state (out of memory)");
  *static_cast<Runtime**>(lua_getextraspace(L_)) = this;
  lua_atpanic(L_, [](lua_State* L) -> int {
    std::fprintf(stderr, "twinguard: unprotected Lua error: %s\n", lua_tostring(L, -1) ? lua_tostring(L, -1) : "?");
    std::abort();
  });
  luaL_openlibs(L_);
  lua_sethook(L_, budget_hook, LUA_MASKCOUNT, 100000);

  lua_newtable(L_);
  open_scene_bindings(L_);
  open_geometry_bindings(L_);
  open_control_bindings(L_);
  open_tuning_bindings(L_);
  open_report_bindings(L_);
  open_render_bindings(L_);
  lua_pushstring(L_, TWINGUARD_VERSION);
  lua_setfield(L_, -2, "version");
  lua_setglobal(L_, "tg");
  open_world_bindings(L_);
  open_human_bindings(L_);
  open_render_sim_bindings(L_);
  open_control_sim_bindings(L_);
  open_perception_bindings(L_);

  // require "twinguard" gives the same table; scripts/ and the scene's folder are on the path.
  luaL_getsubtable(L_, LUA_REGISTRYINDEX, LUA_PRELOAD_TABLE);
  lua_pushcfunction(L_, open_twinguard);
  lua_setfield(L_, -2, "twinguard");
  lua_pop(L_, 1);
  lua_getglobal(L_, "package");
  std::string path;
  if (!impl_->scene_dir.empty()) path += impl_->scene_dir + "/?.lua;";
  if (!options_.root.empty()) path += options_.root + "/scripts/?.lua;";
  lua_getfield(L_, -1, "path");
  if (!sandboxed()) path += lua_tostring(L_, -1);  // confined: only the scene's folder and scripts/
  lua_pop(L_, 1);
  lua_pushstring(L_, path.c_str());
  lua_setfield(L_, -2, "path");
  lua_pop(L_, 1);
  // os.exit ends the scene like an error that carries its code: the outputs are still written.
  lua_getglobal(L_, "os");
  lua_pushcfunction(L_, scene_exit);
  lua_setfield(L_, -2, "exit");
  lua_pop(L_, 1);
  if (sandboxed()) confine(L_);

  // Same seed, same run: math.random is seeded from --seed.
  lua_getglobal(L_, "math");
  lua_getfield(L_, -1, "randomseed");
  lua_pushinteger(L_, static_cast<lua_Integer>(options_.seed));
  lua_call(L_, 1, 0);
  lua_pop(L_, 1);
  const auto limit = static_cast<std::size_t>(options_.memory_limit_mb * 1024.0 * 1024.0);
  if (limit > 0 && impl_->heap.used >= limit)
    throw Error("a memory limit of " + param_value_text(ParamValue(options_.memory_limit_mb)) +
                " MiB is below the " + param_value_text(ParamValue(std::ceil(static_cast<double>(impl_->heap.used) / 1024.0) / 1024.0)) +
                " MiB the Lua state holds before the scene runs");
  impl_->heap.limit = limit;
}

std::vector<std::string> Runtime::warning_lines() const {
  std::vector<std::string> lines;
  for (std::size_t k = 0; k < impl_->sims.size(); ++k) {
    const auto& sim = impl_->sims[k];
    const SimSummary s = sim.twin ? summarize(sim.twin->state()) : sim.summary;
    std::string parts;
    auto add = [&](const std::string& p) { parts += (parts.empty() ? "" : "; ") + p; };
    if (s.warnings_joint_overspeed > 0)
      add(std::to_string(s.warnings_joint_overspeed) + " steps with a joint faster than " +
          param_value_text(ParamValue(world::Warnings::kOverspeedFactor)) + " x its limit (up to " +
          param_value_text(ParamValue(std::round(s.warnings_overspeed_max_ratio * 10.0) / 10.0)) +
          " x): the physics did not follow the commands (bodies interpenetrating or pushed, or a joint servo "
          "overshooting in dynamic mode)");
    if (s.warnings_joint_pushed > 0)
      add(std::to_string(s.warnings_joint_pushed) + " steps with a joint pushed off its command by more than " +
          param_value_text(ParamValue(world::Warnings::kPushedFraction)) + " x its limit");
    if (s.warnings_non_finite_state > 0)
      add(std::to_string(s.warnings_non_finite_state) + " non-finite physics states (reset to zero)");
    if (s.warnings_non_finite_command > 0) add(std::to_string(s.warnings_non_finite_command) + " non-finite commands (replaced by 0)");
    if (s.warnings_velocity_clamped > 0)
      add(std::to_string(s.warnings_velocity_clamped) +
          " commands beyond a joint's velocity limit, scaled down to it (the speed asked for was not commanded)");
    if (!parts.empty()) lines.push_back("simulation " + std::to_string(k + 1) + ": " + parts);
  }
  return lines;
}

bool Runtime::sandboxed() const { return options_.sandbox || options_.worker_model != nullptr; }

std::optional<int> Runtime::exit_code() const { return impl_->exit_code; }

std::string Runtime::memory_message() {
  Impl::Heap& h = impl_->heap;
  const bool limit = h.exceeded;
  h.exceeded = false;
  if (!limit) return "out of memory";
  return "the scene's Lua memory reached its limit of " +
         param_value_text(ParamValue(static_cast<double>(h.limit) / (1024.0 * 1024.0))) + " MiB (--memory-limit, tg.limits)";
}

Runtime::~Runtime() {
  impl_->workers.clear();
  if (L_) lua_close(L_);
}

std::shared_ptr<const world::Model> Runtime::compiled_model() const { return impl_->model; }

bool Runtime::has_episode() const { return impl_->episode_ref != LUA_NOREF; }

std::unique_ptr<Runtime> Runtime::make_worker() {
  if (!compiled_model()) throw Error("tg.evaluate: the scene has not compiled its model (tg.compile) yet");
  RunOptions o = options_;
  o.tuning = true;
  o.worker_model = compiled_model();
  o.out_dir.clear();
  o.remote = nullptr;
  // The batch's budgets: its run's time limit and heap limit (as the scene set them).
  o.time_limit_s = 0.0;
  o.deadline = impl_->run_deadline;
  o.memory_limit_mb = static_cast<double>(impl_->heap.limit) / (1024.0 * 1024.0);
  // A run or the repl, which Ctrl-C ends, stops its episodes too (they are cut short, not
  // scored); optimize, sweep and campaign let the running ones finish and keep them.
  o.stop_on_interrupt = options_.stop_on_interrupt;
  auto w = std::make_unique<Runtime>(o);
  w->run();
  if (!w->has_episode()) throw Error("tg.evaluate: the scene registers no episode when run as a worker");
  return w;
}

EpisodeResult Runtime::run_episode(const std::vector<std::pair<std::string, double>>& params, double timeout_s,
                                   std::optional<std::uint64_t> seed) {
  EpisodeResult out;
  // The episode's seed, for its duration (this runtime runs one episode at a time).
  struct SeedScope {
    RunOptions& o;
    std::uint64_t saved;
    ~SeedScope() { o.seed = saved; }
  } seed_scope{options_, options_.seed};
  if (seed) options_.seed = *seed;
  const double start = now_seconds();
  auto fail = [&](const std::string& why) {
    out = {};
    out.failure = why;
    out.wall_s = now_seconds() - start;
    return out;
  };
  if (!has_episode()) return fail("the scene registered no episode");
  // Parameter values must be declared and in range; the rest keep their resolved values.
  for (const auto& [name, v] : params) {
    const ResolvedParam* r = params_.find(name);
    if (!r) return fail("unknown parameter '" + name + "'");
    if (r->decl.type == ParamType::Boolean) {
      if (v != 0.0 && v != 1.0) return fail("parameter '" + name + "' is a boolean: true or false");
      continue;
    }
    if (r->decl.type != ParamType::Number && r->decl.type != ParamType::Integer)
      return fail("parameter '" + name + "' is not numeric");
    if (!std::isfinite(v) || (r->decl.min && v < *r->decl.min) || (r->decl.max && v > *r->decl.max))
      return fail("parameter '" + name + "' = " + param_value_text(ParamValue(v)) + " is out of range");
  }
  const int top = lua_gettop(L_);
  lua_pushcfunction(L_, traceback);
  lua_newtable(L_);  // the names of the declared parameters the episode read
  const int read_set = lua_gettop(L_);
  lua_rawgeti(L_, LUA_REGISTRYINDEX, impl_->episode_ref);
  // The episode's parameter table: every declared parameter, the job's values over the resolved
  // ones, read through a metatable that notes which the episode reads (params_read).
  lua_newtable(L_);
  const int table = lua_gettop(L_);
  push_param_values(L_, params_);
  const int tracked = lua_gettop(L_);
  for (const auto& [name, v] : params) {
    if (params_.find(name)->decl.type == ParamType::Boolean)
      lua_pushboolean(L_, v != 0.0);
    else
      lua_pushnumber(L_, v);
    lua_setfield(L_, tracked, name.c_str());
  }
  lua_createtable(L_, 0, 3);
  const std::pair<const char*, lua_CFunction> methods[] = {
      {"__index", tracked_index}, {"__newindex", tracked_newindex}, {"__pairs", tracked_pairs}};
  for (const auto& [method, fn] : methods) {
    lua_pushvalue(L_, tracked);
    lua_pushvalue(L_, read_set);
    lua_pushcclosure(L_, fn, 2);
    lua_setfield(L_, -2, method);
  }
  lua_setmetatable(L_, table);
  lua_pop(L_, 1);  // the job's values (the closures hold them)
  // Every episode starts from the same random state: results do not depend on the worker.
  lua_getglobal(L_, "math");
  lua_getfield(L_, -1, "randomseed");
  lua_pushinteger(L_, static_cast<lua_Integer>(options_.seed));
  lua_call(L_, 1, 0);
  lua_pop(L_, 1);
  const std::size_t sims_before = impl_->sims.size();
  impl_->deadline = start + timeout_s;
  const int rc = lua_pcall(L_, 1, 1, top + 1);  // the result replaces the function, above the read set
  impl_->deadline = 0.0;
  long long non_finite = 0;
  for (std::size_t k = sims_before; k < impl_->sims.size(); ++k)
    if (impl_->sims[k].twin) non_finite += impl_->sims[k].twin->state().warnings().total();
  impl_->sims.resize(sims_before);  // the episode's states are not part of the run's report
  if (rc != LUA_OK) {
    std::string msg = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "error";
    if (rc == LUA_ERRMEM) msg = memory_message();
    lua_settop(L_, top);
    lua_gc(L_, LUA_GCCOLLECT);
    if (const std::size_t at = msg.find(kUsageMark); at != std::string::npos) msg = msg.substr(at + kUsageMark.size());
    return fail(msg.substr(0, msg.find("\nstack traceback")));
  }
  if (!lua_istable(L_, -1)) {
    lua_settop(L_, top);
    return fail("the episode must return a table with a number f");
  }
  lua_pushnil(L_);
  while (lua_next(L_, read_set)) {
    out.params_read.emplace_back(lua_tostring(L_, -2));  // only names of declared parameters
    lua_pop(L_, 1);
  }
  std::sort(out.params_read.begin(), out.params_read.end());
  const int res = lua_gettop(L_);
  lua_pushnil(L_);
  while (lua_next(L_, res)) {
    if (lua_type(L_, -2) == LUA_TSTRING) {
      const std::string key = lua_tostring(L_, -2);
      if (lua_type(L_, -1) == LUA_TNUMBER) {
        out.values.emplace_back(key, lua_tonumber(L_, -1));
      } else if (lua_istable(L_, -1)) {
        std::vector<std::pair<std::string, double>> g;
        lua_pushnil(L_);
        while (lua_next(L_, -2)) {
          if (lua_type(L_, -2) == LUA_TSTRING && lua_type(L_, -1) == LUA_TNUMBER) g.emplace_back(lua_tostring(L_, -2), lua_tonumber(L_, -1));
          lua_pop(L_, 1);
        }
        std::sort(g.begin(), g.end());
        out.groups.emplace_back(key, std::move(g));
      }
    }
    lua_pop(L_, 1);
  }
  lua_settop(L_, top);
  lua_gc(L_, LUA_GCCOLLECT);  // frees the episode's simulation states now
  std::sort(out.values.begin(), out.values.end());
  std::sort(out.groups.begin(), out.groups.end());
  out.wall_s = now_seconds() - start;
  bool has_f = false;
  for (const auto& [k, v] : out.values)
    if (k == "f") {
      has_f = true;
      out.f = v;
    }
  if (!has_f) return fail("the episode returned no number f");
  if (!std::isfinite(out.f)) return fail("the episode's fitness is not finite");
  if (non_finite > 0) return fail("the simulation produced non-finite values (" + std::to_string(non_finite) + " warnings)");
  return out;
}

double Runtime::wall_time_s() const { return now_seconds() - start_time_; }

void Runtime::protected_call(int nargs, const std::string& what) {
  const int base = lua_gettop(L_) - nargs;
  lua_pushcfunction(L_, traceback);
  lua_insert(L_, base);
  const int rc = lua_pcall(L_, nargs, 0, base);
  lua_remove(L_, base);
  if (rc != LUA_OK) {
    std::string msg = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "unknown error";
    if (rc == LUA_ERRMEM) msg = memory_message();
    lua_pop(L_, 1);
    lua_gc(L_, LUA_GCCOLLECT);
    if (const std::size_t at = msg.find(kUsageMark); at != std::string::npos)
      throw CommandLineError(msg.substr(at + kUsageMark.size()));
    throw ScriptError(what + ": " + msg);
  }
}

void Runtime::run() {
  const std::string& scene = options_.scene_path;
  if (!fs::exists(scene)) throw Error(scene + ": scene file not found");
  if (luaL_loadfile(L_, scene.c_str()) != LUA_OK) {
    std::string msg = lua_tostring(L_, -1);
    lua_pop(L_, 1);
    throw ScriptError("error in scene " + msg);
  }
  protected_call(0, "error in scene");
  check_budget_cut();
  try {
    params_.check_all_overrides_used();
  } catch (const Error& e) {
    throw CommandLineError(e.what());  // a --set of a parameter the scene never declared
  }
  trace_.finish();
}

void Runtime::check_budget_cut() const {
  if (impl_->budget_cut)
    throw Error(impl_->run_deadline_why + ": the episodes it cut short were not scored");
}

void Runtime::run_string(const std::string& code, const std::string& chunk_name) {
  if (luaL_loadbuffer(L_, code.data(), code.size(), chunk_name.c_str()) != LUA_OK) {
    std::string msg = lua_tostring(L_, -1);
    lua_pop(L_, 1);
    throw ScriptError("error in " + msg);
  }
  protected_call(0, "error");
}

void Runtime::call_module(const std::string& module, const std::string& function, const LuaTable& options) {
  lua_pushcfunction(L_, call_module_function);
  lua_pushstring(L_, module.c_str());
  lua_pushstring(L_, function.c_str());
  lua_pushlightuserdata(L_, const_cast<LuaTable*>(&options));  // read only, built into a table in protected mode
  protected_call(3, "error");
  check_budget_cut();
}

void Runtime::screenshot(const std::string& path) { screenshot_last_sim(L_, path); }
std::shared_ptr<twin::RenderDevice> Runtime::render_device() { return device_of(L_); }
bool Runtime::stop_requested() const { return interrupted() || (options_.stop && options_.stop->load()); }
std::string Runtime::close_video() { return close_video_file(L_); }

long long Runtime::frames_written() const { return frames_written_of(L_); }

bool Runtime::compiles(const std::string& code, std::string* message) {
  const bool ok = luaL_loadbuffer(L_, code.data(), code.size(), "=stdin") == LUA_OK;
  if (!ok && message) *message = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "";
  lua_pop(L_, 1);
  return ok;
}

std::string Runtime::eval_string(const std::string& code) {
  run_string("__tg_eval = tostring((function() " + code + " end)())", "=eval");
  lua_getglobal(L_, "__tg_eval");
  std::string out = lua_tostring(L_, -1) ? lua_tostring(L_, -1) : "";
  lua_pop(L_, 1);
  return out;
}

void Runtime::write_outputs(const std::string& dir, const std::string& error_message) const {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw Error(dir + ": cannot create the output folder" + (ec ? " (" + ec.message() + ")" : ""));

  JsonWriter m;
  m.begin_object();
  m.key("scene").value(options_.scene_path);
  m.key("seed").value(static_cast<long long>(options_.seed));
  m.key("status").value(error_message.empty() ? "ok" : "error");
  if (!error_message.empty()) m.key("error").value(error_message);
  m.key("metrics").begin_object();
  for (const auto& [name, v] : metrics_.items()) {
    m.key(name);
    if (const double* d = std::get_if<double>(&v)) m.value(*d);
    else if (const bool* b = std::get_if<bool>(&v)) m.value(*b);
    else if (const std::string* s = std::get_if<std::string>(&v)) m.value(*s);
    else {
      m.begin_array();
      for (double x : std::get<std::vector<double>>(v)) m.value(x);
      m.end_array();
    }
  }
  m.end_object();
  const double wall = wall_time_s();
  m.key("run").begin_object();
  m.key("wall_time_s").value(wall);
  m.key("hot_loops").value(cpu::isa());  // which build of the hot loops the timings are of (core/cpu.h)
  m.key("simulations").begin_array();
  for (const auto& sim : impl_->sims) {
    const SimSummary s = sim.twin ? summarize(sim.twin->state()) : sim.summary;
    m.begin_object();
    m.key("mode").value(s.mode);
    m.key("sim_time_s").value(s.sim_time);
    m.key("steps").value(s.steps);
    m.key("real_time_factor").value(wall > 0.0 ? s.sim_time / wall : 0.0);
    m.key("warnings").begin_object();
    m.key("non_finite_command").value(s.warnings_non_finite_command);
    m.key("non_finite_state").value(s.warnings_non_finite_state);
    m.key("velocity_clamped").value(s.warnings_velocity_clamped);
    m.key("joint_overspeed_steps").value(s.warnings_joint_overspeed);
    m.key("joint_speed_max_ratio").value(s.warnings_overspeed_max_ratio);
    m.key("joint_pushed_steps").value(s.warnings_joint_pushed);
    m.end_object();
    m.key("stages").begin_object();
    for (const auto& [name, st] : s.stages) {
      m.key(name).begin_object();
      m.key("mean_ms").value(st[0] * 1e3);
      m.key("std_ms").value(st[1] * 1e3);
      m.key("max_ms").value(st[2] * 1e3);
      m.key("count").value(static_cast<long long>(st[3]));
      m.end_object();
    }
    m.end_object();
    m.end_object();
  }
  m.end_array();
  m.end_object();
  m.end_object();
  write_text_file((fs::path(dir) / "metrics.json").string(), m.str());

  write_text_file((fs::path(dir) / "trace.csv").string(), trace_.csv());
  if (impl_->model && !impl_->model->robots.empty())
    write_text_file((fs::path(dir) / "self_collision.json").string(), world::self_collision_json(*impl_->model));

  JsonWriter p;
  p.begin_object();
  for (const auto& r : params_.resolved()) {
    p.key(r.decl.name).begin_object();
    auto put = [&](const ParamValue& v) {
      if (const double* d = std::get_if<double>(&v)) p.value(*d);
      else if (const long long* i = std::get_if<long long>(&v)) p.value(*i);
      else if (const bool* b = std::get_if<bool>(&v)) p.value(*b);
      else p.value(std::get<std::string>(v));
    };
    p.key("value");
    put(r.value);
    p.key("default");
    put(r.decl.default_value);
    p.key("type").value(param_type_name(r.decl.type));
    if (r.decl.min) p.key("min").value(*r.decl.min);
    if (r.decl.max) p.key("max").value(*r.decl.max);
    if (!r.decl.choices.empty()) {
      p.key("choices").begin_array();
      for (const auto& c : r.decl.choices) p.value(c);
      p.end_array();
    }
    p.key("source").value(r.overridden ? "--set" : "default");
    if (!r.decl.doc.empty()) p.key("doc").value(r.decl.doc);
    p.key("declared_at").value(r.decl.where);
    p.end_object();
  }
  p.end_object();
  write_text_file((fs::path(dir) / "params.json").string(), p.str());
}

std::vector<std::string> Runtime::output_files() const {
  std::vector<std::string> files = {"metrics.json", "trace.csv", "params.json"};
  if (impl_->model && !impl_->model->robots.empty()) files.push_back("self_collision.json");
  return files;
}

}  // namespace tg::script
