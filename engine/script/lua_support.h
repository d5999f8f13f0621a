#pragma once
// Internal helpers of the Lua bindings: error translation, argument readers, value pushers.
#include <lua.hpp>

#include <array>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "core/types.h"
#include "geometry/volume.h"
#include "script/runtime.h"
#include "world/model.h"

namespace tg::world {
class State;
class Proximity;
}
namespace tg::twin {
class Twin;
class PerceptionUnit;
}

namespace tg::script {

// What tg.usage_error raises: a string that starts with this mark and the message. The message
// handler passes it on without a traceback (from the mark on: error() may have put a position
// before it), and a protected call turns it into a CommandLineError. A string, so that a
// script's pcall gets a message as from any other error.
inline constexpr std::string_view kUsageMark = "\x1ftg-usage\x1f";

struct SimSummary {
  double sim_time = 0.0;
  long long steps = 0;
  std::string mode;
  long long warnings_non_finite_command = 0, warnings_non_finite_state = 0, warnings_velocity_clamped = 0;
  long long warnings_joint_overspeed = 0, warnings_joint_pushed = 0;
  double warnings_overspeed_max_ratio = 0.0;
  std::vector<std::pair<std::string, std::array<double, 4>>> stages;  // mean, std, max (s), count
};

struct Runtime::Impl {
  world::ModelBuilder builder;
  std::string scene_dir;
  struct Sim {
    std::shared_ptr<twin::Twin> twin;  // null once closed
    SimSummary summary;
  };
  std::vector<Sim> sims;
  std::shared_ptr<twin::Twin> last_closed;  // the simulation closed last, kept for --screenshot
  double deadline = 0.0;  // now_seconds() after which long loops fail (0 = none): tuning timeouts
  // The run's own wall-clock budget (now_seconds(), 0 = none) and what its error says.
  double run_deadline = 0.0;
  std::string run_deadline_why;
  // A tg.evaluate batch had episodes cut short by run_deadline (not scored): the run then ends
  // with run_deadline_why once its scene (or module) returns, whatever the scene made of it.
  bool budget_cut = false;
  bool stop_on_interrupt = false;
  std::optional<int> exit_code;  // set by os.exit
  // The Lua heap of this state, counted by its allocator against the limit (0 = none).
  struct Heap {
    std::size_t used = 0, limit = 0;
    bool exceeded = false;
  } heap;
  std::shared_ptr<const world::Model> model;  // the model tg.compile() returned last
  int episode_ref = -2;  // LUA_NOREF: the function given to tg.episode
  std::vector<std::unique_ptr<Runtime>> workers;  // tg.evaluate's worker runtimes
  std::shared_ptr<struct RenderCache> render;     // render device and the run's view (made on first use)
};

// Pushes one parameter value, or a table of every resolved parameter (name = value): what an
// episode receives.
void push_param_value(lua_State* L, const ParamValue& v);
void push_param_values(lua_State* L, const ParamSet& params);

// Registers tg.episode, tg.tuning, tg.evaluate, tg.step_response, tg.rms, tg.fitness.
void open_tuning_bindings(lua_State* L);

// tg::Error when the runtime's deadline (an episode's, or the run's time limit) has passed, or
// when Ctrl-C should end the scene (checked by long C++ loops).
void check_deadline(lua_State* L);
// The path a binding may write to: as given, or under a confined run only inside the output
// folder (tg::Error naming `fn` otherwise).
std::string writable_path(lua_State* L, const std::string& path, const char* fn);
// What check_deadline throws, or nullptr while the budgets hold (no allocation: a hook calls it).
const char* budget_exceeded(const Runtime::Impl& impl);
// The message of the run's time limit; sets the budget (the earlier one wins).
void tighten_time_limit(Runtime::Impl& impl, double deadline, const std::string& why);

SimSummary summarize(const world::State& state);

Runtime& runtime_of(lua_State* L);

// Calls F and turns C++ exceptions into Lua errors prefixed with the caller's file:line.
// Lua's own errors (C++ build: thrown as lua_longjmp*) pass through untouched.
int raise_error(lua_State* L, const std::string& message);
template <lua_CFunction F>
int guarded(lua_State* L) {
  std::string message;
  try {
    return F(L);
  } catch (const Error& e) {
    message = e.what();
  } catch (const std::bad_alloc&) {
    message = "out of memory";
  } catch (const std::filesystem::filesystem_error& e) {
    // A path the system refuses (too long, no permission): the user's input, said as such.
    message = e.path1().string().substr(0, 200) + ": " + e.code().message();
  } catch (const std::exception& e) {
    message = std::string("internal error: ") + e.what();
  }
  return raise_error(L, message);
}

// ---- Options tables, declared once per call ----
// A binding lists the options of its table as a constexpr array of Option (key, type, default,
// range, doc); Options then reads the table against it: any other key is an error naming it and
// listing the known ones, a value of the wrong type names the function and the field, and a
// number outside the declared range names the range. Rules that belong to the engine's data
// (a camera's size, perception parameters, ...) stay in the engine's validate(), not here.
enum class Opt {
  Number,    // a finite number
  Integer,   // a whole number
  Bool,
  String,
  Vec3,      // {x, y, z}
  Rgba,      // {r, g, b[, a]} in [0, 1]
  Pose,      // {xyz | pos = {..}, rpy = {..} | quat = {w, x, y, z}}
  Numbers,   // a list of numbers
  Strings,   // a list of strings (or one string)
  Gain,      // a number for every axis or a list of them
  Table,     // a table the binding reads itself (a nested options table, a list of tables)
  Any,       // checked by the binding (e.g. a userdata or a keyword)
};

struct Option {
  const char* key;
  Opt type;
  const char* doc;
  double def = 0.0;              // Number, Integer, Bool (non-zero: true)
  const char* text = "";         // String: the default
  double lo = -HUGE_VAL, hi = HUGE_VAL;  // Number, Integer: the accepted range (inclusive)
};
using OptionList = std::span<const Option>;

// The keys of a pose given inline in an options table (get_pose reads them).
extern const Option kPoseOptions[4];

class Options {
 public:
  // Checks every key and value of the table at `index` (nil: an empty table) against `lists`.
  Options(lua_State* L, int index, std::string fn, std::initializer_list<OptionList> lists);
  Options(lua_State* L, int index, std::string fn, OptionList list) : Options(L, index, std::move(fn), {list}) {}

  const char* fn() const { return fn_.c_str(); }
  lua_State* state() const { return L_; }
  bool has(const char* key) const;
  // The value of a declared key, or the table's default for it (or `fallback`) when absent.
  double number(const char* key) const;
  double number(const char* key, double fallback) const;
  int integer(const char* key) const;
  int integer(const char* key, int fallback) const;
  bool boolean(const char* key) const;
  bool boolean(const char* key, bool fallback) const;
  std::string string(const char* key) const;
  std::string string(const char* key, const std::string& fallback) const;
  Vec3 vec3(const char* key, const Vec3& fallback) const;
  Eigen::Vector4d rgba(const char* key, const Eigen::Vector4d& fallback) const;
  std::vector<double> numbers(const char* key) const;
  std::vector<std::string> strings(const char* key) const;
  template <int N>
  Eigen::Matrix<double, N, 1> gain(const char* key, const Eigen::Matrix<double, N, 1>& fallback) const {
    VecX v = gain_values(key, N, fallback);
    return v;
  }
  // The pose of this table's own xyz/pos, rpy, quat keys; or the pose table under `key`
  // (a tg::Error saying what is needed when it is absent).
  Pose pose() const;
  Pose pose(const char* key) const;
  // Pushes the field (nil when absent) and returns its Lua type.
  int push(const char* key) const;
  // A string through an engine parse function (its message prefixed by the function name).
  template <class F>
  auto parse(const char* key, F&& parser) const {
    return parse(key, find(key, Opt::String).text, parser);
  }
  template <class F>
  auto parse(const char* key, const std::string& fallback, F&& parser) const {
    const std::string v = string(key, fallback);
    try {
      return parser(v);
    } catch (const Error& e) {
      throw Error(fn_ + ": " + e.what());
    }
  }

 private:
  const Option& find(const char* key, Opt type) const;
  VecX gain_values(const char* key, int n, const VecX& fallback) const;
  lua_State* L_;
  int index_;
  std::string fn_;
  std::array<OptionList, 4> lists_{};
  std::size_t nlists_ = 0;
};

// Argument readers: a bad argument is a tg::Error naming the function and the field.
double get_number(lua_State* L, int table, const char* key, double fallback, const char* fn);
bool get_bool(lua_State* L, int table, const char* key, bool fallback, const char* fn);
std::string get_string(lua_State* L, int table, const char* key, const std::string& fallback, const char* fn);
bool has_field(lua_State* L, int table, const char* key);
Vec3 get_vec3(lua_State* L, int table, const char* key, const Vec3& fallback, const char* fn);
Eigen::Vector4d get_rgba(lua_State* L, int table, const char* key, const Eigen::Vector4d& fallback, const char* fn);
// {xyz = {x,y,z}, rpy = {r,p,y}} or {xyz = .., quat = {w,x,y,z}}, both optional.
Pose get_pose(lua_State* L, int table, const char* fn);
// A Lua array of numbers at `index`, of exactly `n` values (n < 0: any length).
VecX check_vector(lua_State* L, int index, int n, const char* fn);

// A new userdata of type `type` holding a default-constructed T (on top of the stack), and the
// __gc that destroys it.
template <class T>
T* new_box(lua_State* L, const char* type) {
  void* mem = lua_newuserdatauv(L, sizeof(T), 0);
  T* box = new (mem) T();
  luaL_setmetatable(L, type);
  return box;
}
template <class T>
int gc_box(lua_State* L) {
  static_cast<T*>(lua_touserdata(L, 1))->~T();
  return 0;
}

// A userdata type: a metatable `name` whose __index holds `methods` and whose __gc is `gc`.
void define_type(lua_State* L, const char* name, const luaL_Reg* methods, lua_CFunction gc);

void push_vector(lua_State* L, const double* v, int n);
void push_vec3(lua_State* L, const Vec3& v);
void push_pose(lua_State* L, const Pose& X);  // {pos=, quat={w,x,y,z}, rpy=}

// Registers the tg.Model, tg.Sim and tg.Prop types and the functions that use them.
void open_world_bindings(lua_State* L);
// Registers the scene-building functions (tg.param, tg.add_robot, ...) into the table on top.
void open_scene_bindings(lua_State* L);
void push_model(lua_State* L, std::shared_ptr<const world::Model> model);
// Registers tg.distance, tg.hull, tg.fit_volume, tg.tracker and tg.plot into the table on top.
void open_geometry_bindings(lua_State* L);
// Registers tg.camera, tg.screenshot and the Camera and Frame types into the table on top.
void open_render_bindings(lua_State* L);
// The last open simulation, else the one closed last, at its final state from the run's view
// (--screenshot); tg::Error when the scene ran none.
void screenshot_last_sim(lua_State* L, const std::string& path);
// Gives the simulation the run's render device when the run writes frames or a video.
void provide_view_device(lua_State* L, twin::Twin& t);
// Finishes the video of the run: "PATH (N frames)", or "" when there is none.
std::string close_video_file(lua_State* L);
// The --frames PNGs written so far.
long long frames_written_of(lua_State* L);
// Registers tg.perception and the tg.Perception type.
void open_perception_bindings(lua_State* L);
// Registers sim:attach_camera (after the world's types).
void open_render_sim_bindings(lua_State* L);
// Registers tg.markdown and the tg.Markdown type into the table on top.
void open_report_bindings(lua_State* L);
// Registers tg.controller, tg.metrics and their methods into the table on top.
void open_control_bindings(lua_State* L);
// Registers sim:attach_controller and sim:set_obstacles (after the world's types).
void open_control_sim_bindings(lua_State* L);
// The State of a tg.Sim argument and its distance queries (updated to the current pose).
world::State& lua_check_state(lua_State* L, int index);
std::shared_ptr<world::State> lua_check_state_ptr(lua_State* L, int index);
twin::Twin& lua_check_twin(lua_State* L, int index);
std::shared_ptr<twin::Twin> lua_check_twin_ptr(lua_State* L, int index);
// Whether that state is one of an open tg.Sim (handles of a closed one must not reach it).
bool sim_is_open(lua_State* L, const world::State* s);
// Registers tg.add_human, the tg.Human type and the Sim's human methods (after the world's).
void open_human_bindings(lua_State* L);
// Adds methods to an already defined userdata type.
void add_methods(lua_State* L, const char* type, const luaL_Reg* methods);
std::shared_ptr<const world::Model> lua_check_model(lua_State* L, int index);
world::Proximity& lua_proximity(lua_State* L, int index);
geometry::Volume lua_check_volume(lua_State* L, int index, const char* fn);
// The perception chain of a tg.Perception argument.
std::shared_ptr<twin::PerceptionUnit> lua_check_perception(lua_State* L, int index);
void lua_push_volume(lua_State* L, const geometry::Volume& v);

}  // namespace tg::script
