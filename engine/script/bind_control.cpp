// tg.controller: the constraint-based controller from Lua. Tasks and their parameters are
// created and changed by name; ctl:update(sim, obstacles) runs one cycle (distance queries,
// tasks, solver, limits) and commands the simulation's joints.
#include "control/controller.h"
#include "script/lua_support.h"
#include "tuning/episode.h"
#include "tuning/metrics.h"
#include "twin/twin.h"
#include "world/state.h"

namespace tg::script {
namespace {

constexpr const char* kController = "tg.Controller";

struct ControllerBox {
  std::shared_ptr<const world::Model> model;  // keeps the tree alive
  std::shared_ptr<twin::ControlChannel> channel;  // the controller with its distance stage
  control::Controller* ctl = nullptr;
  std::vector<geometry::Volume> obstacles;
};

ControllerBox& check_box(lua_State* L, int i) { return *static_cast<ControllerBox*>(luaL_checkudata(L, i, kController)); }

// A gain: a number for every axis, or a list of n values.
template <int N>
Eigen::Matrix<double, N, 1> get_gain(lua_State* L, int table, const char* key, const Eigen::Matrix<double, N, 1>& fallback,
                                     const std::string& fn) {
  const int t = lua_getfield(L, table, key);
  Eigen::Matrix<double, N, 1> v = fallback;
  if (t == LUA_TNUMBER) {
    v.setConstant(lua_tonumber(L, -1));
  } else if (t == LUA_TTABLE) {
    const std::string what = fn + " " + key;
    v = check_vector(L, -1, N, what.c_str());
  } else if (t != LUA_TNIL) {
    lua_pop(L, 1);
    throw Error(fn + ": " + key + " must be a number or a list of " + std::to_string(N) + " numbers");
  }
  lua_pop(L, 1);
  return v;
}

int link_arg(lua_State* L, const world::Model& m, int table, const char* key, const std::string& fn) {
  const std::string name = get_string(L, table, key, "", fn.c_str());
  if (name.empty()) throw Error(fn + ": needs " + key + " (a link name)");
  return m.link_index(name);
}

Pose pose_field(lua_State* L, int table, const char* key, const std::string& fn) {
  if (lua_getfield(L, table, key) != LUA_TTABLE) {
    lua_pop(L, 1);
    throw Error(fn + ": needs " + key + " (a pose {xyz =, rpy = | quat =})");
  }
  const Pose X = get_pose(L, lua_gettop(L), fn.c_str());
  lua_pop(L, 1);
  return X;
}

// reference = {kind = "fixed" | "step" | "waypoints" | "circle", ...}
control::MotionGenerator get_reference(lua_State* L, int table, const std::string& fn) {
  if (lua_getfield(L, table, "reference") != LUA_TTABLE) {
    lua_pop(L, 1);
    throw Error(fn + ": needs reference = {kind = \"fixed\" | \"step\" | \"waypoints\" | \"circle\", ...}");
  }
  const int r = lua_gettop(L);
  const std::string kind = get_string(L, r, "kind", "fixed", fn.c_str());
  control::MotionGenerator g;
  if (kind == "fixed") {
    g = control::FixedPose{get_pose(L, r, fn.c_str())};
  } else if (kind == "step") {
    control::StepInput s;
    s.before = pose_field(L, r, "before", fn);
    s.after = pose_field(L, r, "after", fn);
    s.t_step = get_number(L, r, "t", 0.0, fn.c_str());
    g = s;
  } else if (kind == "waypoints") {
    control::Waypoints w;
    if (lua_getfield(L, r, "poses") != LUA_TTABLE) throw Error(fn + ": waypoints need poses = {...}");
    const int n = static_cast<int>(luaL_len(L, -1));
    for (int i = 1; i <= n; ++i) {
      lua_geti(L, -1, i);
      w.poses.push_back(get_pose(L, lua_gettop(L), fn.c_str()));
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
    lua_getfield(L, r, "times");
    const VecX times = check_vector(L, -1, static_cast<int>(w.poses.size()), (fn + " times").c_str());
    lua_pop(L, 1);
    w.times.assign(times.data(), times.data() + times.size());
    g = w;
  } else if (kind == "circle") {
    const Pose start = pose_field(L, r, "start", fn);
    const Vec3 normal = get_vec3(L, r, "normal", Vec3::UnitX(), fn.c_str());
    if (normal.norm() < 1e-9) throw Error(fn + ": circle normal must be non-zero");
    control::Circle c = control::circle_from(start, normal, get_number(L, r, "radius", 0.1, fn.c_str()),
                                             get_number(L, r, "period", 10.0, fn.c_str()));
    c.phase = get_number(L, r, "phase", 0.0, fn.c_str());
    g = c;
  } else {
    throw Error(fn + ": reference kind '" + kind + "' is not one of fixed, step, waypoints, circle");
  }
  lua_pop(L, 1);
  return g;
}

// tg.controller(model, {eps, lambda_max, damping = "smallest"|"each", weight_outputs,
// position_margin, velocity_scale}) -> Controller
int l_controller(lua_State* L) {
  auto model = lua_check_model(L, 1);
  control::ControllerParams p;
  if (!lua_isnoneornil(L, 2)) {
    luaL_checktype(L, 2, LUA_TTABLE);
    const char* fn = "tg.controller";
    check_keys(L, 2, {"eps", "lambda_max", "damping", "weight_outputs", "position_margin", "velocity_scale"}, fn);
    const std::string damping = get_string(L, 2, "damping", "smallest", fn);
    if (damping == "each") p.solver.damping = control::SolverParams::Damping::Each;
    else if (damping != "smallest")
      throw Error(std::string(fn) + ": damping must be \"smallest\" (Eq. 7: one delta from the smallest singular value) "
                  "or \"each\" (every singular value below eps damped on its own), not \"" + damping + "\"");
    p.solver.eps = get_number(L, 2, "eps", p.solver.eps, fn);
    p.solver.lambda_max = get_number(L, 2, "lambda_max", p.solver.lambda_max, fn);
    p.solver.weight_outputs = get_bool(L, 2, "weight_outputs", p.solver.weight_outputs, fn);
    p.limits.position_margin = get_number(L, 2, "position_margin", p.limits.position_margin, fn);
    p.limits.velocity_scale = get_number(L, 2, "velocity_scale", p.limits.velocity_scale, fn);
  }
  control::validate(p);
  void* mem = lua_newuserdatauv(L, sizeof(ControllerBox), 0);
  ControllerBox* box = new (mem) ControllerBox();
  luaL_setmetatable(L, kController);
  box->model = model;
  box->channel = std::make_shared<twin::ControlChannel>(model, p);
  box->ctl = &box->channel->controller();
  return 1;
}

// ctl:pose_task{name, link, reference, kp, ybar, w}
int ctl_pose_task(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  control::PoseTaskSpec s;
  s.name = get_string(L, 2, "name", "", "ctl:pose_task");
  const std::string fn = "ctl:pose_task('" + s.name + "')";
  s.link = link_arg(L, *b.model, 2, "link", fn);
  s.reference = get_reference(L, 2, fn);
  s.kp = get_gain<6>(L, 2, "kp", s.kp, fn);
  s.ybar = get_gain<6>(L, 2, "ybar", s.ybar, fn);
  s.w = get_gain<6>(L, 2, "w", s.w, fn);
  lua_pushinteger(L, b.ctl->add_pose_task(s) + 1);
  return 1;
}

// ctl:keep_parallel{name, link, other, kp, ybar, w}
int ctl_keep_parallel(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  control::KeepParallelSpec s;
  s.name = get_string(L, 2, "name", "", "ctl:keep_parallel");
  const std::string fn = "ctl:keep_parallel('" + s.name + "')";
  s.link = link_arg(L, *b.model, 2, "link", fn);
  s.other = link_arg(L, *b.model, 2, "other", fn);
  s.kp = get_gain<6>(L, 2, "kp", s.kp, fn);
  s.ybar = get_gain<6>(L, 2, "ybar", s.ybar, fn);
  s.w = get_gain<6>(L, 2, "w", s.w, fn);
  lua_pushinteger(L, b.ctl->add_keep_parallel(s) + 1);
  return 1;
}

// ctl:avoidance{name, robot = "left" | links = {...}, kp, ybar, d0, alpha}
int ctl_avoidance(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  control::AvoidSpec s;
  s.name = get_string(L, 2, "name", "", "ctl:avoidance");
  const std::string fn = "ctl:avoidance('" + s.name + "')";
  const world::Model& m = *b.model;
  if (lua_getfield(L, 2, "links") == LUA_TTABLE) {
    const int n = static_cast<int>(luaL_len(L, -1));
    for (int i = 1; i <= n; ++i) {
      lua_geti(L, -1, i);
      if (!lua_isstring(L, -1)) throw Error(fn + ": links must be link names");
      s.links.push_back(m.link_index(lua_tostring(L, -1)));
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
  const std::string robot = get_string(L, 2, "robot", "", fn.c_str());
  if (!robot.empty()) {
    const int r = m.find_robot(robot);
    if (r < 0) throw Error(fn + ": unknown robot '" + robot + "'");
    for (int link : world::moving_links(m, r))
      if (std::find(s.links.begin(), s.links.end(), link) == s.links.end()) s.links.push_back(link);
  }
  if (s.links.empty()) throw Error(fn + ": needs robot = NAME or links = {...}");
  s.kp = get_gain<3>(L, 2, "kp", s.kp, fn);
  s.ybar = get_gain<3>(L, 2, "ybar", s.ybar, fn);
  s.d0 = get_number(L, 2, "d0", s.d0, fn.c_str());
  s.alpha = get_number(L, 2, "alpha", s.alpha, fn.c_str());
  lua_pushinteger(L, b.ctl->add_avoidance(s) + 1);
  return 1;
}

// ctl:set(task, parameter, value)
int ctl_set(lua_State* L) {
  check_box(L, 1).ctl->set_parameter(luaL_checkstring(L, 2), luaL_checkstring(L, 3), luaL_checknumber(L, 4));
  return 0;
}

std::vector<geometry::Volume> volume_list(lua_State* L, int index, const char* what) {
  std::vector<geometry::Volume> out;
  luaL_checktype(L, index, LUA_TTABLE);
  const int n = static_cast<int>(luaL_len(L, index));
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, index, i);
    out.push_back(lua_check_volume(L, -1, what));
    lua_pop(L, 1);
  }
  return out;
}

// ctl:update(sim, [obstacles], [{refresh = true, delay = 0}]) -> u: one cycle (the distance and
// control stages of the step, by hand); also commands the simulation.
int ctl_update(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  world::State& s = lua_check_state(L, 2);
  if (s.model_ptr() != b.model) throw Error("ctl:update: the simulation belongs to another model");
  b.obstacles.clear();
  if (!lua_isnoneornil(L, 3)) b.obstacles = volume_list(L, 3, "ctl:update obstacle");
  // refresh = false reuses the last cycle's distance information (a sensor-rate hold).
  bool refresh = true;
  int delay = 0;
  if (!lua_isnoneornil(L, 4)) {
    luaL_checktype(L, 4, LUA_TTABLE);
    check_keys(L, 4, {"refresh", "delay"}, "ctl:update");
    refresh = get_bool(L, 4, "refresh", true, "ctl:update");
    delay = static_cast<int>(get_number(L, 4, "delay", 0, "ctl:update"));
    if (delay < 0 || delay > 10000) throw Error("ctl:update: delay must be between 0 and 10000 cycles");
  }
  if (refresh) {
    ScopedStage stage(s.timings(), Stage::Distance);
    b.channel->measure(s, b.obstacles);
  }
  const VecX& u = b.channel->control(s, delay);
  push_vector(L, u.data(), static_cast<int>(u.size()));
  return 1;
}

// ctl:run(sim, duration, {obstacles = {...}, record = {link names}, every = 1}) -> recording:
// the twin's step for `duration` with this controller attached to the simulation and the given
// obstacles known (fixed for the run); what tuning episodes use. Returns {t = {...}, links = {name
// = {x, y, z}}, tasks = {name = {error, weight, distance, min_distance, max_error, activations}},
// steps}; activations counts the task switching on (recurrence), as every metric does.
int ctl_run(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  const std::shared_ptr<twin::Twin> keep = lua_check_twin_ptr(L, 2);
  twin::Twin& tw = *keep;
  if (tw.model_ptr() != b.model) throw Error("ctl:run: the simulation belongs to another model");
  const double duration = luaL_checknumber(L, 3);
  if (!(std::isfinite(duration) && duration >= 0.0)) throw Error("ctl:run: duration must be >= 0");
  const char* fn = "ctl:run";
  std::vector<int> links;
  std::vector<std::string> link_names;
  long every = 1;
  b.obstacles.clear();
  if (!lua_isnoneornil(L, 4)) {
    luaL_checktype(L, 4, LUA_TTABLE);
    check_keys(L, 4, {"obstacles", "record", "every"}, fn);
    if (lua_getfield(L, 4, "obstacles") == LUA_TTABLE) b.obstacles = volume_list(L, lua_gettop(L), "ctl:run obstacle");
    lua_pop(L, 1);
    if (lua_getfield(L, 4, "record") == LUA_TTABLE) {
      const int n = static_cast<int>(luaL_len(L, -1));
      for (int i = 1; i <= n; ++i) {
        lua_geti(L, -1, i);
        const std::string name = luaL_checkstring(L, -1);
        links.push_back(tw.model().link_index(name));
        link_names.push_back(name);
        lua_pop(L, 1);
      }
    }
    lua_pop(L, 1);
    every = static_cast<long>(get_number(L, 4, "every", 1, fn));
    if (every < 1) throw Error("ctl:run: every must be >= 1");
  }
  const int ntask = b.ctl->task_count();
  const long long steps = std::llround(duration / tw.model().settings.dt());
  auto rec = std::make_shared<tuning::TaskRecorder>(b.channel, links, every);
  // The controller drives the simulation for this run only.
  twin::ControlSetup setup;
  setup.source = twin::ControlSetup::Source::Known;
  tw.attach_controller(b.channel, setup);
  tw.set_obstacles(b.obstacles);
  tw.attach_recorder(rec);
  try {
    tuning::run_episode(tw, duration, nullptr, [L] { check_deadline(L); });
  } catch (...) {
    tw.detach_recorder(rec.get());
    tw.attach_controller(nullptr, {});
    throw;
  }
  tw.detach_recorder(rec.get());
  tw.attach_controller(nullptr, {});
  auto push = [L](const std::vector<double>& v) { push_vector(L, v.data(), static_cast<int>(v.size())); };
  lua_createtable(L, 0, 4);
  push(rec->t());
  lua_setfield(L, -2, "t");
  lua_createtable(L, 0, static_cast<int>(links.size()));
  for (std::size_t l = 0; l < links.size(); ++l) {
    lua_createtable(L, 0, 3);
    const char* axes[] = {"x", "y", "z"};
    for (int d = 0; d < 3; ++d) {
      push(rec->position(l, d));
      lua_setfield(L, -2, axes[d]);
    }
    lua_setfield(L, -2, link_names[l].c_str());
  }
  lua_setfield(L, -2, "links");
  lua_createtable(L, 0, ntask);
  for (int i = 0; i < ntask; ++i) {
    lua_createtable(L, 0, 6);
    push(rec->error(i));
    lua_setfield(L, -2, "error");
    push(rec->weight(i));
    lua_setfield(L, -2, "weight");
    push(rec->distance(i));
    lua_setfield(L, -2, "distance");
    lua_pushnumber(L, rec->min_distance(i));
    lua_setfield(L, -2, "min_distance");
    lua_pushnumber(L, rec->max_error(i));
    lua_setfield(L, -2, "max_error");
    lua_pushinteger(L, rec->activations(i).count());
    lua_setfield(L, -2, "activations");
    lua_setfield(L, -2, b.ctl->task_name(i).c_str());
  }
  lua_setfield(L, -2, "tasks");
  lua_pushinteger(L, steps);
  lua_setfield(L, -2, "steps");
  return 1;
}

// ctl:report(task) -> {y, error, weight, distance, active}
int ctl_report(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  const std::string name = luaL_checkstring(L, 2);
  const int t = b.ctl->find_task(name);
  if (t < 0) throw Error("ctl:report: unknown task '" + name + "'");
  const control::TaskReport& r = b.ctl->report(t);
  lua_createtable(L, 0, 5);
  push_vector(L, r.y.data(), 6);
  lua_setfield(L, -2, "y");
  push_vector(L, r.error.data(), 6);
  lua_setfield(L, -2, "error");
  lua_pushnumber(L, r.weight);
  lua_setfield(L, -2, "weight");
  lua_pushnumber(L, r.distance);
  lua_setfield(L, -2, "distance");
  lua_pushinteger(L, r.active);
  lua_setfield(L, -2, "active");
  return 1;
}

// ctl:solver() -> {rows, rank, sigma_min, sigma_max, damping}
int ctl_solver(lua_State* L) {
  const control::SolverReport& r = check_box(L, 1).ctl->solver_report();
  lua_createtable(L, 0, 5);
  lua_pushinteger(L, r.rows);
  lua_setfield(L, -2, "rows");
  lua_pushinteger(L, r.rank);
  lua_setfield(L, -2, "rank");
  lua_pushnumber(L, r.sigma_min);
  lua_setfield(L, -2, "sigma_min");
  lua_pushnumber(L, r.sigma_max);
  lua_setfield(L, -2, "sigma_max");
  lua_pushnumber(L, r.damping);
  lua_setfield(L, -2, "damping");
  lua_pushinteger(L, r.blocks);
  lua_setfield(L, -2, "blocks");
  return 1;
}

// sim:attach_controller(ctl, {obstacles = perc | "known", delay = 0}): the simulation's step runs
// the controller's distance and control stages every cycle, on the perception's volumes or on the
// known obstacles of sim:set_obstacles; sim:attach_controller(nil) detaches it.
int sim_attach_controller(lua_State* L) {
  twin::Twin& t = lua_check_twin(L, 1);
  if (lua_isnoneornil(L, 2)) {
    t.attach_controller(nullptr, {});
    return 0;
  }
  ControllerBox& b = check_box(L, 2);
  opt_table(L, 3);
  const char* fn = "sim:attach_controller";
  check_keys(L, 3, {"obstacles", "delay"}, fn);
  twin::ControlSetup setup;
  setup.source = twin::ControlSetup::Source::Known;
  lua_getfield(L, 3, "obstacles");
  if (lua_isuserdata(L, -1)) {
    setup.source = twin::ControlSetup::Source::Perceived;
    setup.perception = lua_check_perception(L, lua_gettop(L));
  } else if (!lua_isnil(L, -1) && !(lua_type(L, -1) == LUA_TSTRING && std::string(lua_tostring(L, -1)) == "known")) {
    throw Error(std::string(fn) + ": obstacles must be a tg.perception of this simulation or \"known\" (sim:set_obstacles)");
  }
  lua_pop(L, 1);
  const double delay = get_number(L, 3, "delay", 0, fn);
  if (!(delay >= 0 && delay <= 10000 && delay == std::floor(delay)))
    throw Error(std::string(fn) + ": delay must be a whole number of cycles between 0 and 10000");
  setup.delay = static_cast<int>(delay);
  t.attach_controller(b.channel, setup);
  return 0;
}

// sim:set_obstacles({volumes}): the known obstacles of an attached controller from now on
int sim_set_obstacles(lua_State* L) {
  twin::Twin& t = lua_check_twin(L, 1);
  const std::vector<geometry::Volume> v = volume_list(L, 2, "sim:set_obstacles obstacle");
  t.set_obstacles(v);
  return 0;
}

constexpr const char* kMetrics = "tg.Metrics";

struct MetricsBox {
  std::shared_ptr<tuning::AvoidanceMetrics> rec;
  std::weak_ptr<twin::Twin> twin;
};

MetricsBox& check_metrics(lua_State* L, int i) { return *static_cast<MetricsBox*>(luaL_checkudata(L, i, kMetrics)); }

// tg.metrics(sim, ctl, {track = task, follow = task, avoid = {tasks}, link = name, warmup = 0,
// human_every = 0, trace_every = 10, calm_radius = 1, window = 20, attach = true}) -> Metrics:
// the episode metrics of engine/tuning, sampled in every step's record stage (attach = false:
// only when m:sample(sim) is called, after a scene's own ctl:update).
int l_metrics(lua_State* L) {
  const auto t = lua_check_twin_ptr(L, 1);
  ControllerBox& b = check_box(L, 2);
  luaL_checktype(L, 3, LUA_TTABLE);
  const char* fn = "tg.metrics";
  check_keys(L, 3, {"track", "follow", "avoid", "link", "warmup", "human_every", "trace_every", "calm_radius", "window", "attach"}, fn);
  tuning::AvoidanceMetricsSpec spec;
  spec.track_task = get_string(L, 3, "track", "", fn);
  spec.follow_task = get_string(L, 3, "follow", "", fn);
  if (lua_getfield(L, 3, "avoid") == LUA_TTABLE) {
    for (int i = 1; i <= static_cast<int>(luaL_len(L, -1)); ++i) {
      lua_geti(L, -1, i);
      spec.avoid_tasks.emplace_back(luaL_checkstring(L, -1));
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
  spec.link = get_string(L, 3, "link", "", fn);
  spec.warmup_s = get_number(L, 3, "warmup", 0.0, fn);
  spec.human_every = static_cast<int>(get_number(L, 3, "human_every", 0, fn));
  spec.trace_every = static_cast<int>(get_number(L, 3, "trace_every", 10, fn));
  spec.calm_radius = get_number(L, 3, "calm_radius", 1.0, fn);
  spec.window_steps = static_cast<int>(get_number(L, 3, "window", 20, fn));
  const bool attach = get_bool(L, 3, "attach", true, fn);
  auto rec = std::make_shared<tuning::AvoidanceMetrics>(t->model_ptr(), b.channel, spec);
  if (attach) t->attach_recorder(rec);
  void* mem = lua_newuserdatauv(L, sizeof(MetricsBox), 0);
  auto* box = new (mem) MetricsBox();
  luaL_setmetatable(L, kMetrics);
  box->rec = std::move(rec);
  box->twin = t;
  return 1;
}

// m:sample(sim): one sample now (a scene that runs its own control cycle calls it after that)
int metrics_sample(lua_State* L) {
  check_metrics(L, 1).rec->sample(lua_check_twin(L, 2));
  return 0;
}

// m:figures(run) -> {name = value}: the figures over everything sampled; run = what sim:run
// returned (its wall and simulated time give the real-time factor)
int metrics_figures(lua_State* L) {
  MetricsBox& m = check_metrics(L, 1);
  double wall = 0, sim = 0;
  if (!lua_isnoneornil(L, 2)) {
    luaL_checktype(L, 2, LUA_TTABLE);
    wall = get_number(L, 2, "wall_s", 0, "m:figures");
    sim = get_number(L, 2, "sim_s", 0, "m:figures");
  }
  const auto figs = m.rec->figures(wall, sim);
  lua_createtable(L, 0, static_cast<int>(figs.size()));
  for (const auto& f : figs) {
    if (f.kind == tuning::Figure::Kind::Text) lua_pushstring(L, f.text.c_str());
    else if (f.kind == tuning::Figure::Kind::Flag) lua_pushboolean(L, f.number != 0.0);
    else if (f.name == "recurrence") lua_pushinteger(L, static_cast<lua_Integer>(f.number));
    else lua_pushnumber(L, f.number);
    lua_setfield(L, -2, f.name.c_str());
  }
  return 1;
}

void push_trace(lua_State* L, const tuning::EpisodeTrace& tr) {
  lua_createtable(L, 0, static_cast<int>(tr.names.size()));
  for (std::size_t i = 0; i < tr.names.size(); ++i) {
    push_vector(L, tr.columns[i].data(), static_cast<int>(tr.columns[i].size()));
    lua_setfield(L, -2, tr.names[i].c_str());
  }
}

// m:trace() -> {t = {...}, ref_x, ref_y, ref_z, act_x, act_y, act_z, track_error, follow_error,
// true_distance, perceived_distance, acceleration (of the flange, m/s^2), weight_<task>...,
// avoiding, obstacles}: a row every
// trace_every steps (NaN where undefined)
int metrics_trace(lua_State* L) {
  push_trace(L, check_metrics(L, 1).rec->trace());
  return 1;
}

// m:stage_trace() -> {t, sense, perceive, volumes (ms per frame set), distance, control, record,
// script, act, view (ms per step, mean over the frame set's interval)}: a row per frame set
int metrics_stage_trace(lua_State* L) {
  push_trace(L, check_metrics(L, 1).rec->stage_trace());
  return 1;
}

// m:log{{trace_name, column [, column, column]}, ...}: the trace rows into the run's trace.csv,
// in this order; three columns become trace_name_x, _y, _z (as sim:log writes a vector)
int metrics_log(lua_State* L) {
  const tuning::EpisodeTrace& tr = check_metrics(L, 1).rec->trace();
  luaL_checktype(L, 2, LUA_TTABLE);
  struct Entry {
    std::vector<std::string> names;
    std::vector<const std::vector<double>*> columns;
  };
  std::vector<Entry> entries;
  for (int i = 1; i <= static_cast<int>(luaL_len(L, 2)); ++i) {
    lua_geti(L, 2, i);
    luaL_checktype(L, -1, LUA_TTABLE);
    const int n = static_cast<int>(luaL_len(L, -1));
    if (n != 2 && n != 4) throw Error("m:log: entry " + std::to_string(i) + " must be {trace_name, column} or {trace_name, x, y, z}");
    Entry e;
    lua_geti(L, -1, 1);
    const std::string name = luaL_checkstring(L, -1);
    lua_pop(L, 1);
    static const char* xyz[] = {"_x", "_y", "_z"};
    for (int k = 2; k <= n; ++k) {
      lua_geti(L, -1, k);
      const std::string col = luaL_checkstring(L, -1);
      lua_pop(L, 1);
      const auto* c = tr.find(col);
      if (!c) {
        std::string known;
        for (const auto& nm : tr.names) known += (known.empty() ? "" : ", ") + nm;
        throw Error("m:log: no trace column '" + col + "'; the columns are: " + known);
      }
      e.names.push_back(n == 4 ? name + xyz[k - 2] : name);
      e.columns.push_back(c);
    }
    entries.push_back(std::move(e));
    lua_pop(L, 1);
  }
  const auto* t = tr.find("t");
  Trace& trace = runtime_of(L).trace_mut();
  for (std::size_t r = 0; t && r < t->size(); ++r)
    for (const auto& e : entries)
      for (std::size_t k = 0; k < e.names.size(); ++k) trace.log((*t)[r], e.names[k], (*e.columns[k])[r]);
  return 0;
}

// m:detach(): no more samples from the simulation's steps
int metrics_detach(lua_State* L) {
  MetricsBox& m = check_metrics(L, 1);
  if (auto t = m.twin.lock()) t->detach_recorder(m.rec.get());
  return 0;
}

int metrics_gc(lua_State* L) {
  static_cast<MetricsBox*>(lua_touserdata(L, 1))->~MetricsBox();
  return 0;
}

int ctl_gc(lua_State* L) {
  static_cast<ControllerBox*>(lua_touserdata(L, 1))->~ControllerBox();
  return 0;
}

}  // namespace

void open_control_bindings(lua_State* L) {
  lua_pushcfunction(L, guarded<l_controller>);
  lua_setfield(L, -2, "controller");
  lua_pushcfunction(L, guarded<l_metrics>);
  lua_setfield(L, -2, "metrics");
  const luaL_Reg methods[] = {{"pose_task", guarded<ctl_pose_task>}, {"keep_parallel", guarded<ctl_keep_parallel>},
                              {"avoidance", guarded<ctl_avoidance>}, {"set", guarded<ctl_set>},
                              {"update", guarded<ctl_update>},       {"report", guarded<ctl_report>},
                              {"solver", guarded<ctl_solver>},       {"run", guarded<ctl_run>},
                              {nullptr, nullptr}};
  define_type(L, kController, methods, ctl_gc);
  const luaL_Reg metrics[] = {{"sample", guarded<metrics_sample>},   {"figures", guarded<metrics_figures>},
                              {"trace", guarded<metrics_trace>},     {"stage_trace", guarded<metrics_stage_trace>},
                              {"detach", guarded<metrics_detach>},   {"log", guarded<metrics_log>},
                              {nullptr, nullptr}};
  define_type(L, kMetrics, metrics, metrics_gc);
}

void open_control_sim_bindings(lua_State* L) {
  const luaL_Reg sim[] = {{"attach_controller", guarded<sim_attach_controller>},
                          {"set_obstacles", guarded<sim_set_obstacles>},
                          {nullptr, nullptr}};
  add_methods(L, "tg.Sim", sim);
}

}  // namespace tg::script
