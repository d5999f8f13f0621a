#pragma once
// The twin's step (DESIGN.md): one simulation (a world::State over the shared, immutable
// world::Model) and what is attached to it — cameras, the perception chain, a controller, the
// view of the run — stepped by one function, step(model, data), whose stages each time
// themselves into the State:
//
//   sense     the attached cameras that are due at t render one frame set (EGL)
//   perceive  a new complete frame set: background, cloud, self-filter, clustering
//   volumes   clusters -> tracked KCCD volumes (Algorithm 1)
//   distance  robot link volumes vs the obstacles -> avoidance inputs
//   control   tasks, stacked weighted Jacobians, damped pinv -> u
//   safety    speed and separation monitoring (ISO/TS 15066 S_p) of an attached monitor:
//             u scaled per robot, or a protective stop (control/ssm.h)
//   record    the cycle sampled for metrics (state at t, command u), by an observer
//   script    the scene's own reaction (a Lua callback), timed on its own
//   act       u to the joints, one physics step: t -> t + dt
//   view      --frames / --video images of the new state
//
// Everything attached is this simulation's configuration, set up before it steps; the world
// Model is what simulations share (threads, GA). Buffers are reused step after step.
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "control/controller.h"
#include "control/health.h"
#include "control/ssm.h"
#include "perception/pipeline.h"
#include "render/gl_context.h"
#include "render/renderer.h"
#include "sensors/camera.h"
#include "twin/snapshot.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg::twin {

// A GL context and its renderer, shared by the simulations of one thread, with the render
// snapshot of each model they draw.
class RenderDevice {
 public:
  // nullptr with one sentence in *why when there is no EGL display or GL context.
  static std::shared_ptr<RenderDevice> create(std::string* why);
  render::Renderer& renderer() { return *renderer_; }
  const render::GlContext& context() const { return *gl_; }
  // The snapshot of a model (made on first use, kept with the model alive).
  SceneSnapshot& snapshot(const std::shared_ptr<const world::Model>& model);

 private:
  std::unique_ptr<render::GlContext> gl_;
  std::unique_ptr<render::Renderer> renderer_;
  std::vector<std::unique_ptr<SceneSnapshot>> snapshots_;
};

// The tree link a camera is mounted on in a model (-1: fixed in the world); tg::Error listing
// close names for an unknown link.
int mount_link(const world::Model& model, const sensors::CameraSpec& spec);
Pose camera_pose(const sensors::CameraSpec& spec, int link, const world::State& s);

// The perception chain on a set of cameras of one simulation (tg.perception).
struct PerceptionSetup {
  perception::PerceptionParams params;
  int background_frames = 10;     // noisy frames of the empty cell per camera
  std::vector<int> hidden_props;  // props left out of the background (objects to perceive)
};
void validate(const PerceptionSetup& setup);

class PerceptionUnit {
 public:
  PerceptionUnit(std::vector<std::shared_ptr<sensors::Camera>> cameras, const PerceptionSetup& setup);
  perception::Perception& chain() { return chain_; }
  const perception::Perception& chain() const { return chain_; }
  const std::vector<std::shared_ptr<sensors::Camera>>& cameras() const { return cameras_; }
  long long updates() const { return updates_; }
  // Every camera has a frame newer than the last frame set perceived.
  bool fresh() const;

 private:
  friend class Twin;
  std::vector<std::shared_ptr<sensors::Camera>> cameras_;
  PerceptionSetup setup_;
  perception::Perception chain_;
  std::vector<long long> seen_;
  std::vector<perception::DepthView> views_;
  long long updates_ = 0;
};

// What the safety stage is told each cycle besides the distances: the measured speed of each
// obstacle (indexed as the distance stage's obstacles; empty or NaN: unknown), the perception's
// health and a latency beyond the monitor's reaction time (a late sensor). The span is not
// owned: whoever sets it keeps the speeds alive while the simulation steps.
struct SafetyInputs {
  std::span<const double> obstacle_speeds;
  control::PerceptionHealth health = control::PerceptionHealth::Fresh;
  double extra_latency_s = 0.0;
};

// The distance stage of one controller and its inputs: the nearest obstacle of every link
// volume as the avoidance tasks take it, optionally `delay` cycles late (a sensor pipeline's
// latency). Buffers and the delay ring are reused cycle after cycle; it drives one simulation at
// a time (attaching it to one resets the ring).
class ControlChannel {
 public:
  ControlChannel(std::shared_ptr<const world::Model> model, const control::ControllerParams& params);
  control::Controller& controller() { return controller_; }
  const control::Controller& controller() const { return controller_; }
  const world::Model& model() const { return *model_; }

  // Distances from the state's links to the obstacles (an empty set clears the inputs), timed
  // as the distance stage.
  void measure(world::State& s, std::span<const geometry::Volume> obstacles);
  // One control cycle on the inputs of `delay` cycles ago (0: this cycle's), then the safety
  // monitor (when set, timed as the safety stage) on the same inputs; commands the state.
  const VecX& control(world::State& s, int delay = 0, const SafetyInputs& safety = {});
  const std::vector<control::AvoidInput>& inputs() const { return inputs_; }
  // Forgets the delayed inputs (a new simulation starts without a past).
  void reset_delay() { ring_.clear(); }
  const VecX& u() const { return u_; }

  // The speed and separation monitor after the controller (nullopt: none), made for this
  // model's robots and their moving links; tg::Error for invalid parameters.
  void set_safety(std::optional<control::SsmParams> params);
  const control::SpeedSeparationMonitor* safety() const { return safety_.get(); }
  control::SpeedSeparationMonitor* safety() { return safety_.get(); }
  // A new episode for the monitor (every robot free, counters at 0).
  void reset_safety() {
    if (safety_) safety_->reset();
  }

 private:
  std::shared_ptr<const world::Model> model_;
  control::Controller controller_;
  world::Proximity proximity_;
  std::vector<world::ObstacleDistance> distances_;
  std::vector<control::AvoidInput> inputs_;
  std::vector<std::vector<control::AvoidInput>> ring_;
  std::size_t ring_head_ = 0;
  VecX u_;
  std::unique_ptr<control::SpeedSeparationMonitor> safety_;
};

// Where an attached controller's obstacles come from each cycle.
struct ControlSetup {
  enum class Source { None, Known, Perceived } source = Source::None;
  std::shared_ptr<PerceptionUnit> perception;  // Source::Perceived
  int delay = 0;                               // cycles of sensor latency (0..10000)
};
void validate(const ControlSetup& setup);

// Screenshots, frame sequences and the video of a run: one view, shared by its simulations.
class ViewRecorder {
 public:
  ViewRecorder();
  void set_view(const render::Intrinsics& K, const Pose& X_WC);
  const render::Intrinsics& view_K() const { return K_; }
  const Pose& view_pose() const { return X_WC_; }
  // A numbered PNG every `every` steps into `dir` (frame_000000.png, ...).
  void frames(const std::string& dir, int every);
  // A video of the run: a frame every `every` steps (0: a real-time 30 fps video). After
  // force_video (the command line's --video), the path stays the forced one.
  void video(const std::string& path, int every);
  void force_video(const std::string& path);
  // Finishes the video now: "PATH (N frames)" (or "" when none was written); no frames after it.
  std::string stop_video();
  long long video_frames() const;
  long long frames_written() const { return frames_written_; }  // --frames PNGs so far
  // At the end of a run: the note of the video, finished now or earlier, or "" for none.
  std::string finish();
  bool active() const { return (every_ > 0 && !dir_.empty()) || (!video_path_.empty() && !video_done_); }
  // The view stage of a step: the images due at the state's step count.
  void record(RenderDevice& device, const std::shared_ptr<const world::Model>& model, const world::State& s);
  // One PNG of the state from the view (with the time and the nearest human when `overlay`).
  void screenshot(RenderDevice& device, const std::shared_ptr<const world::Model>& model, const world::State& s,
                  const std::string& path, bool overlay);
  // Draws the state from (K, X_WC) into `frame`, with the overlay when asked.
  void draw(RenderDevice& device, const std::shared_ptr<const world::Model>& model, const world::State& s,
            const render::Intrinsics& K, const Pose& X_WC, bool overlay, render::Frame& frame);

 private:
  void overlay(const world::State& s, render::Frame& f);
  render::Intrinsics K_;
  Pose X_WC_ = Pose::Identity();
  std::string dir_;
  int every_ = 0;
  long long frames_written_ = 0;
  std::string video_path_;
  int video_every_ = 0;
  bool video_done_ = false, video_forced_ = false;
  std::string video_note_;
  struct Video;
  std::shared_ptr<Video> writer_;
  render::Frame frame_;
  std::unique_ptr<world::Proximity> proximity_;
  const world::Model* proximity_model_ = nullptr;
};
// The default view of the cell: three-quarter, from the front left, 960 x 720, 50 degrees.
render::Intrinsics default_view_intrinsics();
const Pose& default_view_pose();
Pose look_at(const Vec3& eye, const Vec3& target);

class Twin;
class Watchdog;  // twin/watchdog.h

// The record stage: an observer of each cycle after control and before act (the state at t and
// the command chosen for it), e.g. the metrics of engine/tuning.
struct Recorder {
  virtual ~Recorder() = default;
  virtual void record(const Twin& data) = 0;
  // An episode of `steps` steps begins: room for what it will record.
  virtual void begin(const Twin&, long long /*steps*/) {}
};

// The script stage: the scene's own reaction to each step; false ends the run before the
// step's act. Its time excludes the stages it runs itself (a ctl:update inside it, say).
struct StepHooks {
  virtual ~StepHooks() = default;
  virtual bool script(Twin& data) = 0;
};

class Twin {
 public:
  explicit Twin(std::shared_ptr<const world::Model> model);
  ~Twin();

  const world::Model& model() const { return *model_; }
  const std::shared_ptr<const world::Model>& model_ptr() const { return model_; }
  world::State& state() { return *state_; }
  const world::State& state() const { return *state_; }
  const std::shared_ptr<world::State>& state_ptr() const { return state_; }

  // --- sense
  void set_device(std::shared_ptr<RenderDevice> device);
  RenderDevice* device() const { return device_.get(); }
  // Attaches a camera (no-op when it is attached already) and renders it now when a frame is
  // due. tg::Error for an unknown mount link or without a render device.
  void attach_camera(const std::shared_ptr<sensors::Camera>& camera);
  bool has_camera(const sensors::Camera& camera) const;
  const std::vector<std::shared_ptr<sensors::Camera>>& cameras() const { return cameras_; }
  // The sense stage by hand: the due cameras (every attached one when `all`) as one frame set.
  bool sense(bool all);
  // The sense stage, then the perceive and volumes stages of every perception whose cameras all
  // have a frame newer than the last it perceived (what a step does first).
  void sense_and_perceive(bool all);
  // One camera now, attached or not.
  void capture(sensors::Camera& camera);
  Pose camera_pose(const sensors::Camera& camera) const;

  // --- perceive, volumes: learns the background now (the cell with the robots and humans
  // hidden, through each camera's noise model) and attaches the cameras.
  std::shared_ptr<PerceptionUnit> attach_perception(std::vector<std::shared_ptr<sensors::Camera>> cameras,
                                                    const PerceptionSetup& setup);
  // The chain now on the cameras' latest frames (both stages, timed).
  void perceive(PerceptionUnit& unit);
  // The watchdog of an attached perception unit (updated every step after the perceive stage;
  // its verdict, the tracked obstacles' speeds and the extra latency feed the safety stage of a
  // controller that takes its obstacles from that unit), or nullptr for another unit.
  const Watchdog* watchdog(const PerceptionUnit& unit) const;

  // --- distance, control
  void attach_controller(std::shared_ptr<ControlChannel> channel, const ControlSetup& setup);
  ControlChannel* controller() const { return channel_.get(); }
  const std::shared_ptr<ControlChannel>& controller_ptr() const { return channel_; }
  const ControlSetup& control_setup() const { return control_; }
  const std::vector<geometry::Volume>& known_obstacles() const { return known_; }
  // Source::Known: the obstacles of every following cycle (copied; reusing capacity).
  void set_obstacles(std::span<const geometry::Volume> obstacles);
  // The obstacles the controller sees this cycle, and the perception they come from (or null).
  std::span<const geometry::Volume> obstacles() const;
  const PerceptionUnit* perception_source() const { return control_.perception.get(); }
  // What the step's safety stage is told besides the distances (the default: no speeds, Fresh,
  // no extra latency); the speeds' storage must outlive the steps.
  void set_safety_inputs(const SafetyInputs& inputs) { safety_inputs_ = inputs; }
  const SafetyInputs& safety_inputs() const { return safety_inputs_; }

  // --- record
  void attach_recorder(std::shared_ptr<Recorder> recorder);
  void detach_recorder(const Recorder* recorder);
  // Tells the recorders that an episode of `steps` steps begins.
  void begin_episode(long long steps);

  // --- view
  void set_view_recorder(std::shared_ptr<ViewRecorder> view) { view_ = std::move(view); }
  ViewRecorder* view_recorder() const { return view_.get(); }

 private:
  friend bool step(const world::Model& model, Twin& data, StepHooks* hooks);
  std::shared_ptr<const world::Model> model_;
  std::shared_ptr<world::State> state_;
  std::shared_ptr<RenderDevice> device_;
  std::vector<std::shared_ptr<sensors::Camera>> cameras_;
  std::vector<int> camera_links_;
  std::vector<sensors::Camera*> due_;  // scratch of a frame set
  std::vector<Pose> due_poses_;
  std::vector<std::shared_ptr<PerceptionUnit>> perception_;
  std::vector<std::unique_ptr<Watchdog>> watchdogs_;  // one per perception unit
  std::shared_ptr<ControlChannel> channel_;
  ControlSetup control_;
  SafetyInputs safety_inputs_;
  std::vector<geometry::Volume> known_;
  std::vector<std::shared_ptr<Recorder>> recorders_;
  std::shared_ptr<ViewRecorder> view_;
  world::Proximity robot_;  // link volumes for the self-filter
};

// One step of the twin: the stages above, in that order, each timed into data.state().timings().
// Returns false when the script hook ended the run (the step then did not act).
bool step(const world::Model& model, Twin& data, StepHooks* hooks = nullptr);

}  // namespace tg::twin
