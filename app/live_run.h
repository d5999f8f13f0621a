#pragma once
// The dashboard's live run (twinguard serve): the scene's episode (tg.episode) stepped on a
// thread of its own, paced to k x real time, with pause, step, reset and speed controls, and
// what a browser shows of it: the rendered cell, a camera's depth image and the series of
// trace.csv (true and controller distances, avoidance weights, tracking errors), sampled into a
// fixed ring.
//
// Parameters come from the scene's table (tg.param). A change applies in one of three ways,
// and the answer says which:
//   live     a parameter with `live = {"task.kp", ...}`: the running controller's tasks get the
//            value at the next step (no restart);
//   restart  another tunable parameter (tune = true): the episode starts again with it;
//   reload   any other parameter (the scene's layout: durations, people, cameras): the scene is
//            loaded again with it as --set, and the episode starts again.
// Every client sees this one run; the last change wins.
#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "script/runtime.h"
#include "tuning/episode.h"

namespace tg::twin {
class RenderDevice;
}

namespace tg::app {

using json_holder = nlohmann::json;

// A request the dashboard refuses (HTTP 400): what was wrong, in words.
class BadRequest : public Error {
 public:
  using Error::Error;
};

struct LiveOptions {
  script::RunOptions run;  // scene, sets, seed and root; the run is always a tuning one
  int view_width = 640, view_height = 480;
  double view_fps = 15.0;    // cell images per wall-clock second, at most
  double camera_fps = 5.0;   // camera depth images per wall-clock second while a client asks for them
  double sample_hz = 50.0;   // series samples per simulated second
  double speed = 1.0;        // k x real time; 0: as fast as it goes
  bool paused = false;       // start paused
  bool loop = true;          // start the episode again when it ends
  bool render = true;        // draw the cell (false: series only, e.g. without EGL)
};

// The series one sample holds, at most.
constexpr int kMaxSeries = 16;

class LiveRun : private tuning::EpisodeObserver {
 public:
  explicit LiveRun(LiveOptions options);
  ~LiveRun() override;
  LiveRun(const LiveRun&) = delete;
  LiveRun& operator=(const LiveRun&) = delete;

  // Starts the episode thread and waits until the scene has loaded; tg::Error with the scene's
  // message when it does not (a bad --set, a script error, no tg.episode).
  void start();
  // Ends the episode and the thread (idempotent).
  void stop();

  // Controls: action "pause", "resume", "step" (seconds of simulated time, then paused again),
  // "reset" (the episode from its start), "speed" (k, 0..1000; 0 as fast as it goes), "loop"
  // (on). BadRequest for anything else or a value out of range.
  void control(const std::string& action, const nlohmann::json& args);
  // Changes parameters (name -> value as JSON: a number, boolean or string). All are checked
  // first (type, bounds, choices); BadRequest names the first bad one and nothing changes.
  // Returns {applied: live | restart | reload, names, ...}.
  nlohmann::json set_params(const nlohmann::json& values);

  // Snapshots, safe from any thread.
  nlohmann::json status() const;
  nlohmann::json params() const;          // declarations, current values and how each applies
  nlohmann::json params_export() const;   // {"parameters": tunable values, "sets": [...]}: params_file's format
  // Samples with id > since (at most `limit`, the newest), and the series' names.
  nlohmann::json samples(long long since, int limit = 4000) const;
  // The newest cell image (PNG) and its number; false when none was drawn yet.
  bool frame_png(std::vector<std::uint8_t>& out, long long* seq) const;
  // Camera `index`'s newest depth image as a false-colour PNG (asks for them for a few seconds);
  // BadRequest for an index the episode lacks, false when none is ready yet.
  bool camera_png(int index, std::vector<std::uint8_t>& out);
  // Blocks until a sample newer than `since` or a status change, or `timeout_s`; returns the
  // newest sample id. Returns at once after stop().
  long long wait_for_update(long long since, double timeout_s) const;
  long long newest_sample() const;

  // What a sweep started from the dashboard runs on: the scene and the --set values of the run
  // now (the command line's, the layout changes made since, and the tunable parameters' values
  // now, which the points not swept keep).
  script::RunOptions sweep_options() const;
  // The tunable parameters' values now (name -> value).
  std::vector<std::pair<std::string, double>> tune_values() const;
  bool stopped() const { return quit_.load(); }

 private:
  struct Decl {
    script::ParamDecl decl;
    script::ParamValue value;
  };
  struct Sample {
    long long id = 0;
    int episode = 0;
    double t = 0.0;
    int n = 0;
    std::array<double, kMaxSeries> v{};
  };
  struct Pending {
    std::string name;
    double value = 0.0;
    double requested_at = 0.0;
  };

  void thread_main();
  void load_scene();  // on the thread: a new runtime with the sets now
  void begin(twin::Twin& data, double duration_s) override;
  void after_step(twin::Twin& data) override;
  void apply_live(twin::Twin& data, std::unique_lock<std::mutex>& lock);
  void sample(twin::Twin& data);
  void draw(twin::Twin& data);
  void throw_if_interrupted(std::unique_lock<std::mutex>& lock);
  const Decl* find(const std::string& name) const;
  Decl* find(const std::string& name) {
    return const_cast<Decl*>(static_cast<const LiveRun*>(this)->find(name));
  }
  std::string kind_of(const Decl& d) const;

  LiveOptions options_;
  std::unique_ptr<script::Runtime> runtime_;  // the thread's own
  std::shared_ptr<twin::RenderDevice> device_;
  std::string render_why_;
  std::thread thread_;

  mutable std::mutex m_;
  mutable std::condition_variable cv_;
  std::atomic<bool> quit_{false};
  // Controls (under m_).
  bool paused_ = false, loop_ = true;
  double step_left_s_ = 0.0;
  double speed_ = 1.0;
  bool restart_ = false, reload_ = false;
  bool repace_ = false;  // the speed changed: pace from the next step
  std::vector<Pending> pending_;
  // The scene's parameters (under m_): the command line's sets and the layout changes since.
  std::vector<Decl> decls_;
  std::vector<std::pair<std::string, std::string>> layout_sets_;
  bool loaded_ = false;
  std::string load_error_;
  // What the run shows (under m_).
  std::string state_ = "loading";
  int episode_ = 0;
  double t_ = 0.0, duration_ = 0.0;
  double episode_wall0_ = 0.0;  // wall clock at the episode's first step
  double achieved_speed_ = 0.0, view_fps_ = 0.0;  // over the last wall-clock second
  nlohmann::json last_result_, last_change_;
  std::string error_;
  std::string render_status_ = "starting";  // "on", "off" or why not
  std::vector<std::string> names_;
  std::vector<Sample> ring_;
  long long next_id_ = 1;
  std::vector<std::uint8_t> frame_, frame_back_;
  long long frame_seq_ = 0;
  double frame_ms_ = 0.0;  // drawing + encoding the last cell image
  std::vector<std::uint8_t> camera_;
  int camera_index_ = 0;
  long long camera_seq_ = 0;
  double camera_wanted_until_ = 0.0;
  int cameras_ = 0;
  long long status_seq_ = 0;
  double applied_latency_max_ms_ = 0.0;  // changes to a controller that was running
  double setup_wait_max_ms_ = 0.0;       // changes that came while an episode was being set up
  long long frames_drawn_ = 0;
  // On the thread only: pacing and sampling.
  double pace_wall0_ = 0.0, pace_t0_ = 0.0;
  double next_sample_t_ = 0.0, next_frame_wall_ = 0.0, next_camera_wall_ = 0.0;
  std::vector<int> task_rows_;  // per series after the first two: the controller task
  // The running controller's task parameters as last read back from it (under m_).
  json_holder controller_;
  std::unique_ptr<struct LiveProbe> probe_;
};

}  // namespace tg::app
