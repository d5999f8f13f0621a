#include "twin/twin.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"
#include "twin/watchdog.h"

namespace tg::twin {

// ---- RenderDevice ----

std::shared_ptr<RenderDevice> RenderDevice::create(std::string* why) {
  auto d = std::shared_ptr<RenderDevice>(new RenderDevice());
  d->gl_ = render::GlContext::create(why);
  if (!d->gl_) return nullptr;
  d->renderer_ = std::make_unique<render::Renderer>(*d->gl_);
  return d;
}

SceneSnapshot& RenderDevice::snapshot(const std::shared_ptr<const world::Model>& model) {
  for (auto& s : snapshots_)
    if (&s->model() == model.get()) return *s;
  snapshots_.push_back(std::make_unique<SceneSnapshot>(model));
  return *snapshots_.back();
}

// ---- cameras ----

int mount_link(const world::Model& model, const sensors::CameraSpec& spec) {
  return spec.link.empty() ? -1 : model.link_index(spec.link);
}

Pose camera_pose(const sensors::CameraSpec& spec, int link, const world::State& s) {
  return link < 0 ? spec.X_MC : s.link_pose(link) * spec.X_MC;
}

// ---- perception ----

void validate(const PerceptionSetup& setup) {
  perception::validate(setup.params);
  if (!(setup.background_frames >= 1 && setup.background_frames <= 1000))
    throw Error("perception: background_frames must be 1..1000, got " + std::to_string(setup.background_frames));
}

PerceptionUnit::PerceptionUnit(std::vector<std::shared_ptr<sensors::Camera>> cameras, const PerceptionSetup& setup)
    : cameras_(std::move(cameras)), setup_(setup), chain_(setup.params) {
  validate(setup);
  if (cameras_.empty()) throw Error("perception: needs a list of at least one camera");
  seen_.assign(cameras_.size(), 0);
  views_.resize(cameras_.size());
}

bool PerceptionUnit::fresh() const {
  for (std::size_t i = 0; i < cameras_.size(); ++i)
    if (cameras_[i]->frame_count() <= seen_[i]) return false;
  return true;
}

// ---- control ----

ControlChannel::ControlChannel(std::shared_ptr<const world::Model> model, const control::ControllerParams& params)
    : model_(std::move(model)),
      controller_(model_->tree, model_->q_lower, model_->q_upper, model_->qd_max, params),
      proximity_(model_),
      u_(VecX::Zero(model_->dof())) {
  inputs_.reserve(64);
}

void ControlChannel::measure(world::State& s, std::span<const geometry::Volume> obstacles) {
  ScopedStage stage(s.timings(), Stage::Distance);
  inputs_.clear();
  if (obstacles.empty()) return;
  proximity_.update_links(s.kinematics());
  proximity_.nearest_obstacles(obstacles, std::numeric_limits<double>::infinity(), distances_);
  // The distance query's normal points from the obstacle's side to the link's; the avoidance
  // task wants the direction away from the obstacle.
  for (const auto& d : distances_)
    if (d.obstacle >= 0)
      inputs_.push_back({d.link, d.result.distance, d.result.point_a, d.result.point_b, -d.result.normal, d.obstacle});
}

const VecX& ControlChannel::control(world::State& s, int delay, const SafetyInputs& safety) {
  if (&s.model() != model_.get()) throw Error("controller: the simulation belongs to another model");
  if (delay < 0 || delay > 10000) throw Error("controller: delay must be between 0 and 10000 cycles");
  const std::vector<control::AvoidInput>* used = &inputs_;
  if (delay > 0) {
    if (ring_.size() != static_cast<std::size_t>(delay) + 1) {
      ring_.assign(static_cast<std::size_t>(delay) + 1, {});
      for (auto& r : ring_) r.reserve(64);
      ring_head_ = 0;
    }
    ring_[ring_head_] = inputs_;  // capacity reused
    ring_head_ = (ring_head_ + 1) % ring_.size();
    used = &ring_[ring_head_];  // the oldest entry: `delay` cycles ago
  }
  {
    ScopedStage stage(s.timings(), Stage::Control);
    u_ = controller_.update(s.time(), s.q(), s.kinematics(), *used);
  }
  if (safety_) {
    ScopedStage stage(s.timings(), Stage::Safety);
    safety_->apply(s.time(), model_->settings.dt(), model_->tree, s.kinematics(), *used, safety.obstacle_speeds, safety.health,
                   safety.extra_latency_s, u_, controller_.damper_given_way());
  }
  s.command(u_);
  return u_;
}

void ControlChannel::set_safety(std::optional<control::SsmParams> params) {
  if (!params) {
    safety_.reset();
    return;
  }
  std::vector<control::SsmRobot> robots;
  for (std::size_t r = 0; r < model_->robots.size(); ++r) {
    const world::RobotInstance& R = model_->robots[r];
    robots.push_back({R.name, R.q_offset, R.robot.dof(), world::moving_links(*model_, static_cast<int>(r))});
  }
  safety_ = std::make_unique<control::SpeedSeparationMonitor>(*params, std::move(robots), model_->dof());
}

void validate(const ControlSetup& setup) {
  if (setup.delay < 0 || setup.delay > 10000) throw Error("controller: delay must be between 0 and 10000 cycles");
  if (setup.source == ControlSetup::Source::Perceived && !setup.perception)
    throw Error("controller: obstacles from perception need a tg.perception of this simulation");
}

// ---- Twin ----

Twin::Twin(std::shared_ptr<const world::Model> model)
    : model_(std::move(model)), state_(std::make_shared<world::State>(model_)), robot_(model_) {}

Twin::~Twin() = default;

void Twin::set_device(std::shared_ptr<RenderDevice> device) { device_ = std::move(device); }

const Watchdog* Twin::watchdog(const PerceptionUnit& unit) const {
  for (std::size_t i = 0; i < perception_.size(); ++i)
    if (perception_[i].get() == &unit) return watchdogs_[i].get();
  return nullptr;
}

bool Twin::has_camera(const sensors::Camera& camera) const {
  for (const auto& c : cameras_)
    if (c.get() == &camera) return true;
  return false;
}

void Twin::attach_camera(const std::shared_ptr<sensors::Camera>& camera) {
  const int link = mount_link(*model_, camera->spec());  // an unknown link fails here
  if (has_camera(*camera)) return;
  if (!device_) throw Error("rendering is not available for this simulation");
  cameras_.push_back(camera);
  camera_links_.push_back(link);
  if (camera->due(state_->time())) capture(*camera);
}

Pose Twin::camera_pose(const sensors::Camera& camera) const {
  return twin::camera_pose(camera.spec(), mount_link(*model_, camera.spec()), *state_);
}

void Twin::capture(sensors::Camera& camera) {
  if (!device_) throw Error("rendering is not available for this simulation");
  ScopedStage stage(state_->timings(), Stage::Sense);
  camera.capture(device_->renderer(), device_->snapshot(model_).posed(*state_), camera_pose(camera), state_->time());
}

bool Twin::sense(bool all) {
  due_.clear();
  due_poses_.clear();
  for (std::size_t i = 0; i < cameras_.size(); ++i) {
    if (!(all || cameras_[i]->due(state_->time()))) continue;
    due_.push_back(cameras_[i].get());
    due_poses_.push_back(twin::camera_pose(cameras_[i]->spec(), camera_links_[i], *state_));
  }
  if (due_.empty()) return false;
  ScopedStage stage(state_->timings(), Stage::Sense);
  sensors::capture_set(device_->renderer(), device_->snapshot(model_).posed(*state_), due_, due_poses_, state_->time());
  return true;
}

void Twin::sense_and_perceive(bool all) {
  if (!cameras_.empty()) sense(all);
  // A perception unit runs on the frame set that completes its cameras; its watchdog then
  // judges how old and how usable the data is.
  for (std::size_t i = 0; i < perception_.size(); ++i) {
    PerceptionUnit& u = *perception_[i];
    if (u.fresh()) perceive(u);
    watchdogs_[i]->update(state_->time(), u);
  }
}

std::shared_ptr<PerceptionUnit> Twin::attach_perception(std::vector<std::shared_ptr<sensors::Camera>> cameras,
                                                       const PerceptionSetup& setup) {
  auto unit = std::make_shared<PerceptionUnit>(std::move(cameras), setup);  // validates
  for (int p : setup.hidden_props)
    if (p < 0 || p >= static_cast<int>(model_->props.size())) throw Error("perception: hidden prop index out of range");
  if (!device_) throw Error("rendering is not available for this simulation");
  for (const auto& c : unit->cameras_) mount_link(*model_, c->spec());  // unknown links fail before any rendering
  // Background frames: the cell with the robots and the humans hidden (and the props to be
  // perceived), through each camera's noise model on a separate random stream, so that the
  // camera's own frames are unchanged.
  const render::Snapshot& empty = device_->snapshot(model_).posed_without_movers(*state_, setup.hidden_props);
  perception::Perception& chain = unit->chain_;
  chain.begin_background(static_cast<int>(unit->cameras_.size()));
  render::Frame f;
  for (std::size_t i = 0; i < unit->cameras_.size(); ++i) {
    const sensors::CameraSpec& spec = unit->cameras_[i]->spec();
    sensors::DepthNoiseCache cache;
    std::mt19937_64 rng(spec.seed ^ 0x6b67726f756e64ull);
    const Pose X_WC = camera_pose(*unit->cameras_[i]);
    for (int k = 0; k < setup.background_frames; ++k) {
      device_->renderer().render(empty, spec.K, X_WC, f, render::Images::Depth);
      sensors::apply_depth_noise(f, spec.K, spec.noise, rng, cache);
      perception::DepthView v{{spec.K.width, spec.K.height, spec.K.fx, spec.K.fy, spec.K.cx, spec.K.cy, X_WC}, f.depth.data()};
      chain.learn_background(static_cast<int>(i), v);
    }
  }
  // Attached together, the cameras that are due render now as one frame set.
  for (const auto& c : unit->cameras_)
    if (!has_camera(*c)) {
      cameras_.push_back(c);
      camera_links_.push_back(mount_link(*model_, c->spec()));
    }
  sense(false);
  // Those frames are older than the chain: it starts with the next frame set.
  for (std::size_t i = 0; i < unit->cameras_.size(); ++i) unit->seen_[i] = unit->cameras_[i]->frame_count();
  perception_.push_back(unit);
  watchdogs_.push_back(std::make_unique<Watchdog>(*unit));
  return unit;
}

namespace {

// The perceive and volumes stages of one unit on its cameras' latest frames.
void run_perception(PerceptionUnit& u, world::Proximity& robot, world::State& s,
                    std::vector<perception::DepthView>& views, std::vector<long long>& seen) {
  for (std::size_t i = 0; i < u.cameras().size(); ++i) {
    const sensors::Camera& c = *u.cameras()[i];
    if (c.frame_count() == 0) throw Error("perception: camera " + std::to_string(i + 1) + " has no frame yet");
    const render::Intrinsics& K = c.spec().K;
    views[i].camera = {K.width, K.height, K.fx, K.fy, K.cx, K.cy, c.last_pose()};
    views[i].depth = c.frame().depth.data();
    views[i].stamp = c.stamp();  // when the delivered frame was captured (late and frozen frames are old)
    seen[i] = c.frame_count();
  }
  {
    ScopedStage stage(s.timings(), Stage::Perceive);
    robot.update_links(s.kinematics());
    u.chain().update_clusters(views, robot.world_volumes());
  }
  ScopedStage stage(s.timings(), Stage::Volumes);
  u.chain().update_volumes();
}

}  // namespace

void Twin::perceive(PerceptionUnit& unit) {
  run_perception(unit, robot_, *state_, unit.views_, unit.seen_);
  ++unit.updates_;
}

void Twin::attach_controller(std::shared_ptr<ControlChannel> channel, const ControlSetup& setup) {
  validate(setup);
  if (channel && &channel->model() != model_.get()) throw Error("controller: the simulation belongs to another model");
  if (setup.perception && std::find(perception_.begin(), perception_.end(), setup.perception) == perception_.end())
    throw Error("controller: that perception belongs to another simulation");
  if (channel && channel != channel_) {
    channel->reset_delay();
    channel->reset_safety();
  }
  channel_ = std::move(channel);
  control_ = setup;
}

void Twin::set_obstacles(std::span<const geometry::Volume> obstacles) { known_.assign(obstacles.begin(), obstacles.end()); }

std::span<const geometry::Volume> Twin::obstacles() const {
  switch (control_.source) {
    case ControlSetup::Source::Known: return known_;
    case ControlSetup::Source::Perceived: return control_.perception->chain().obstacles();
    case ControlSetup::Source::None: break;
  }
  return {};
}

void Twin::attach_recorder(std::shared_ptr<Recorder> recorder) {
  if (std::find(recorders_.begin(), recorders_.end(), recorder) == recorders_.end()) recorders_.push_back(std::move(recorder));
}

void Twin::begin_episode(long long steps) {
  for (const auto& r : recorders_) r->begin(*this, steps);
}

void Twin::detach_recorder(const Recorder* recorder) {
  std::erase_if(recorders_, [&](const auto& r) { return r.get() == recorder; });
}

bool step(const world::Model& model, Twin& d, StepHooks* hooks) {
  TG_ASSERT(&model == d.model_.get(), "twin::step: the data belongs to another model");
  world::State& s = *d.state_;
  // sense, perceive, volumes
  d.sense_and_perceive(false);
  // distance, control
  if (d.channel_) {
    d.channel_->measure(s, d.obstacles());
    if (d.control_.source == ControlSetup::Source::Perceived) {
      // The safety stage takes the perception's own view of itself.
      const PerceptionUnit& u = *d.control_.perception;
      const Watchdog* w = d.watchdog(u);
      d.safety_inputs_.obstacle_speeds = u.chain().obstacle_speeds();
      d.safety_inputs_.health = w ? w->health() : control::PerceptionHealth::Fresh;
      d.safety_inputs_.extra_latency_s = w ? w->extra_latency_s() : 0.0;
    }
    d.channel_->control(s, d.control_.delay, d.safety_inputs_);
  }
  // record
  if (!d.recorders_.empty()) {
    ScopedStage stage(s.timings(), Stage::Record);
    for (const auto& r : d.recorders_) r->record(d);
  }
  // script
  if (hooks) {
    bool go = true;
    {
      ExclusiveStage stage(s.timings(), Stage::Script);
      go = hooks->script(d);
    }
    if (!go) return false;
  }
  // act
  s.step();
  // view
  if (d.view_ && d.view_->active() && d.device_) {
    ScopedStage stage(s.timings(), Stage::View);
    d.view_->record(*d.device_, d.model_, s);
  }
  return true;
}

}  // namespace tg::twin
