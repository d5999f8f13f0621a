#pragma once
// Runs a Lua 5.4 scene script with the engine's API (global `tg`, also `require "twinguard"`)
// and writes what it recorded. One Runtime per run; it owns its lua_State.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/error.h"
#include "script/params.h"
#include "report/record.h"

struct lua_State;

namespace tg::world {
class State;
struct Model;
}
namespace tg::twin {
class RenderDevice;
}

namespace tg::script {

using report::Metrics;
using report::MetricValue;
using report::Trace;

// A script error: Lua's message ("file:line: what") and its traceback, ready to print.
class ScriptError : public Error {
 public:
  using Error::Error;
};

// A command's options found wrong by its script (tg.usage_error in scripts/campaign.lua, say):
// the command line's fault, reported as one line without a traceback (exit status 2).
class CommandLineError : public Error {
 public:
  using Error::Error;
};

struct EpisodeResult;

// One episode of a batch (tg.evaluate): its parameter values, sorted by name, its seed (none:
// the run's) and its time limit.
struct EpisodeJob {
  std::vector<std::pair<std::string, double>> params;
  std::optional<std::uint64_t> seed;
  double timeout_s = 60.0;
};

// Evaluates tg.evaluate's batches somewhere else than this process's threads (the MPI backend
// of app/, which hands the episodes to other ranks). evaluate() fills results[i] for jobs[i]:
// for each job it first calls skip(results[i]), which fills the result and returns true when
// the job must not run (Ctrl-C, the run's time limit), then runs the others and returns once
// every result is in. tg::Error when the batch cannot be evaluated.
class RemoteEvaluator {
 public:
  virtual ~RemoteEvaluator() = default;
  virtual void evaluate(const std::vector<EpisodeJob>& jobs, std::vector<EpisodeResult>& results,
                        const std::function<bool(EpisodeResult&)>& skip) = 0;
  // The processes that evaluate (each with --threads workers).
  virtual int ranks() const = 0;
};

struct RunOptions {
  std::string scene_path;
  std::vector<std::string> sets;  // "name=value"
  std::uint64_t seed = 1;
  std::string root;  // project data root: robots/, scenes/, scripts/
  std::string out_dir;  // where the run writes its results ("" = nowhere)
  std::string frames_dir;  // --frames: a numbered PNG every `frames_every` steps of each simulation
  int frames_every = 0;
  std::string video_path;  // --video: a video of the simulations as they step
  // Tuning: tg.tuning() is true, and the scene only builds its model and registers tg.episode.
  bool tuning = false;
  // twinguard campaign: tg.campaign() is true (with tuning), in the workers too.
  bool campaign = false;
  // A tuning worker: scene-building calls are skipped and tg.compile() returns this model.
  std::shared_ptr<const world::Model> worker_model;
  // Budgets (0: none). The wall-clock limit counts from the runtime's start (--time-limit);
  // `deadline` is an absolute now_seconds() one (a worker gets its batch's); the memory limit
  // bounds the Lua heap of this state (--memory-limit). A scene may tighten both (tg.limits).
  double time_limit_s = 0.0;
  double deadline = 0.0;
  double memory_limit_mb = 0.0;
  // Ctrl-C ends the scene's Lua with an error (twinguard run, the repl's statement): its outputs
  // are still written. Its tuning workers' episodes stop too (cut short, not scored).
  bool stop_on_interrupt = false;
  // --sandbox: a confined Lua (no debug, io only to the console, no os.execute, no C modules,
  // files written only under out_dir). Tuning workers are always confined.
  bool sandbox = false;
  // tg.evaluate's batches go there instead of to worker threads (not owned; null: threads).
  RemoteEvaluator* remote = nullptr;
  // A stop besides Ctrl-C (not owned; null: none): tg.interrupted() and tg.evaluate's batches
  // take it as Ctrl-C, so a sweep ends at its next batch and keeps what it computed (the
  // dashboard's stop button). Worker runtimes see it too.
  const std::atomic<bool>* stop = nullptr;
};

// One episode's outcome: the numbers the episode function returned (its "f" is the fitness),
// or fitness 0 with the reason it failed.
struct EpisodeResult {
  double f = 0.0;
  std::string failure;  // empty on success
  std::vector<std::pair<std::string, double>> values;  // top-level numbers, e.g. f, xi
  std::vector<std::pair<std::string, std::vector<std::pair<std::string, double>>>> groups;  // e.g. subtasks
  double wall_s = 0.0;
  // The declared parameters the episode read from its parameter table (sorted). One it never
  // read cannot have changed the episode: a scene that takes a parameter once when it loads
  // (tg.param at the top) and not from the table ignores a job's value of it.
  std::vector<std::string> params_read;

  // An episode not scored because the run stopped it (Ctrl-C, the run's time limit): `why` as
  // its failure and the value `interrupted` = 1, which the optimizers, sweeps and campaigns read
  // as "evaluate again on --resume" rather than as a failure of its parameters.
  static EpisodeResult cut_short(std::string why) {
    EpisodeResult r;
    r.failure = std::move(why);
    r.values.emplace_back("interrupted", 1.0);
    return r;
  }
  bool was_cut_short() const {
    for (const auto& [k, v] : values)
      if (k == "interrupted") return true;
    return false;
  }
};

// A Lua table built in C++, the options of a script module's function (optimize, sweep):
// named fields holding numbers, integers, booleans, strings or arrays of such tables.
struct LuaTable {
  using Value = std::variant<bool, long long, double, std::string, std::vector<LuaTable>>;
  std::vector<std::pair<std::string, Value>> fields;
  LuaTable& set(std::string name, Value v) {
    fields.emplace_back(std::move(name), std::move(v));
    return *this;
  }
};

class Runtime {
 public:
  explicit Runtime(RunOptions options);
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  // Runs the scene to its end. Throws ScriptError (Lua) or Error (bad options).
  void run();
  // Runs a chunk of Lua in the same environment (tests, the REPL).
  void run_string(const std::string& code, const std::string& chunk_name);
  // require(module)[function](options), options pushed through the C API (no Lua source is
  // generated). Throws ScriptError with Lua's message and traceback.
  void call_module(const std::string& module, const std::string& function, const LuaTable& options);
  // Whether `code` compiles; the syntax error otherwise (the REPL tells unfinished input apart).
  bool compiles(const std::string& code, std::string* message = nullptr);
  // Runs `code` and returns tostring() of its first result ("" for none).
  std::string eval_string(const std::string& code);
  // The GL context and renderer of this runtime's thread (what its simulations' cameras and views
  // draw with); tg::Error without EGL.
  std::shared_ptr<twin::RenderDevice> render_device();
  // Ctrl-C or options().stop.
  bool stop_requested() const;
  // tg::Error when a tg.evaluate batch had episodes cut short by the run's time limit.
  void check_budget_cut() const;
  // A PNG of the last open simulation from the default view; tg::Error without one or without EGL.
  void screenshot(const std::string& path);
  // Finishes the video of --video / tg.video; "PATH (N frames)", or "" when none was written.
  std::string close_video();
  // One line per simulation with physics faults or numeric trouble (printed at the end of a run).
  std::vector<std::string> warning_lines() const;
  // The --frames PNGs the run's view wrote.
  long long frames_written() const;
  // metrics.json, trace.csv and params.json into `dir` (created if missing, files replaced), and
  // self_collision.json when the model has a robot: output_files() names them.
  void write_outputs(const std::string& dir, const std::string& error_message = {}) const;
  std::vector<std::string> output_files() const;

  // Tuning: the model the scene compiled, and one episode with these parameter values.
  std::shared_ptr<const world::Model> compiled_model() const;
  bool has_episode() const;
  // Boolean parameters take 0 or 1. With `seed`, the episode runs as under --seed SEED (tg.seed(),
  // math.random, the cameras' default noise seed); the run's own seed is restored after it.
  EpisodeResult run_episode(const std::vector<std::pair<std::string, double>>& params, double timeout_s,
                            std::optional<std::uint64_t> seed = std::nullopt);
  // A worker of this run's batches: the scene loaded again against compiled_model(), with the
  // run's seed, sets and budgets, confined, writing nothing. What tg.evaluate's threads and the
  // MPI ranks' workers run their episodes on. tg::Error without a compiled model or an episode.
  std::unique_ptr<Runtime> make_worker();

  const ParamSet& params() const { return params_; }
  const Trace& trace() const { return trace_; }
  const Metrics& metrics() const { return metrics_; }
  const RunOptions& options() const { return options_; }
  bool sandboxed() const;
  // The code the scene gave os.exit, once it called it (the run then ended like an error).
  std::optional<int> exit_code() const;
  double wall_time_s() const;

  // Used by the bindings.
  struct Impl;
  Impl& impl() { return *impl_; }
  ParamSet& params_mut() { return params_; }
  Trace& trace_mut() { return trace_; }
  Metrics& metrics_mut() { return metrics_; }

 private:
  void protected_call(int nargs, const std::string& what);
  std::string memory_message();
  RunOptions options_;
  ParamSet params_;
  Trace trace_;
  Metrics metrics_;
  std::unique_ptr<Impl> impl_;
  lua_State* L_ = nullptr;
  double start_time_ = 0.0;
};

// Resolves a data path as the Lua API does: absolute as given; else relative to the working
// directory, then to the scene's folder, then to the project root. tg::Error listing the
// places it looked when none exists.
std::string resolve_data_path(const std::string& path, const std::string& scene_dir, const std::string& root);

}  // namespace tg::script
