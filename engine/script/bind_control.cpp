// tg.controller: the constraint-based controller from Lua. Tasks and their parameters are
// created and changed by name; ctl:update(sim, obstacles) runs one cycle (distance queries,
// tasks, solver, limits) and commands the simulation's joints.
#include <optional>

#include "control/controller.h"
#include "control/ssm.h"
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

// The name of a task table, read before its options (the function's name in messages carries it).
std::string task_name(lua_State* L, int table) {
  if (lua_getfield(L, table, "name") == LUA_TSTRING) {
    std::string name = lua_tostring(L, -1);
    lua_pop(L, 1);
    return name;
  }
  lua_pop(L, 1);
  return "";
}

int link_arg(const Options& o, const world::Model& m, const char* key) {
  const std::string name = o.string(key);
  if (name.empty()) throw Error(std::string(o.fn()) + ": needs " + key + " (a link name)");
  return m.link_index(name);
}

// The reference of a pose task: a kind and the keys of that kind.
constexpr Option kReferenceKind[] = {
    {"kind", Opt::String, "fixed, step, waypoints or circle", 0, "fixed"},
};
constexpr Option kStepReference[] = {
    {"before", Opt::Pose, "the pose before t (required)"},
    {"after", Opt::Pose, "the pose from t on (required)"},
    {"t", Opt::Number, "time of the step (s)"},
};
constexpr Option kWaypointsReference[] = {
    {"poses", Opt::Table, "the poses, in order (required)"},
    {"times", Opt::Numbers, "the time of each pose (s), as many as poses"},
};
constexpr Option kCircleReference[] = {
    {"start", Opt::Pose, "the pose the circle starts at (required)"},
    {"normal", Opt::Vec3, "normal of the circle's plane (default {1, 0, 0})"},
    {"radius", Opt::Number, "m", 0.1},
    {"period", Opt::Number, "s per turn", 10.0},
    {"phase", Opt::Number, "rad at t = 0"},
};

// reference = {kind = "fixed" | "step" | "waypoints" | "circle", ...}
control::MotionGenerator get_reference(const Options& task) {
  const std::string fn = std::string(task.fn()) + " reference";
  if (task.push("reference") != LUA_TTABLE) {
    lua_pop(task.state(), 1);
    throw Error(std::string(task.fn()) + ": needs reference = {kind = \"fixed\" | \"step\" | \"waypoints\" | \"circle\", ...}");
  }
  lua_State* L = task.state();
  const int r = lua_gettop(L);
  const std::string kind = get_string(L, r, "kind", kReferenceKind[0].text, fn.c_str());  // picks the keys below
  control::MotionGenerator g;
  if (kind == "fixed") {
    g = control::FixedPose{Options(L, r, fn, {kReferenceKind, kPoseOptions}).pose()};
  } else if (kind == "step") {
    const Options o(L, r, fn, {kReferenceKind, kStepReference});
    control::StepInput s;
    s.before = o.pose("before");
    s.after = o.pose("after");
    s.t_step = o.number("t");
    g = s;
  } else if (kind == "waypoints") {
    const Options o(L, r, fn, {kReferenceKind, kWaypointsReference});
    control::Waypoints w;
    if (o.push("poses") != LUA_TTABLE) throw Error(std::string(task.fn()) + ": waypoints need poses = {...}");
    const int n = static_cast<int>(luaL_len(L, -1));
    for (int i = 1; i <= n; ++i) {
      lua_geti(L, -1, i);
      w.poses.push_back(Options(L, -1, fn + " poses[" + std::to_string(i) + "]", kPoseOptions).pose());
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
    if (!o.has("times")) throw Error(fn + ": waypoints need times = {...}, one per pose");
    w.times = o.numbers("times");
    if (w.times.size() != w.poses.size())
      throw Error(fn + " times: expected " + std::to_string(w.poses.size()) + " numbers, got " + std::to_string(w.times.size()));
    g = w;
  } else if (kind == "circle") {
    const Options o(L, r, fn, {kReferenceKind, kCircleReference});
    const Pose start = o.pose("start");
    const Vec3 normal = o.vec3("normal", Vec3::UnitX());
    if (normal.norm() < 1e-9) throw Error(fn + ": circle normal must be non-zero");
    control::Circle c = control::circle_from(start, normal, o.number("radius"), o.number("period"));
    c.phase = o.number("phase");
    g = c;
  } else {
    throw Error(std::string(task.fn()) + ": reference kind '" + kind + "' is not one of fixed, step, waypoints, circle");
  }
  lua_pop(L, 1);
  return g;
}

constexpr Option kControllerOptions[] = {
    {"eps", Opt::Number, "singular value below which damping starts (Eq. 7)"},
    {"lambda_max", Opt::Number, "damping as the singular value reaches zero (Eq. 7)"},
    {"damping", Opt::String, "smallest (the paper's) or each", 0, "smallest"},
    {"weight_outputs", Opt::Bool, "weighted least squares W (J u - y) (false: W J u = y as printed)"},
    {"position_margin", Opt::Number, "rad kept from the joint limits"},
    {"velocity_scale", Opt::Number, "fraction of the joint speed limits"},
    {"avoidance", Opt::String, "field (the paper's potential field) or damper (velocity dampers in a QP)", 0, "field"},
    {"acceleration", Opt::Number, "damper: joint acceleration bound (rad/s^2; 0: none; default 20)"},
    {"rho", Opt::Number, "damper: weight of the dampers' shared slack (default 1e6)"},
};

// Keys of the pose and keep-parallel tasks (gains: a number for every axis or a list of 6).
constexpr Option kPoseTaskOptions[] = {
    {"name", Opt::String, "the task's name (ctl:set, ctl:report)"},
    {"link", Opt::String, "the controlled link (required)"},
    {"reference", Opt::Table, "the motion {kind = fixed | step | waypoints | circle, ...} (required)"},
    {"kp", Opt::Gain, "proportional gain per axis (Eq. 1)"},
    {"ybar", Opt::Gain, "saturation of the output per axis"},
    {"w", Opt::Gain, "task weight per axis"},
};
constexpr Option kKeepParallelOptions[] = {
    {"name", Opt::String, "the task's name"},
    {"link", Opt::String, "the controlled link (required)"},
    {"other", Opt::String, "the link it keeps parallel to (required)"},
    {"kp", Opt::Gain, "proportional gain per axis"},
    {"ybar", Opt::Gain, "saturation of the output per axis"},
    {"w", Opt::Gain, "task weight per axis"},
};
constexpr Option kAvoidanceOptions[] = {
    {"name", Opt::String, "the task's name"},
    {"robot", Opt::String, "every moving link of this robot"},
    {"links", Opt::Strings, "these links (with or instead of robot)"},
    {"kp", Opt::Gain, "gain per axis (Eq. 2-4)"},
    {"ybar", Opt::Gain, "saturation per axis"},
    {"d0", Opt::Number, "activation distance (m)"},
    {"alpha", Opt::Number, "steepness of S(d) (Eq. 3)"},
    {"ds", Opt::Number, "damper: the distance kept (m, below d0; default 0.05)"},
    {"xi", Opt::Number, "damper: approach speed allowed at d0 (m/s; default 0.5)"},
};

// tg.controller(model, {eps, lambda_max, damping = "smallest"|"each", weight_outputs,
// position_margin, velocity_scale}) -> Controller
int l_controller(lua_State* L) {
  auto model = lua_check_model(L, 1);
  const Options o(L, 2, "tg.controller", kControllerOptions);
  control::ControllerParams p;
  p.solver.damping = o.parse("damping", control::parse_damping);
  p.solver.eps = o.number("eps", p.solver.eps);
  p.solver.lambda_max = o.number("lambda_max", p.solver.lambda_max);
  p.solver.weight_outputs = o.boolean("weight_outputs", p.solver.weight_outputs);
  p.limits.position_margin = o.number("position_margin", p.limits.position_margin);
  p.limits.velocity_scale = o.number("velocity_scale", p.limits.velocity_scale);
  p.avoidance = o.parse("avoidance", control::parse_avoidance_method);
  p.damper.acceleration = o.number("acceleration", p.damper.acceleration);
  p.damper.rho = o.number("rho", p.damper.rho);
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
  s.name = task_name(L, 2);
  const Options o(L, 2, "ctl:pose_task('" + s.name + "')", kPoseTaskOptions);
  s.link = link_arg(o, *b.model, "link");
  s.reference = get_reference(o);
  s.kp = o.gain<6>("kp", s.kp);
  s.ybar = o.gain<6>("ybar", s.ybar);
  s.w = o.gain<6>("w", s.w);
  lua_pushinteger(L, b.ctl->add_pose_task(s) + 1);
  return 1;
}

// ctl:keep_parallel{name, link, other, kp, ybar, w}
int ctl_keep_parallel(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  control::KeepParallelSpec s;
  s.name = task_name(L, 2);
  const Options o(L, 2, "ctl:keep_parallel('" + s.name + "')", kKeepParallelOptions);
  s.link = link_arg(o, *b.model, "link");
  s.other = link_arg(o, *b.model, "other");
  s.kp = o.gain<6>("kp", s.kp);
  s.ybar = o.gain<6>("ybar", s.ybar);
  s.w = o.gain<6>("w", s.w);
  lua_pushinteger(L, b.ctl->add_keep_parallel(s) + 1);
  return 1;
}

// ctl:avoidance{name, robot = "left" | links = {...}, kp, ybar, d0, alpha, ds, xi}
int ctl_avoidance(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  control::AvoidSpec s;
  s.name = task_name(L, 2);
  const std::string fn = "ctl:avoidance('" + s.name + "')";
  const Options o(L, 2, fn, kAvoidanceOptions);
  const world::Model& m = *b.model;
  for (const std::string& link : o.strings("links")) s.links.push_back(m.link_index(link));
  const std::string robot = o.string("robot");
  if (!robot.empty()) {
    const int r = m.find_robot(robot);
    if (r < 0) throw Error(fn + ": unknown robot '" + robot + "'");
    for (int link : world::moving_links(m, r))
      if (std::find(s.links.begin(), s.links.end(), link) == s.links.end()) s.links.push_back(link);
  }
  if (s.links.empty()) throw Error(fn + ": needs robot = NAME or links = {...}");
  s.kp = o.gain<3>("kp", s.kp);
  s.ybar = o.gain<3>("ybar", s.ybar);
  s.d0 = o.number("d0", s.d0);
  s.alpha = o.number("alpha", s.alpha);
  s.ds = o.number("ds", s.ds);
  s.xi = o.number("xi", s.xi);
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

constexpr Option kUpdateOptions[] = {
    {"refresh", Opt::Bool, "new distances this cycle (false: the last cycle's, a sensor-rate hold)", 1},
    {"delay", Opt::Integer, "cycles of sensor latency"},
};

// ctl:update(sim, [obstacles], [{refresh = true, delay = 0}]) -> u: one cycle (the distance and
// control stages of the step, by hand); also commands the simulation.
int ctl_update(lua_State* L) {
  ControllerBox& b = check_box(L, 1);
  world::State& s = lua_check_state(L, 2);
  if (s.model_ptr() != b.model) throw Error("ctl:update: the simulation belongs to another model");
  b.obstacles.clear();
  if (!lua_isnoneornil(L, 3)) b.obstacles = volume_list(L, 3, "ctl:update obstacle");
  const Options o(L, 4, "ctl:update", kUpdateOptions);
  twin::ControlSetup setup;  // the delay rule of an attached controller
  setup.delay = o.integer("delay");
  twin::validate(setup);
  if (o.boolean("refresh")) b.channel->measure(s, b.obstacles);
  const VecX& u = b.channel->control(s, setup.delay);
  push_vector(L, u.data(), static_cast<int>(u.size()));
  return 1;
}

constexpr Option kRunOptions[] = {
    {"obstacles", Opt::Table, "known obstacle volumes, fixed for the run"},
    {"record", Opt::Strings, "links whose positions are recorded"},
    {"every", Opt::Integer, "steps between recorded rows", 1, "", 1},
};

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
  const Options o(L, 4, fn, kRunOptions);
  if (o.push("obstacles") == LUA_TTABLE) b.obstacles = volume_list(L, lua_gettop(L), "ctl:run obstacle");
  lua_pop(L, 1);
  link_names = o.strings("record");
  for (const std::string& name : link_names) links.push_back(tw.model().link_index(name));
  every = static_cast<long>(o.integer("every"));
  const int ntask = b.ctl->task_count();
  const long long steps = std::llround(duration / tw.model().settings.dt());
  auto rec = std::make_shared<tuning::TaskRecorder>(b.channel, links, every);
  // The controller drives the simulation for this run only: what was attached before comes back.
  const std::shared_ptr<twin::ControlChannel> before = tw.controller_ptr();
  const twin::ControlSetup before_setup = tw.control_setup();
  const std::vector<geometry::Volume> before_known = tw.known_obstacles();
  auto restore = [&] {
    tw.detach_recorder(rec.get());
    tw.attach_controller(before, before_setup);
    tw.set_obstacles(before_known);
  };
  twin::ControlSetup setup;
  setup.source = twin::ControlSetup::Source::Known;
  tw.attach_controller(b.channel, setup);
  tw.set_obstacles(b.obstacles);
  tw.attach_recorder(rec);
  provide_view_device(L, tw);
  try {
    tuning::run_episode(tw, duration, nullptr, [L] { check_deadline(L); });
  } catch (...) {
    restore();
    throw;
  }
  restore();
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

// ctl:solver() -> {rows, rank, sigma_min, sigma_max, damping, blocks, damper_rows, damper_slack,
//                  damper_infeasible, damper_status}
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
  const control::DamperReport& d = check_box(L, 1).ctl->damper_report();
  lua_pushinteger(L, d.rows);
  lua_setfield(L, -2, "damper_rows");
  lua_pushnumber(L, d.slack);
  lua_setfield(L, -2, "damper_slack");
  lua_pushboolean(L, d.infeasible);
  lua_setfield(L, -2, "damper_infeasible");
  lua_pushstring(L, control::qp_status_name(d.status));
  lua_setfield(L, -2, "damper_status");
  return 1;
}

constexpr Option kAttachOptions[] = {
    {"obstacles", Opt::Any, "a tg.perception of this simulation, or \"known\" (sim:set_obstacles; the default)"},
    {"delay", Opt::Integer, "cycles of sensor latency"},
    {"ssm", Opt::Any, "speed and separation monitoring: true, false (the default) or a table of its options"},
};

// The ssm table of sim:attach_controller (control::SsmParams; its ranges are validate()'s).
constexpr Option kSsmOptions[] = {
    {"reaction_time", Opt::Number, "T_r (s)"},
    {"intrusion", Opt::Number, "C (m)"},
    {"perception_uncertainty", Opt::Number, "Z_d (m)"},
    {"robot_uncertainty", Opt::Number, "Z_r (m)"},
    {"human_speed", Opt::String, "v_h: max, iso or measured"},
    {"joint_decel", Opt::Any, "rad/s^2: a number for every joint or a list of one per joint"},
    {"scale_rate", Opt::Number, "fastest increase of the speed scale (1/s)"},
    {"min_scale", Opt::Number, "a needed scale below this is a protective stop"},
    {"resume_margin", Opt::Number, "m beyond S_p(min_scale) before resuming"},
    {"resume_after", Opt::Number, "s the separation must stay clear before resuming"},
    {"stale_scale", Opt::Number, "speed cap while perception is stale"},
    {"stale_stop_after", Opt::Number, "s of stale perception before a protective stop"},
    {"stop_on_infeasible", Opt::Bool, "protective stop when velocity dampers gave way (true)"},
};

// The ssm option at `index`: nullopt for nil or false, the defaults for true, else the table.
std::optional<control::SsmParams> ssm_params(lua_State* L, int index, const std::string& fn, int dof) {
  if (lua_isnoneornil(L, index) || (lua_isboolean(L, index) && !lua_toboolean(L, index))) return std::nullopt;
  control::SsmParams p;
  if (lua_isboolean(L, index)) return p;
  if (!lua_istable(L, index))
    throw Error(fn + ": field 'ssm' must be true, false or a table of options, got " + luaL_typename(L, index));
  const std::string sfn = fn + " ssm";  // "sim:attach_controller ssm: unknown option ..."
  const Options o(L, index, sfn, kSsmOptions);
  p.reaction_time_s = o.number("reaction_time", p.reaction_time_s);
  p.intrusion_m = o.number("intrusion", p.intrusion_m);
  p.perception_uncertainty_m = o.number("perception_uncertainty", p.perception_uncertainty_m);
  p.robot_uncertainty_m = o.number("robot_uncertainty", p.robot_uncertainty_m);
  p.human_speed = control::parse_human_speed(o.string("human_speed", control::human_speed_name(p.human_speed)));
  p.scale_rate_per_s = o.number("scale_rate", p.scale_rate_per_s);
  p.min_scale = o.number("min_scale", p.min_scale);
  p.resume_margin_m = o.number("resume_margin", p.resume_margin_m);
  p.resume_after_s = o.number("resume_after", p.resume_after_s);
  p.stale_scale = o.number("stale_scale", p.stale_scale);
  p.stale_stop_after_s = o.number("stale_stop_after", p.stale_stop_after_s);
  p.stop_on_infeasible = o.boolean("stop_on_infeasible", p.stop_on_infeasible);
  const int t = o.push("joint_decel");
  if (t == LUA_TNUMBER) {
    p.joint_decel.assign(static_cast<std::size_t>(dof), lua_tonumber(L, -1));
  } else if (t == LUA_TTABLE) {
    const VecX v = check_vector(L, -1, -1, (sfn + " joint_decel").c_str());
    p.joint_decel.assign(v.data(), v.data() + v.size());
  } else if (t != LUA_TNIL) {
    lua_pop(L, 1);
    throw Error(sfn + ": field 'joint_decel' must be a number or a list of one number per joint (rad/s^2)");
  }
  lua_pop(L, 1);
  control::validate(p);  // in the engine's words: "ssm: FIELD must be ..."
  return p;
}

// sim:attach_controller(ctl, {obstacles = perc | "known", delay = 0, ssm = false}): the
// simulation's step runs the controller's distance and control stages every cycle, on the
// perception's volumes or on the known obstacles of sim:set_obstacles, then (ssm = true or a
// table) the speed and separation monitor; sim:attach_controller(nil) detaches it.
int sim_attach_controller(lua_State* L) {
  twin::Twin& t = lua_check_twin(L, 1);
  if (lua_isnoneornil(L, 2)) {
    t.attach_controller(nullptr, {});
    return 0;
  }
  ControllerBox& b = check_box(L, 2);
  const char* fn = "sim:attach_controller";
  const Options o(L, 3, fn, kAttachOptions);
  twin::ControlSetup setup;
  setup.source = twin::ControlSetup::Source::Known;
  o.push("obstacles");
  if (lua_isuserdata(L, -1)) {
    setup.source = twin::ControlSetup::Source::Perceived;
    setup.perception = lua_check_perception(L, lua_gettop(L));
  } else if (!lua_isnil(L, -1) && !(lua_type(L, -1) == LUA_TSTRING && std::string(lua_tostring(L, -1)) == "known")) {
    throw Error(std::string(fn) + ": obstacles must be a tg.perception of this simulation or \"known\" (sim:set_obstacles)");
  }
  lua_pop(L, 1);
  setup.delay = o.integer("delay");
  o.push("ssm");
  const std::optional<control::SsmParams> ssm = ssm_params(L, lua_gettop(L), fn, b.model->dof());
  lua_pop(L, 1);
  twin::validate(setup);
  b.channel->set_safety(ssm);  // before attaching: a bad joint_decel list fails with nothing changed
  t.attach_controller(b.channel, setup);
  return 0;
}

void push_terms(lua_State* L, const control::SsmTerms& terms) {
  lua_createtable(L, 0, 6);
  const std::pair<const char*, double> fields[] = {{"S_h", terms.S_h}, {"S_r", terms.S_r}, {"S_s", terms.S_s},
                                                   {"C", terms.C},     {"Z_d", terms.Z_d}, {"Z_r", terms.Z_r}};
  for (const auto& [name, v] : fields) {
    lua_pushnumber(L, v);
    lua_setfield(L, -2, name);
  }
}

// sim:safety() -> {ROBOT = {protective_distance, separation, human_speed, robot_speed, scale,
// state, stop_reason, terms = {S_h, S_r, S_s, C, Z_d, Z_r}, time_scaled_s, time_stopped_s,
// stops}, ...} per robot name, or nil when the attached controller has no monitor
int sim_safety(lua_State* L) {
  twin::Twin& t = lua_check_twin(L, 1);
  const control::SpeedSeparationMonitor* m = t.controller() ? t.controller()->safety() : nullptr;
  if (!m) {
    lua_pushnil(L);
    return 1;
  }
  lua_createtable(L, 0, m->robot_count());
  for (int r = 0; r < m->robot_count(); ++r) {
    const control::SsmStatus& st = m->status(r);
    lua_createtable(L, 0, 12);
    const std::pair<const char*, double> numbers[] = {
        {"protective_distance", st.terms.S_p}, {"separation", st.separation},   {"human_speed", st.human_speed},
        {"robot_speed", st.robot_speed},       {"scale", st.scale},             {"target_scale", st.target_scale},
        {"time_scaled_s", st.time_scaled_s},   {"time_stopped_s", st.time_stopped_s},
        {"time_infeasible_s", st.time_infeasible_s}};
    for (const auto& [name, v] : numbers) {
      lua_pushnumber(L, v);
      lua_setfield(L, -2, name);
    }
    lua_pushstring(L, control::ssm_state_name(st.state));
    lua_setfield(L, -2, "state");
    lua_pushstring(L, control::stop_reason_name(st.stop_reason));
    lua_setfield(L, -2, "stop_reason");
    push_terms(L, st.terms);
    lua_setfield(L, -2, "terms");
    lua_pushinteger(L, st.stops);
    lua_setfield(L, -2, "stops");
    lua_setfield(L, -2, m->robot(r).name.c_str());
  }
  return 1;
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

constexpr Option kMetricsOptions[] = {
    {"track", Opt::String, "the leading pose task (tracking error)"},
    {"follow", Opt::String, "a second pose or keep-parallel task"},
    {"avoid", Opt::Strings, "avoidance tasks (default: all of the controller's)"},
    {"link", Opt::String, "the flange whose path is traced"},
    {"warmup", Opt::Number, "s before tracking errors count"},
    {"human_every", Opt::Integer, "steps between true human distance samples (0: none)"},
    {"trace_every", Opt::Integer, "steps between trace rows (default 10)"},
    {"calm_radius", Opt::Number, "m: nobody nearer counts as calm (default 1)"},
    {"window", Opt::Integer, "steps after switching in which acceleration peaks count (default 20)"},
    {"attach", Opt::Bool, "sample in every step's record stage (false: m:sample by hand)", 1},
};

// tg.metrics(sim, ctl, {track = task, follow = task, avoid = {tasks}, link = name, warmup = 0,
// human_every = 0, trace_every = 10, calm_radius = 1, window = 20, attach = true}) -> Metrics:
// the episode metrics of engine/tuning, sampled in every step's record stage (attach = false:
// only when m:sample(sim) is called, after a scene's own ctl:update).
int l_metrics(lua_State* L) {
  const auto t = lua_check_twin_ptr(L, 1);
  ControllerBox& b = check_box(L, 2);
  luaL_checktype(L, 3, LUA_TTABLE);
  const Options o(L, 3, "tg.metrics", kMetricsOptions);
  tuning::AvoidanceMetricsSpec spec;  // its rules: tuning::AvoidanceMetrics
  spec.track_task = o.string("track");
  spec.follow_task = o.string("follow");
  spec.avoid_tasks = o.strings("avoid");
  spec.link = o.string("link");
  spec.warmup_s = o.number("warmup", spec.warmup_s);
  spec.human_every = o.integer("human_every", spec.human_every);
  spec.trace_every = o.integer("trace_every", spec.trace_every);
  spec.calm_radius = o.number("calm_radius", spec.calm_radius);
  spec.window_steps = o.integer("window", spec.window_steps);
  const bool attach = o.boolean("attach");
  if (t->model_ptr() != b.model) throw Error("tg.metrics: the controller belongs to another model than the simulation");
  auto rec = std::make_shared<tuning::AvoidanceMetrics>(t->model_ptr(), b.channel, spec);
  if (attach) t->attach_recorder(rec);
  MetricsBox* box = new_box<MetricsBox>(L, kMetrics);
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

// m:stage_trace() -> {t, sense, perceive, volumes (ms per frame set), distance, control, safety,
// record, script, act, view (ms per step, mean over the frame set's interval)}: a row per frame set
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
  define_type(L, kMetrics, metrics, gc_box<MetricsBox>);
}

void open_control_sim_bindings(lua_State* L) {
  const luaL_Reg sim[] = {{"attach_controller", guarded<sim_attach_controller>},
                          {"set_obstacles", guarded<sim_set_obstacles>},
                          {"safety", guarded<sim_safety>},
                          {nullptr, nullptr}};
  add_methods(L, "tg.Sim", sim);
}

}  // namespace tg::script
