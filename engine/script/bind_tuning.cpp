// Tuning from Lua: criteria (tg.step_response, tg.rms), fitness (tg.fitness, Eq. 9-13),
// episodes (tg.episode) and their parallel batch evaluation (tg.evaluate): one Model, one
// worker runtime (Lua state) per thread, each episode on a fresh State of that Model.
#include "core/clock.h"
#include "script/interrupt.h"
#include "script/lua_support.h"
#include "tuning/criteria.h"
#include "tuning/episode.h"
#include "world/state.h"

namespace tg::script {
namespace {

std::vector<double> number_list(lua_State* L, int index, const char* what) {
  const VecX v = check_vector(L, index, -1, what);
  return std::vector<double>(v.data(), v.data() + v.size());
}

constexpr Option kStepResponseOptions[] = {
    {"start", Opt::Number, "the value before the step (required)"},
    {"target", Opt::Number, "the value after it (required)"},
    {"t_step", Opt::Number, "time of the step (s)"},
    {"band", Opt::Number, "settling band, a fraction of the step", 0.02},
    {"band_min", Opt::Number, "settling band at least this wide (absolute)"},
};

// tg.step_response(t, y, {start, target, t_step = 0, band = 0.02, band_min = 0})
int l_step_response(lua_State* L) {
  const auto t = number_list(L, 1, "tg.step_response t");
  const auto y = number_list(L, 2, "tg.step_response y");
  luaL_checktype(L, 3, LUA_TTABLE);
  const Options o(L, 3, "tg.step_response", kStepResponseOptions);
  if (!o.has("start") || !o.has("target")) throw Error("tg.step_response: needs start and target");
  const auto r = tuning::step_response(t, y, o.number("start"), o.number("target"), o.number("t_step"), o.number("band"),
                                       o.number("band_min"));
  lua_createtable(L, 0, 4);
  lua_pushnumber(L, r.steady_state_error);
  lua_setfield(L, -2, "steady_state_error");
  lua_pushnumber(L, r.overshoot_pct);
  lua_setfield(L, -2, "overshoot_pct");
  lua_pushnumber(L, r.settling_time);
  lua_setfield(L, -2, "settling_time");
  lua_pushboolean(L, r.settled);
  lua_setfield(L, -2, "settled");
  return 1;
}

int l_rms(lua_State* L) {
  lua_pushnumber(L, tuning::rms(number_list(L, 1, "tg.rms")));
  return 1;
}

constexpr Option kFitnessOptions[] = {
    {"criteria", Opt::Table, "{{name, centre, slope, higher}, ...}: how each raw criterion maps to [0, 1] (Eq. 9)"},
    {"subtasks", Opt::Table, "{{name, weight, criteria}, ...}: the weighted groups (Eq. 11-13)"},
    {"regularize", Opt::Bool, "the xi factor of Eq. 10", 1},
};

constexpr Option kCriterionOptions[] = {
    {"name", Opt::String, "the raw value's name"},
    {"centre", Opt::Number, "where S is 0.5"},
    {"slope", Opt::Number, "steepness of S", 1.0},
    {"higher", Opt::Bool, "higher raw values are better (distances)"},
};

constexpr Option kSubtaskOptions[] = {
    {"name", Opt::String, "the subtask's name"},
    {"weight", Opt::Number, "its weight in f"},
    {"criteria", Opt::Strings, "the names of its criteria"},
};

tuning::FitnessSpec check_spec(lua_State* L, int index) {
  luaL_checktype(L, index, LUA_TTABLE);
  const Options o(L, index, "tg.fitness spec", kFitnessOptions);
  tuning::FitnessSpec spec;
  spec.regularize = o.boolean("regularize");
  if (o.push("criteria") != LUA_TTABLE) throw Error("tg.fitness: spec needs criteria = {{name, centre, slope, higher}, ...}");
  for (int i = 1; i <= static_cast<int>(luaL_len(L, -1)); ++i) {
    lua_geti(L, -1, i);
    const Options c(L, -1, "tg.fitness spec criteria[" + std::to_string(i) + "]", kCriterionOptions);
    spec.criteria.push_back({c.string("name"), c.number("centre"), c.number("slope"), c.boolean("higher")});
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  if (o.push("subtasks") != LUA_TTABLE) throw Error("tg.fitness: spec needs subtasks = {{name, weight, criteria}, ...}");
  for (int i = 1; i <= static_cast<int>(luaL_len(L, -1)); ++i) {
    lua_geti(L, -1, i);
    const Options c(L, -1, "tg.fitness spec subtasks[" + std::to_string(i) + "]", kSubtaskOptions);
    tuning::Subtask s;
    s.name = c.string("name");
    s.weight = c.number("weight");
    s.criteria = c.strings("criteria");
    spec.subtasks.push_back(s);
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  tuning::validate(spec);
  return spec;
}

// tg.fitness(raw, spec) -> {f, xi, subtasks = {name = f_i}, mapped = {name = S(raw)}}
int l_fitness(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const tuning::FitnessSpec spec = check_spec(L, 2);
  std::vector<double> raw;
  for (const auto& c : spec.criteria) {
    if (lua_getfield(L, 1, c.name.c_str()) != LUA_TNUMBER) throw Error("tg.fitness: no raw value for criterion '" + c.name + "'");
    raw.push_back(lua_tonumber(L, -1));
    lua_pop(L, 1);
  }
  const tuning::Fitness f = tuning::fitness(spec, raw);
  lua_createtable(L, 0, 4);
  lua_pushnumber(L, f.total);
  lua_setfield(L, -2, "f");
  lua_pushnumber(L, f.xi);
  lua_setfield(L, -2, "xi");
  lua_createtable(L, 0, static_cast<int>(spec.subtasks.size()));
  for (std::size_t i = 0; i < spec.subtasks.size(); ++i) {
    lua_pushnumber(L, f.subtask[i]);
    lua_setfield(L, -2, spec.subtasks[i].name.c_str());
  }
  lua_setfield(L, -2, "subtasks");
  lua_createtable(L, 0, static_cast<int>(spec.criteria.size()));
  for (std::size_t i = 0; i < spec.criteria.size(); ++i) {
    lua_pushnumber(L, f.mapped[i]);
    lua_setfield(L, -2, spec.criteria[i].name.c_str());
  }
  lua_setfield(L, -2, "mapped");
  return 1;
}

// tg.episode(function(params) ... return {f = ..., ...} end, [trace_function])
// The optional second function returns curves {{name, x, y}, ...} of one run (for plots).
int l_episode(lua_State* L) {
  luaL_checktype(L, 1, LUA_TFUNCTION);
  Runtime::Impl& impl = runtime_of(L).impl();
  if (impl.episode_ref != LUA_NOREF) luaL_unref(L, LUA_REGISTRYINDEX, impl.episode_ref);
  lua_pushvalue(L, 1);
  impl.episode_ref = luaL_ref(L, LUA_REGISTRYINDEX);
  if (!lua_isnoneornil(L, 2)) {
    luaL_checktype(L, 2, LUA_TFUNCTION);
    lua_pushvalue(L, 2);
    lua_setfield(L, LUA_REGISTRYINDEX, "twinguard.trace_episode");
  }
  return 0;
}

// tg.trace_episode(params) -> what the scene's trace function returns (nil without one)
int l_trace_episode(lua_State* L) {
  if (lua_getfield(L, LUA_REGISTRYINDEX, "twinguard.trace_episode") != LUA_TFUNCTION) {
    lua_pushnil(L);
    return 1;
  }
  // Defaults first, then the given values, as an episode sees them.
  push_param_values(L, runtime_of(L).params());
  if (lua_istable(L, 1)) {
    lua_pushnil(L);
    while (lua_next(L, 1)) {
      lua_pushvalue(L, -2);
      lua_insert(L, -2);
      lua_settable(L, -4);
    }
  }
  lua_call(L, 1, 1);
  return 1;
}

int l_interrupted(lua_State* L) {
  lua_pushboolean(L, runtime_of(L).stop_requested());
  return 1;
}

int l_tuning(lua_State* L) {
  lua_pushboolean(L, runtime_of(L).options().tuning);
  return 1;
}

// tg.campaign() -> true under twinguard campaign (the scene then draws random intrusions)
int l_campaign(lua_State* L) {
  lua_pushboolean(L, runtime_of(L).options().campaign);
  return 1;
}

void push_result(lua_State* L, const EpisodeResult& r) {
  lua_createtable(L, 0, static_cast<int>(r.values.size() + r.groups.size() + 2));
  for (const auto& [k, v] : r.values) {
    lua_pushnumber(L, v);
    lua_setfield(L, -2, k.c_str());
  }
  for (const auto& [k, g] : r.groups) {
    lua_createtable(L, 0, static_cast<int>(g.size()));
    for (const auto& [n, v] : g) {
      lua_pushnumber(L, v);
      lua_setfield(L, -2, n.c_str());
    }
    lua_setfield(L, -2, k.c_str());
  }
  lua_pushnumber(L, r.f);
  lua_setfield(L, -2, "f");
  if (!r.failure.empty()) {
    lua_pushstring(L, r.failure.c_str());
    lua_setfield(L, -2, "failure");
  }
  lua_pushnumber(L, r.wall_s);
  lua_setfield(L, -2, "wall_s");
  if (r.failure.empty()) {
    lua_createtable(L, static_cast<int>(r.params_read.size()), 0);
    for (std::size_t k = 0; k < r.params_read.size(); ++k) {
      lua_pushstring(L, r.params_read[k].c_str());
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "params_read");
  }
}

constexpr Option kEvaluateOptions[] = {
    {"threads", Opt::Integer, "worker threads, each with its own Lua state", 1, "", 1, 256},
    {"timeout", Opt::Number, "wall-clock seconds an episode may take (then it scores 0)", 60, "", 1e-3},
    {"seeds", Opt::Table, "one seed per individual: that episode runs as under --seed SEED", 0},
};

// tg.evaluate(individuals, {threads = 1, timeout = 60}) -> results, in order. Each individual
// is a table {parameter = value, ...}; a failed episode has f = 0 and a `failure` reason.
int l_evaluate(lua_State* L) {
  Runtime& rt = runtime_of(L);
  luaL_checktype(L, 1, LUA_TTABLE);
  const Options o(L, 2, "tg.evaluate", kEvaluateOptions);
  const int threads = o.integer("threads");
  const double timeout = o.number("timeout");
  if (rt.options().worker_model)  // this state runs the episodes of a batch
    throw Error("tg.evaluate: called inside an evaluated episode; batches do not nest (evaluate those episodes in the outer batch)");
  if (!rt.compiled_model()) throw Error("tg.evaluate: the scene has not compiled its model (tg.compile) yet");
  if (!rt.has_episode()) throw Error("tg.evaluate: the scene registered no episode (tg.episode)");
  std::vector<std::vector<std::pair<std::string, double>>> jobs;
  const int n = static_cast<int>(luaL_len(L, 1));
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, 1, i);
    if (!lua_istable(L, -1)) throw Error("tg.evaluate: individual " + std::to_string(i) + " must be a table of parameters");
    std::vector<std::pair<std::string, double>> p;
    lua_pushnil(L);
    while (lua_next(L, -2)) {
      if (lua_type(L, -2) != LUA_TSTRING || (lua_type(L, -1) != LUA_TNUMBER && lua_type(L, -1) != LUA_TBOOLEAN))
        throw Error("tg.evaluate: individual " + std::to_string(i) + ": entries must be name = number (or boolean)");
      p.emplace_back(lua_tostring(L, -2), lua_isboolean(L, -1) ? (lua_toboolean(L, -1) ? 1.0 : 0.0) : lua_tonumber(L, -1));
      lua_pop(L, 1);
    }
    std::sort(p.begin(), p.end());
    jobs.push_back(std::move(p));
    lua_pop(L, 1);
  }
  std::vector<std::optional<std::uint64_t>> seeds(jobs.size());
  if (o.has("seeds")) {
    lua_getfield(L, 2, "seeds");
    if (static_cast<std::size_t>(luaL_len(L, -1)) != jobs.size())
      throw Error("tg.evaluate: seeds must have one entry per individual (" + std::to_string(jobs.size()) + "), got " +
                  std::to_string(luaL_len(L, -1)));
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      lua_geti(L, -1, static_cast<lua_Integer>(i + 1));
      int ok = 0;
      const lua_Integer v = lua_tointegerx(L, -1, &ok);
      if (!ok || v < 0) throw Error("tg.evaluate: seeds[" + std::to_string(i + 1) + "] must be a whole number >= 0");
      seeds[i] = static_cast<std::uint64_t>(v);
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }
  std::vector<EpisodeJob> batch(jobs.size());
  for (std::size_t i = 0; i < jobs.size(); ++i) batch[i] = {std::move(jobs[i]), seeds[i], timeout};
  // A job not to run: Ctrl-C, or the run's time limit (not the episode's fault: not scored).
  const auto skip = [&rt](EpisodeResult& r) {
    if (rt.stop_requested()) {
      r = EpisodeResult::cut_short("interrupted");
      return true;
    }
    if (rt.impl().run_deadline > 0.0 && now_seconds() > rt.impl().run_deadline) {
      r = EpisodeResult::cut_short(rt.impl().run_deadline_why);
      return true;
    }
    return false;
  };
  std::vector<EpisodeResult> results(batch.size());
  if (RemoteEvaluator* remote = rt.options().remote) {
    remote->evaluate(batch, results, skip);
  } else {
    // Worker runtimes, made once per run and reused: each loads the scene against the shared Model.
    auto& workers = rt.impl().workers;
    while (static_cast<int>(workers.size()) < threads) workers.push_back(rt.make_worker());
    tuning::parallel_for(batch.size(), threads, [&](int worker, std::size_t i) {
      if (skip(results[i])) return;
      results[i] = workers[static_cast<std::size_t>(worker)]->run_episode(batch[i].params, batch[i].timeout_s, batch[i].seed);
    });
  }
  // The run's time limit also stops the episodes that were running when it passed (a worker's
  // deadline is the run's): they failed for the budget, not for their parameters, so they are
  // cut short like the ones never started (a failure of a batch that ended past the limit is
  // taken as one of those: evaluated again on --resume, it fails again if it was its own).
  if (rt.impl().run_deadline > 0.0 && now_seconds() > rt.impl().run_deadline) {
    for (EpisodeResult& r : results) {
      if (r.failure.empty()) continue;
      if (!r.was_cut_short()) r = EpisodeResult::cut_short(rt.impl().run_deadline_why);
      if (r.failure == rt.impl().run_deadline_why) rt.impl().budget_cut = true;
    }
  }
  // Where Ctrl-C ends the scene (run, repl), it ended the running episodes too (their workers'
  // hooks raised it): cut short, not failures of their parameters.
  if (rt.impl().stop_on_interrupt && interrupted())
    for (EpisodeResult& r : results)
      if (!r.was_cut_short() && r.failure.rfind("interrupted (", 0) == 0) r = EpisodeResult::cut_short("interrupted");
  lua_createtable(L, static_cast<int>(results.size()), 0);
  for (std::size_t i = 0; i < results.size(); ++i) {
    push_result(L, results[i]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// tg.workers(threads) -> {slots, ranks, threads, text}: what evaluates tg.evaluate's batches.
// Without MPI, `threads` threads of this process (ranks = 0); under mpirun, ranks worker ranks
// of `threads` each. slots = how many episodes run at once (what a batch should at least hold).
int l_workers(lua_State* L) {
  Runtime& rt = runtime_of(L);
  const lua_Integer threads = luaL_optinteger(L, 1, 1);
  if (threads < 1) throw Error("tg.workers: threads must be >= 1, got " + std::to_string(threads));
  const RemoteEvaluator* remote = rt.options().remote;
  const lua_Integer ranks = remote ? remote->ranks() : 0;
  lua_createtable(L, 0, 4);
  lua_pushinteger(L, ranks > 0 ? ranks * threads : threads);
  lua_setfield(L, -2, "slots");
  lua_pushinteger(L, ranks);
  lua_setfield(L, -2, "ranks");
  lua_pushinteger(L, threads);
  lua_setfield(L, -2, "threads");
  const std::string text = ranks > 0 ? std::to_string(ranks) + " MPI rank(s) x " + std::to_string(threads) + " thread(s)"
                                     : std::to_string(threads) + " thread(s)";
  lua_pushstring(L, text.c_str());
  lua_setfield(L, -2, "text");
  return 1;
}

}  // namespace

void open_tuning_bindings(lua_State* L) {
  const luaL_Reg fns[] = {{"step_response", guarded<l_step_response>}, {"rms", guarded<l_rms>},
                          {"fitness", guarded<l_fitness>},             {"episode", guarded<l_episode>},
                          {"tuning", guarded<l_tuning>},               {"evaluate", guarded<l_evaluate>},
                          {"campaign", guarded<l_campaign>},             {"workers", guarded<l_workers>},
                          {"trace_episode", guarded<l_trace_episode>}, {"interrupted", guarded<l_interrupted>},
                          {nullptr, nullptr}};
  luaL_setfuncs(L, fns, 0);
}

}  // namespace tg::script
