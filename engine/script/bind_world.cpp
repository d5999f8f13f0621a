// Lua types over the world: tg.Model (immutable, shared), tg.Sim (one State) and tg.Prop (a
// handle into a Sim). Handles hold owning or weak references, never raw pointers, so a
// script cannot crash the process through a closed simulation or a removed prop.
#include <cstdio>
#include <limits>

#include "script/lua_support.h"
#include "script/render_state.h"
#include "tuning/episode.h"
#include "twin/twin.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg::script {
namespace {

constexpr const char* kModel = "tg.Model";
constexpr const char* kSim = "tg.Sim";
constexpr const char* kProp = "tg.Prop";

struct ModelBox {
  std::shared_ptr<const world::Model> model;
};
struct SimBox {
  std::shared_ptr<twin::Twin> twin;  // null once closed
  std::size_t record = 0;  // index into Runtime::Impl::sims
  std::unique_ptr<world::Proximity> proximity;  // made on first use
};
struct PropBox {
  std::weak_ptr<world::State> state;
  int prop = -1;
  std::string name;
};

}  // namespace

std::shared_ptr<const world::Model> lua_check_model(lua_State* L, int i) {
  return static_cast<ModelBox*>(luaL_checkudata(L, i, kModel))->model;
}

namespace {

const world::Model& check_model(lua_State* L, int i) {
  return *static_cast<ModelBox*>(luaL_checkudata(L, i, kModel))->model;
}

SimBox& check_sim_box(lua_State* L, int i) { return *static_cast<SimBox*>(luaL_checkudata(L, i, kSim)); }

twin::Twin& check_twin(lua_State* L, int i) {
  SimBox& b = check_sim_box(L, i);
  if (!b.twin) throw Error("this simulation was closed");
  return *b.twin;
}

world::State& check_sim(lua_State* L, int i) { return check_twin(L, i).state(); }

// Range of q for an optional robot name argument: all q when absent.
std::pair<int, int> q_range(lua_State* L, const world::Model& m, int arg) {
  if (lua_isnoneornil(L, arg)) return {0, m.dof()};
  const std::string name = luaL_checkstring(L, arg);
  const int r = m.find_robot(name);
  if (r < 0) {
    std::string known;
    for (const auto& rb : m.robots) known += (known.empty() ? "" : ", ") + rb.name;
    throw Error("unknown robot '" + name + "'; robots are: " + known);
  }
  const auto& inst = m.robots[static_cast<std::size_t>(r)];
  return {inst.q_offset, inst.robot.dof()};
}

// ---- Model ----

int model_dof(lua_State* L) {
  lua_pushinteger(L, check_model(L, 1).dof());
  return 1;
}

int model_joints(lua_State* L) {
  const auto& m = check_model(L, 1);
  lua_createtable(L, m.dof(), 0);
  for (int i = 0; i < m.dof(); ++i) {
    lua_pushstring(L, m.q_names[static_cast<std::size_t>(i)].c_str());
    lua_rawseti(L, -2, i + 1);
  }
  return 1;
}

int model_links(lua_State* L) {
  const auto& m = check_model(L, 1);
  lua_createtable(L, m.tree.link_count(), 0);
  for (int i = 0; i < m.tree.link_count(); ++i) {
    lua_pushstring(L, m.tree.link(i).name.c_str());
    lua_rawseti(L, -2, i + 1);
  }
  return 1;
}

int model_robots(lua_State* L) {
  const auto& m = check_model(L, 1);
  lua_createtable(L, static_cast<int>(m.robots.size()), 0);
  for (std::size_t i = 0; i < m.robots.size(); ++i) {
    const auto& r = m.robots[i];
    lua_createtable(L, 0, 4);
    lua_pushstring(L, r.name.c_str());
    lua_setfield(L, -2, "name");
    lua_pushinteger(L, r.robot.dof());
    lua_setfield(L, -2, "dof");
    lua_pushinteger(L, r.q_offset + 1);
    lua_setfield(L, -2, "first_q");
    push_pose(L, r.X_WB);
    lua_setfield(L, -2, "base");
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

int model_limits(lua_State* L) {
  const auto& m = check_model(L, 1);
  const auto [first, n] = q_range(L, m, 2);
  lua_createtable(L, 0, 4);
  push_vector(L, m.q_lower.data() + first, n);
  lua_setfield(L, -2, "lower");
  push_vector(L, m.q_upper.data() + first, n);
  lua_setfield(L, -2, "upper");
  push_vector(L, m.qd_max.data() + first, n);
  lua_setfield(L, -2, "velocity");
  push_vector(L, m.effort_max.data() + first, n);
  lua_setfield(L, -2, "effort");
  return 1;
}

int model_new_state(lua_State* L) {
  auto model = static_cast<ModelBox*>(luaL_checkudata(L, 1, kModel))->model;
  Runtime::Impl& impl = runtime_of(L).impl();
  auto twin = std::make_shared<twin::Twin>(model);
  twin->set_view_recorder(render_state(L).view);
  SimBox* box = new_box<SimBox>(L, kSim);
  box->twin = twin;
  box->record = impl.sims.size();
  impl.sims.push_back({twin, {}});
  return 1;
}

// ---- Sim ----

int sim_step(lua_State* L) {
  twin::Twin& t = check_twin(L, 1);
  const lua_Integer n = luaL_optinteger(L, 2, 1);
  if (n < 0) throw Error("sim:step(n): n must be >= 0");
  // At most a day of simulated time in one call (a runaway count is an error, not a hang).
  const double dt = t.model().settings.dt();
  if (static_cast<double>(n) * dt > 86400.0)
    throw Error("sim:step(n): " + std::to_string(n) + " steps are " + param_value_text(ParamValue(static_cast<double>(n) * dt)) +
                " s of simulated time; at most one day (86400 s) per call");
  provide_view_device(L, t);
  for (lua_Integer i = 0; i < n; ++i) {
    if (i % 1024 == 1023) check_deadline(L);
    twin::step(t.model(), t);
  }
  return 0;
}

// The scene's callback of sim:run as the step's script stage.
struct LuaScript : twin::StepHooks {
  lua_State* L;
  explicit LuaScript(lua_State* l) : L(l) {}
  bool script(twin::Twin&) override {
    lua_pushvalue(L, 3);
    lua_pushvalue(L, 1);
    lua_call(L, 1, 1);
    const bool stop = lua_isboolean(L, -1) && !lua_toboolean(L, -1);
    lua_pop(L, 1);
    if (stop) return false;
    if (!check_sim_box(L, 1).twin) throw Error("sim:run: the simulation was closed inside its own callback");
    return true;
  }
};

// sim:run(duration, [fn]) -> {steps, wall_s, sim_s, t_end, stopped}: the twin's step for `duration`;
// fn(sim) is each step's script stage (after control, before act), returning false stops.
int sim_run(lua_State* L) {
  // Hold the simulation: the callback may close the handle, which must not free it under us.
  const std::shared_ptr<twin::Twin> keep = check_sim_box(L, 1).twin;
  twin::Twin& t = check_twin(L, 1);
  const double duration = luaL_checknumber(L, 2);
  if (!(std::isfinite(duration) && duration >= 0.0)) throw Error("sim:run(duration): duration must be >= 0");
  const bool has_fn = !lua_isnoneornil(L, 3);
  if (has_fn) luaL_checktype(L, 3, LUA_TFUNCTION);
  provide_view_device(L, t);
  LuaScript script(L);
  const tuning::EpisodeRun r = tuning::run_episode(t, duration, has_fn ? &script : nullptr, [L] { check_deadline(L); });
  lua_createtable(L, 0, 5);
  lua_pushinteger(L, r.steps);
  lua_setfield(L, -2, "steps");
  lua_pushnumber(L, r.wall_s);
  lua_setfield(L, -2, "wall_s");
  lua_pushnumber(L, r.sim_s);
  lua_setfield(L, -2, "sim_s");
  lua_pushnumber(L, r.t_end);
  lua_setfield(L, -2, "t_end");
  lua_pushboolean(L, r.stopped);
  lua_setfield(L, -2, "stopped");
  return 1;
}

int sim_time(lua_State* L) {
  lua_pushnumber(L, check_sim(L, 1).time());
  return 1;
}

int sim_steps(lua_State* L) {
  lua_pushinteger(L, check_sim(L, 1).steps());
  return 1;
}

int sim_dt(lua_State* L) {
  lua_pushnumber(L, check_sim(L, 1).model().settings.dt());
  return 1;
}

int sim_model(lua_State* L) {
  push_model(L, check_sim(L, 1).model_ptr());
  return 1;
}

int sim_q(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const auto [first, n] = q_range(L, s.model(), 2);
  push_vector(L, s.q().data() + first, n);
  return 1;
}

int sim_qd(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const auto [first, n] = q_range(L, s.model(), 2);
  push_vector(L, s.qd().data() + first, n);
  return 1;
}

int sim_set_q(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const auto [first, n] = q_range(L, s.model(), 3);
  const VecX part = check_vector(L, 2, n, "sim:set_q");
  if (!part.allFinite()) throw Error("sim:set_q: values must be finite");
  VecX q = s.q();
  q.segment(first, n) = part;
  s.set_q(q);
  return 0;
}

int sim_command(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const auto [first, n] = q_range(L, s.model(), 3);
  const VecX part = check_vector(L, 2, n, "sim:command");
  VecX u = s.u();
  u.segment(first, n) = part;
  s.command(u);
  return 0;
}

int sim_link_pose(lua_State* L) {
  world::State& s = check_sim(L, 1);
  push_pose(L, s.link_pose(s.model().link_index(luaL_checkstring(L, 2))));
  return 1;
}

// sim:jacobian(link [, point_W]) -> 6 rows of dof numbers (linear rows first)
int sim_jacobian(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const int link = s.model().link_index(luaL_checkstring(L, 2));
  Vec3 p_W = s.link_pose(link).translation();
  if (!lua_isnoneornil(L, 3)) {
    p_W = check_vector(L, 3, 3, "sim:jacobian point");
    // As every point given to the engine (docs/reliability.md): finite, within +-1e9 m.
    if (!p_W.allFinite() || p_W.cwiseAbs().maxCoeff() > 1e9)
      throw Error("sim:jacobian point: (" + std::to_string(p_W.x()) + ", " + std::to_string(p_W.y()) + ", " +
                  std::to_string(p_W.z()) + ") must be finite and within +-1e9 m");
  }
  Mat6X J(6, s.model().dof());
  s.jacobian(link, p_W, J);
  lua_createtable(L, 6, 0);
  for (int r = 0; r < 6; ++r) {
    const Eigen::RowVectorXd row = J.row(r);
    push_vector(L, row.data(), static_cast<int>(row.size()));
    lua_rawseti(L, -2, r + 1);
  }
  return 1;
}

int sim_contacts(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const auto contacts = s.contacts();
  lua_createtable(L, static_cast<int>(contacts.size()), 0);
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const auto& c = contacts[i];
    lua_createtable(L, 0, 5);
    lua_pushstring(L, c.body_a.c_str());
    lua_setfield(L, -2, "a");
    lua_pushstring(L, c.body_b.c_str());
    lua_setfield(L, -2, "b");
    lua_pushnumber(L, c.distance);
    lua_setfield(L, -2, "distance");
    push_vec3(L, c.p_W_a);
    lua_setfield(L, -2, "point");
    push_vec3(L, c.n_W);
    lua_setfield(L, -2, "normal");
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

int sim_prop(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const std::string name = luaL_checkstring(L, 2);
  const int p = s.model().find_prop(name);
  if (p < 0) throw Error("unknown prop '" + name + "'");
  PropBox* box = new_box<PropBox>(L, kProp);
  box->state = check_twin(L, 1).state_ptr();
  box->prop = p;
  box->name = name;
  return 1;
}

int sim_hash(lua_State* L) {
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(check_sim(L, 1).hash()));
  lua_pushstring(L, buf);
  return 1;
}

int sim_warnings(lua_State* L) {
  const world::Warnings& w = check_sim(L, 1).warnings();
  lua_createtable(L, 0, 3);
  lua_pushinteger(L, w.non_finite_command);
  lua_setfield(L, -2, "non_finite_command");
  lua_pushinteger(L, w.non_finite_state);
  lua_setfield(L, -2, "non_finite_state");
  lua_pushinteger(L, w.velocity_clamped);
  lua_setfield(L, -2, "velocity_clamped");
  lua_pushinteger(L, w.joint_overspeed);
  lua_setfield(L, -2, "joint_overspeed_steps");
  lua_pushnumber(L, w.overspeed_max_ratio);
  lua_setfield(L, -2, "joint_speed_max_ratio");
  lua_pushinteger(L, w.joint_pushed);
  lua_setfield(L, -2, "joint_pushed_steps");
  return 1;
}

int sim_timings(lua_State* L) {
  const SimSummary s = summarize(check_sim(L, 1));
  lua_createtable(L, 0, static_cast<int>(s.stages.size()));
  for (const auto& [name, v] : s.stages) {
    lua_createtable(L, 0, 4);
    lua_pushnumber(L, v[0] * 1e3);
    lua_setfield(L, -2, "mean_ms");
    lua_pushnumber(L, v[1] * 1e3);
    lua_setfield(L, -2, "std_ms");
    lua_pushnumber(L, v[2] * 1e3);
    lua_setfield(L, -2, "max_ms");
    lua_pushinteger(L, static_cast<lua_Integer>(v[3]));
    lua_setfield(L, -2, "count");
    lua_setfield(L, -2, name.c_str());
  }
  return 1;
}

// sim:log(name, value): value a number, a boolean, or a list (columns name_x, _y, _z or _1.._n)
int sim_log(lua_State* L) {
  world::State& s = check_sim(L, 1);
  const std::string name = luaL_checkstring(L, 2);
  Trace& trace = runtime_of(L).trace_mut();
  if (lua_type(L, 3) == LUA_TNUMBER) {
    trace.log(s.time(), name, lua_tonumber(L, 3));
  } else if (lua_isboolean(L, 3)) {
    trace.log(s.time(), name, lua_toboolean(L, 3) ? 1.0 : 0.0);
  } else if (lua_istable(L, 3)) {
    const VecX v = check_vector(L, 3, -1, "sim:log");
    static const char* xyz[] = {"_x", "_y", "_z"};
    for (int i = 0; i < v.size(); ++i)
      trace.log(s.time(), name + (v.size() == 3 ? std::string(xyz[i]) : "_" + std::to_string(i + 1)), v[i]);
  } else {
    throw Error("sim:log('" + name + "'): value must be a number, boolean or list of numbers");
  }
  return 0;
}

int sim_close(lua_State* L) {
  SimBox& b = check_sim_box(L, 1);
  if (b.twin) {
    Runtime::Impl& impl = runtime_of(L).impl();
    // An episode's simulations leave the run's list when the episode ends.
    if (b.record < impl.sims.size() && impl.sims[b.record].twin == b.twin) {
      impl.sims[b.record].summary = summarize(b.twin->state());
      impl.sims[b.record].twin.reset();
    }
    // The last simulation closed stays drawable for --screenshot.
    impl.last_closed = std::move(b.twin);
    impl.last_closed->attach_controller(nullptr, {});
  }
  return 0;
}

world::Proximity& proximity_of(lua_State* L, int i) {
  SimBox& b = check_sim_box(L, i);
  world::State& s = check_sim(L, i);
  if (!b.proximity) b.proximity = std::make_unique<world::Proximity>(s.model_ptr());
  b.proximity->update_links(s.kinematics());
  return *b.proximity;
}

double optional_cutoff(lua_State* L, int i) {
  const double c = luaL_optnumber(L, i, std::numeric_limits<double>::infinity());
  if (!(c > 0.0)) throw Error("cutoff must be > 0");
  return c;
}

// sim:link_volumes() -> {{link, points (world), radius}, ...}
int sim_link_volumes(lua_State* L) {
  world::Proximity& prox = proximity_of(L, 1);
  const world::Model& m = check_sim(L, 1).model();
  lua_createtable(L, static_cast<int>(prox.world_volumes().size()), 0);
  for (std::size_t i = 0; i < prox.world_volumes().size(); ++i) {
    lua_push_volume(L, prox.world_volumes()[i]);
    lua_pushstring(L, m.tree.link(m.link_volumes[i].link).name.c_str());
    lua_setfield(L, -2, "link");
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// sim:obstacle_distances(obstacles [, cutoff]) -> per link volume {link, obstacle, distance,
// link_point, obstacle_point, normal}; obstacle is nil when none is within the cutoff.
int sim_obstacle_distances(lua_State* L) {
  world::Proximity& prox = proximity_of(L, 1);
  const world::Model& m = check_sim(L, 1).model();
  luaL_checktype(L, 2, LUA_TTABLE);
  std::vector<geometry::Volume> obstacles;
  const int n = static_cast<int>(luaL_len(L, 2));
  for (int i = 1; i <= n; ++i) {
    lua_geti(L, 2, i);
    const std::string what = "sim:obstacle_distances obstacle " + std::to_string(i);
    obstacles.push_back(lua_check_volume(L, -1, what.c_str()));
    lua_pop(L, 1);
  }
  std::vector<world::ObstacleDistance> out;
  prox.nearest_obstacles(obstacles, optional_cutoff(L, 3), out);
  lua_createtable(L, static_cast<int>(out.size()), 0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& r = out[i];
    lua_createtable(L, 0, 6);
    lua_pushstring(L, m.tree.link(r.link).name.c_str());
    lua_setfield(L, -2, "link");
    lua_pushnumber(L, r.result.distance);
    lua_setfield(L, -2, "distance");
    if (r.obstacle >= 0) {
      lua_pushinteger(L, r.obstacle + 1);
      lua_setfield(L, -2, "obstacle");
      push_vec3(L, r.result.point_a);
      lua_setfield(L, -2, "link_point");
      push_vec3(L, r.result.point_b);
      lua_setfield(L, -2, "obstacle_point");
      push_vec3(L, r.result.normal);
      lua_setfield(L, -2, "normal");
    }
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// sim:link_pair_distances([cutoff]) -> {{link_a, link_b, distance, point_a, point_b}, ...}
int sim_link_pair_distances(lua_State* L) {
  world::Proximity& prox = proximity_of(L, 1);
  const world::Model& m = check_sim(L, 1).model();
  std::vector<world::LinkPairDistance> out;
  prox.link_pairs(optional_cutoff(L, 2), out);
  lua_createtable(L, static_cast<int>(out.size()), 0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& r = out[i];
    lua_createtable(L, 0, 5);
    lua_pushstring(L, m.tree.link(r.link_a).name.c_str());
    lua_setfield(L, -2, "link_a");
    lua_pushstring(L, m.tree.link(r.link_b).name.c_str());
    lua_setfield(L, -2, "link_b");
    lua_pushnumber(L, r.result.distance);
    lua_setfield(L, -2, "distance");
    push_vec3(L, r.result.point_a);
    lua_setfield(L, -2, "point_a");
    push_vec3(L, r.result.point_b);
    lua_setfield(L, -2, "point_b");
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// ---- Prop ----

std::pair<world::State&, int> check_prop(lua_State* L, int i) {
  PropBox& b = *static_cast<PropBox*>(luaL_checkudata(L, i, kProp));
  auto s = b.state.lock();
  if (!s || !sim_is_open(L, s.get())) throw Error("prop '" + b.name + "': its simulation was closed");
  if (s->prop_removed(b.prop)) throw Error("prop '" + b.name + "' was removed");
  return {*s, b.prop};
}

int prop_pose(lua_State* L) {
  auto [s, p] = check_prop(L, 1);
  push_pose(L, s.prop_pose(p));
  return 1;
}

int prop_set_pose(lua_State* L) {
  auto [s, p] = check_prop(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  s.set_prop_pose(p, Options(L, 2, "prop:set_pose", kPoseOptions).pose());
  return 0;
}

// prop:volume() -> the prop as a KCCD volume at its current pose (cylinders become capsules)
int prop_volume(lua_State* L) {
  auto [s, p] = check_prop(L, 1);
  lua_push_volume(L, world::prop_volume(s.model().props[static_cast<std::size_t>(p)], s.prop_pose(p)));
  return 1;
}

int prop_remove(lua_State* L) {
  auto [s, p] = check_prop(L, 1);
  s.remove_prop(p);
  return 0;
}

int prop_name(lua_State* L) {
  lua_pushstring(L, static_cast<PropBox*>(luaL_checkudata(L, 1, kProp))->name.c_str());
  return 1;
}

int prop_removed(lua_State* L) {
  PropBox& b = *static_cast<PropBox*>(luaL_checkudata(L, 1, kProp));
  auto s = b.state.lock();
  lua_pushboolean(L, !s || !sim_is_open(L, s.get()) || s->prop_removed(b.prop));
  return 1;
}

}  // namespace

bool sim_is_open(lua_State* L, const world::State* s) {
  for (const auto& sim : runtime_of(L).impl().sims)
    if (sim.twin && &sim.twin->state() == s) return true;
  return false;
}

world::State& lua_check_state(lua_State* L, int index) { return check_sim(L, index); }
std::shared_ptr<world::State> lua_check_state_ptr(lua_State* L, int index) { return check_twin(L, index).state_ptr(); }
twin::Twin& lua_check_twin(lua_State* L, int index) { return check_twin(L, index); }
std::shared_ptr<twin::Twin> lua_check_twin_ptr(lua_State* L, int index) {
  check_twin(L, index);
  return check_sim_box(L, index).twin;
}
world::Proximity& lua_proximity(lua_State* L, int index) { return proximity_of(L, index); }

void push_model(lua_State* L, std::shared_ptr<const world::Model> model) {
  new_box<ModelBox>(L, kModel)->model = std::move(model);
}

void open_world_bindings(lua_State* L) {
  const luaL_Reg model_methods[] = {{"dof", guarded<model_dof>},       {"joints", guarded<model_joints>},
                                    {"links", guarded<model_links>},   {"robots", guarded<model_robots>},
                                    {"limits", guarded<model_limits>}, {"new_state", guarded<model_new_state>},
                                    {nullptr, nullptr}};
  const luaL_Reg sim_methods[] = {
      {"step", guarded<sim_step>},         {"run", guarded<sim_run>},
      {"time", guarded<sim_time>},         {"steps", guarded<sim_steps>},
      {"dt", guarded<sim_dt>},             {"model", guarded<sim_model>},
      {"q", guarded<sim_q>},               {"qd", guarded<sim_qd>},
      {"set_q", guarded<sim_set_q>},       {"command", guarded<sim_command>},
      {"link_pose", guarded<sim_link_pose>}, {"jacobian", guarded<sim_jacobian>},
      {"contacts", guarded<sim_contacts>}, {"prop", guarded<sim_prop>},
      {"hash", guarded<sim_hash>},         {"warnings", guarded<sim_warnings>},
      {"timings", guarded<sim_timings>},   {"log", guarded<sim_log>},
      {"close", guarded<sim_close>},       {"link_volumes", guarded<sim_link_volumes>},
      {"obstacle_distances", guarded<sim_obstacle_distances>},
      {"link_pair_distances", guarded<sim_link_pair_distances>}, {nullptr, nullptr}};
  const luaL_Reg prop_methods[] = {{"pose", guarded<prop_pose>},     {"set_pose", guarded<prop_set_pose>},
                                   {"volume", guarded<prop_volume>},
                                   {"remove", guarded<prop_remove>}, {"name", guarded<prop_name>},
                                   {"removed", guarded<prop_removed>}, {nullptr, nullptr}};
  define_type(L, kModel, model_methods, gc_box<ModelBox>);
  define_type(L, kSim, sim_methods, gc_box<SimBox>);
  define_type(L, kProp, prop_methods, gc_box<PropBox>);
}

}  // namespace tg::script
