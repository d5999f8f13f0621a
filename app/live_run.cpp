#include "live_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <malloc.h>

#include "core/clock.h"
#include "report/png.h"
#include "twin/twin.h"
#include "world/model.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg::app {

using nlohmann::json;

// What the episode thread keeps per episode to measure and draw it.
struct LiveProbe {
  std::shared_ptr<const world::Model> model;
  std::unique_ptr<world::Proximity> prox;
  std::vector<world::ObstacleDistance> nearest;
  twin::ViewRecorder view;
  render::Frame frame;
  std::vector<std::uint8_t> rgb;
  // The real-time window: the wall clock, simulated time and frames at its start.
  double window_wall = 0.0, window_t = 0.0;
  long long window_frames = 0;
};

namespace {

constexpr std::size_t kRing = 6000;  // samples kept: two minutes at 50 Hz
constexpr double kInf = std::numeric_limits<double>::infinity();

double finite_or_nan(double v) { return std::isfinite(v) ? v : std::numeric_limits<double>::quiet_NaN(); }

json value_json(const script::ParamValue& v) {
  if (const double* d = std::get_if<double>(&v)) return *d;
  if (const long long* i = std::get_if<long long>(&v)) return *i;
  if (const bool* b = std::get_if<bool>(&v)) return *b;
  return std::get<std::string>(v);
}

// The set that makes a parameter take `v` on the command line.
std::string set_text(const script::ParamValue& v) {
  if (const bool* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  return script::param_value_text(v);
}

// Depth (m) as a false-colour image: near warm, far cool, no measurement black.
void colour_depth(const render::Frame& f, std::vector<std::uint8_t>& rgb) {
  const std::size_t n = static_cast<std::size_t>(f.width) * static_cast<std::size_t>(f.height);
  rgb.assign(n * 3, 0);
  float lo = std::numeric_limits<float>::max(), hi = 0.0f;
  for (std::size_t i = 0; i < n && i < f.depth.size(); ++i)
    if (std::isfinite(f.depth[i]) && f.depth[i] > 0.0f) {
      lo = std::min(lo, f.depth[i]);
      hi = std::max(hi, f.depth[i]);
    }
  const float span = hi > lo ? hi - lo : 1.0f;
  for (std::size_t i = 0; i < n && i < f.depth.size(); ++i) {
    const float d = f.depth[i];
    if (!(std::isfinite(d) && d > 0.0f)) continue;
    const float u = (d - lo) / span;  // 0 near .. 1 far
    rgb[3 * i + 0] = static_cast<std::uint8_t>(255.0f * std::clamp(1.5f - 2.0f * u, 0.0f, 1.0f));
    rgb[3 * i + 1] = static_cast<std::uint8_t>(255.0f * std::clamp(1.0f - std::abs(2.0f * u - 1.0f), 0.0f, 1.0f));
    rgb[3 * i + 2] = static_cast<std::uint8_t>(255.0f * std::clamp(2.0f * u - 0.5f, 0.0f, 1.0f));
  }
}

// "task.kp" -> {"task", "kp"}.
std::pair<std::string, std::string> split_target(const std::string& target) {
  const std::size_t dot = target.rfind('.');
  return {target.substr(0, dot), target.substr(dot + 1)};
}

// `sets` with each name of `changes` given the new value (its earlier --set dropped).
void replace_sets(std::vector<std::string>& sets, const std::vector<std::pair<std::string, std::string>>& changes) {
  for (const auto& change : changes) {
    const std::string prefix = change.first + "=";
    std::erase_if(sets, [&prefix](const std::string& s) { return s.compare(0, prefix.size(), prefix) == 0; });
    sets.push_back(prefix + change.second);
  }
}

// Thrown out of a step to end the episode (caught as the episode's failure, then ignored).
constexpr const char* kRestarted = "live run: episode ended by the dashboard";

}  // namespace

LiveRun::LiveRun(LiveOptions options) : options_(std::move(options)) {
  paused_ = options_.paused;
  loop_ = options_.loop;
  speed_ = options_.speed;
  ring_.resize(kRing);
  probe_ = std::make_unique<LiveProbe>();
}

LiveRun::~LiveRun() { stop(); }

void LiveRun::start() {
  thread_ = std::thread([this] { thread_main(); });
  std::unique_lock<std::mutex> lock(m_);
  cv_.wait(lock, [this] { return loaded_; });
  if (!load_error_.empty()) {
    const std::string why = load_error_;
    lock.unlock();
    stop();
    throw Error(why);
  }
}

void LiveRun::stop() {
  {
    std::lock_guard<std::mutex> lock(m_);
    quit_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void LiveRun::load_scene() {
  script::RunOptions o = options_.run;
  o.tuning = true;
  o.campaign = false;
  o.out_dir.clear();
  o.stop_on_interrupt = false;
  std::vector<std::pair<std::string, std::string>> layout;
  {
    std::lock_guard<std::mutex> lock(m_);
    layout = layout_sets_;
  }
  replace_sets(o.sets, layout);
  if (runtime_) {
    runtime_.reset();
    device_.reset();
    ::malloc_trim(0);  // the old scene's memory back to the system (core/heap.h keeps it otherwise)
  }
  auto rt = std::make_unique<script::Runtime>(o);
  rt->run();
  if (!rt->has_episode())
    throw Error(o.scene_path + ": the scene registers no episode (tg.episode); twinguard serve runs a scene's episode, "
                "as scenes/step_pole.lua and scenes/coexistence.lua do");
  std::vector<Decl> decls;
  for (const script::ResolvedParam& p : rt->params().resolved()) decls.push_back({p.decl, p.value});
  if (options_.render) {
    try {
      device_ = rt->render_device();
    } catch (const Error& e) {
      render_why_ = e.what();
    }
  }
  runtime_ = std::move(rt);
  std::lock_guard<std::mutex> lock(m_);
  render_status_ = device_ ? "on" : (options_.render ? render_why_ : "off");
  // Values changed in the dashboard survive a reload (the restart kind are not --sets).
  for (Decl& d : decls)
    for (const Decl& old : decls_)
      if (old.decl.name == d.decl.name && old.decl.tune && d.decl.tune) d.value = old.value;
  decls_ = std::move(decls);
}

void LiveRun::thread_main() {
  tuning::set_thread_observer(this);
  bool first = true;
  while (!quit_) {
    bool load = first;
    {
      std::lock_guard<std::mutex> lock(m_);
      if (reload_) load = true;
      reload_ = false;
      restart_ = false;
      if (load) state_ = "loading";
    }
    if (load) {
      std::string why;
      try {
        load_scene();
      } catch (const std::exception& e) {
        why = e.what();
      }
      std::unique_lock<std::mutex> lock(m_);
      if (first) {
        first = false;
        loaded_ = true;
        load_error_ = why;
        cv_.notify_all();
        if (!why.empty()) return;
      }
      if (!why.empty()) {
        runtime_.reset();
        state_ = "failed";
        error_ = why;
        ++status_seq_;
        cv_.notify_all();
        cv_.wait(lock, [this] { return quit_ || reload_; });
        continue;
      }
      error_.clear();
    }
    const std::vector<std::pair<std::string, double>> params = tune_values();
    {
      std::lock_guard<std::mutex> lock(m_);
      ++episode_;
      t_ = 0.0;
      state_ = paused_ ? "paused" : "running";
      ++status_seq_;
    }
    cv_.notify_all();
    const script::EpisodeResult r = runtime_->run_episode(params, 1e9);
    std::unique_lock<std::mutex> lock(m_);
    if (quit_) break;
    if (restart_ || reload_) continue;  // ended by a request: the next one starts
    json values = json::object();
    for (const auto& [k, v] : r.values) values[k] = finite_or_nan(v);
    json groups = json::object();
    for (const auto& [g, items] : r.groups)
      for (const auto& [k, v] : items) groups[g][k] = finite_or_nan(v);
    last_result_ = {{"episode", episode_}, {"f", finite_or_nan(r.f)}, {"failure", r.failure}, {"values", values},
                    {"groups", groups}, {"wall_s", r.wall_s}, {"sim_s", t_}};
    state_ = r.failure.empty() ? "finished" : "failed";
    error_ = r.failure;
    ++status_seq_;
    cv_.notify_all();
    if (loop_ && r.failure.empty()) {
      // A second on the finished episode, then the next one (a change or a reset starts it at once).
      cv_.wait_for(lock, std::chrono::seconds(1), [this] { return quit_ || restart_ || reload_; });
    } else {
      cv_.wait(lock, [this] { return quit_ || restart_ || reload_ || (loop_ && error_.empty()); });
    }
  }
  tuning::set_thread_observer(nullptr);
  std::lock_guard<std::mutex> lock(m_);
  state_ = "stopped";
  runtime_.reset();
  device_.reset();
}

void LiveRun::begin(twin::Twin& data, double duration_s) {
  LiveProbe& p = *probe_;
  if (p.model != data.model_ptr()) {
    p.model = data.model_ptr();
    p.prox = std::make_unique<world::Proximity>(p.model);
  }
  std::vector<std::string> names = {"true_distance_m", "controller_distance_m"};
  task_rows_.clear();
  if (const twin::ControlChannel* ch = data.controller()) {
    const control::Controller& c = ch->controller();
    for (int i = 0; i < c.task_count() && static_cast<int>(names.size()) < kMaxSeries; ++i) {
      names.push_back(c.is_avoidance(i) ? "weight_" + c.task_name(i) : "error_" + c.task_name(i) + "_m");
      task_rows_.push_back(i);
    }
  }
  const double now = now_seconds();
  std::lock_guard<std::mutex> lock(m_);
  names_ = std::move(names);
  duration_ = duration_s;
  cameras_ = static_cast<int>(data.cameras().size());
  episode_wall0_ = now;
  pace_wall0_ = now;
  pace_t0_ = data.state().time();
  next_sample_t_ = data.state().time();
  next_frame_wall_ = 0.0;
  p.window_wall = now;
  p.window_t = data.state().time();
  p.window_frames = frames_drawn_;
  // A restart or reload asked for by a parameter change has reached the controller now.
  if (last_change_.is_object() && last_change_.value("pending", false)) {
    const double ms = (now - last_change_.value("requested_at", now)) * 1e3;
    last_change_["pending"] = false;
    last_change_["latency_ms"] = ms;
    last_change_["episode"] = episode_;
  }
  ++status_seq_;
  cv_.notify_all();
}

void LiveRun::throw_if_interrupted(std::unique_lock<std::mutex>&) {
  if (quit_ || restart_ || reload_) throw Error(kRestarted);
}

void LiveRun::apply_live(twin::Twin& data, std::unique_lock<std::mutex>&) {
  if (pending_.empty()) return;
  const double now = now_seconds();
  twin::ControlChannel* ch = data.controller();
  std::string failure;
  for (const Pending& p : pending_) {
    const Decl* d = find(p.name);
    if (!d) continue;
    for (const std::string& target : d->decl.live) {
      const auto [task, field] = split_target(target);
      if (!ch) {
        failure = "this episode has no controller attached";
        break;
      }
      try {
        ch->controller().set_parameter(task, field, p.value);
      } catch (const Error& e) {
        failure = p.name + " -> " + target + ": " + e.what();
      }
    }
  }
  const double requested = pending_.back().requested_at;
  pending_.clear();
  const double ms = (now - requested) * 1e3;
  if (!failure.empty()) {
    // The running controller took not all of it: the episode starts again with the values.
    last_change_["applied"] = "restart";
    last_change_["note"] = "the running episode could not take it (" + failure + "), so it starts again";
    last_change_["pending"] = true;
    restart_ = true;
  } else {
    last_change_["pending"] = false;
    last_change_["latency_ms"] = ms;
    last_change_["at_t"] = data.state().time();
    // A change sent while the next episode was being set up (its cameras learning the
    // background, say) waits for its controller to exist: counted apart from the latency of a
    // change to a controller that runs.
    const bool running = requested >= episode_wall0_;
    last_change_["during"] = running ? "running" : "setup";
    double& worst = running ? applied_latency_max_ms_ : setup_wait_max_ms_;
    worst = std::max(worst, ms);
  }
  ++status_seq_;
  cv_.notify_all();
}

void LiveRun::sample(twin::Twin& data) {
  LiveProbe& p = *probe_;
  const world::State& s = data.state();
  double truth = world::nearest_human(*p.prox, s).distance;
  if (!data.known_obstacles().empty()) {
    p.prox->update_links(s.kinematics());
    p.prox->nearest_obstacles(data.known_obstacles(), kInf, p.nearest);
    for (const world::ObstacleDistance& o : p.nearest)
      if (o.obstacle >= 0) truth = std::min(truth, o.result.distance);
  }
  Sample smp;
  smp.t = s.time();
  smp.v[0] = finite_or_nan(truth);
  smp.v[1] = std::numeric_limits<double>::quiet_NaN();
  int n = 2;
  if (const twin::ControlChannel* ch = data.controller()) {
    const control::Controller& c = ch->controller();
    double seen = kInf;
    for (int task : task_rows_) {
      const control::TaskReport& r = c.report(task);
      if (c.is_avoidance(task)) {
        seen = std::min(seen, r.distance);
        smp.v[static_cast<std::size_t>(n++)] = r.weight;
      } else {
        smp.v[static_cast<std::size_t>(n++)] = r.error.head<3>().norm();
      }
    }
    smp.v[1] = finite_or_nan(seen);
  }
  smp.n = n;
  // What the running controller holds now, read back from it: the proof that a change arrived.
  json tasks = json::object();
  if (const twin::ControlChannel* ch = data.controller()) {
    const control::Controller& c = ch->controller();
    for (int task = 0; task < c.task_count(); ++task) {
      json fields = json::object();
      const std::string& name = c.task_name(task);
      static const char* const kAvoid[] = {"kp", "d0", "ybar"};
      static const char* const kPose[] = {"kp", "w", "ybar"};
      for (const char* f : c.is_avoidance(task) ? kAvoid : kPose) fields[f] = c.parameter(name, f);
      tasks[name] = std::move(fields);
    }
  }
  std::lock_guard<std::mutex> lock(m_);
  controller_ = {{"t", s.time()}, {"episode", episode_}, {"tasks", std::move(tasks)}};
  smp.id = next_id_++;
  smp.episode = episode_;
  ring_[static_cast<std::size_t>(smp.id) % kRing] = smp;
  cv_.notify_all();
}

void LiveRun::draw(twin::Twin& data) {
  if (!device_) return;
  LiveProbe& p = *probe_;
  const double t0 = now_seconds();
  render::Intrinsics K = twin::default_view_intrinsics();
  const double scale = static_cast<double>(options_.view_width) / K.width;
  K.width = options_.view_width;
  K.height = options_.view_height;
  K.fx *= scale;
  K.fy *= scale;
  K.cx = 0.5 * (K.width - 1);
  K.cy = 0.5 * (K.height - 1);
  p.view.draw(*device_, data.model_ptr(), data.state(), K, twin::default_view_pose(), true, p.frame);
  report::encode_png_rgb(p.frame.width, p.frame.height, p.frame.rgb.data(), frame_back_);
  const double ms = (now_seconds() - t0) * 1e3;
  std::lock_guard<std::mutex> lock(m_);
  frame_.swap(frame_back_);
  ++frame_seq_;
  ++frames_drawn_;
  frame_ms_ = ms;
}

void LiveRun::after_step(twin::Twin& data) {
  const world::State& s = data.state();
  const double dt = s.model().settings.dt();
  std::unique_lock<std::mutex> lock(m_);
  t_ = s.time();
  apply_live(data, lock);
  throw_if_interrupted(lock);
  if (step_left_s_ > 0.0) {
    step_left_s_ -= dt;
    if (step_left_s_ <= 0.5 * dt) {
      step_left_s_ = 0.0;
      paused_ = true;
    }
  }
  const bool camera_wanted = camera_wanted_until_ > 0.0;
  lock.unlock();

  double now = now_seconds();
  if (t_ + 1e-12 >= next_sample_t_) {
    sample(data);
    next_sample_t_ += 1.0 / options_.sample_hz;
    if (next_sample_t_ < t_) next_sample_t_ = t_ + 1.0 / options_.sample_hz;
  }
  if (options_.render && now >= next_frame_wall_) {
    next_frame_wall_ = now + 1.0 / options_.view_fps;
    try {
      draw(data);
    } catch (const Error& e) {
      render_why_ = e.what();
      device_.reset();
      std::lock_guard<std::mutex> relock(m_);
      render_status_ = "failed: " + render_why_;
    }
  }
  if (camera_wanted && now >= next_camera_wall_ && !data.cameras().empty()) {
    next_camera_wall_ = now + 1.0 / options_.camera_fps;
    std::vector<std::uint8_t> png;
    lock.lock();
    const int index = std::min(camera_index_, static_cast<int>(data.cameras().size()) - 1);
    const bool still = now < camera_wanted_until_;
    lock.unlock();
    const render::Frame& f = data.cameras()[static_cast<std::size_t>(index)]->frame();
    if (still && f.width > 0 && !f.depth.empty()) {
      colour_depth(f, probe_->rgb);
      report::encode_png_rgb(f.width, f.height, probe_->rgb.data(), png);
      lock.lock();
      camera_.swap(png);
      ++camera_seq_;
      lock.unlock();
    }
  }

  lock.lock();
  // The measured pace: simulated seconds per wall second and cell images per second, each second.
  LiveProbe& p = *probe_;
  if (now - p.window_wall >= 1.0) {
    const double wall = now - p.window_wall;
    achieved_speed_ = (t_ - p.window_t) / wall;
    view_fps_ = static_cast<double>(frames_drawn_ - p.window_frames) / wall;
    p.window_wall = now;
    p.window_t = t_;
    p.window_frames = frames_drawn_;
    ++status_seq_;
  }
  bool waited = false;
  while (paused_ && step_left_s_ <= 0.0 && !quit_ && !restart_ && !reload_) {
    if (state_ != "paused") {
      state_ = "paused";
      ++status_seq_;
      cv_.notify_all();
    }
    cv_.wait_for(lock, std::chrono::milliseconds(50));
    apply_live(data, lock);
    waited = true;
  }
  throw_if_interrupted(lock);
  if (repace_) {
    repace_ = false;
    waited = true;
  }
  if (state_ != "running") {
    state_ = "running";
    ++status_seq_;
    cv_.notify_all();
  }
  const double speed = step_left_s_ > 0.0 ? 0.0 : speed_;
  lock.unlock();
  now = now_seconds();
  if (waited) {
    pace_wall0_ = now;
    pace_t0_ = t_;
    p.window_wall = now;
    p.window_t = t_;
    p.window_frames = frames_drawn_;
  }
  if (speed > 0.0) {
    const double target = pace_wall0_ + (t_ - pace_t0_) / speed;
    const double ahead = target - now;
    if (ahead > 0.002) {
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(ahead, 0.1)));
    } else if (ahead < -0.25) {
      // Behind by more than a quarter second: the pace starts again from here (no catching up).
      pace_wall0_ = now;
      pace_t0_ = t_;
    }
  }
}

const LiveRun::Decl* LiveRun::find(const std::string& name) const {
  for (const Decl& d : decls_)
    if (d.decl.name == name) return &d;
  return nullptr;
}

std::string LiveRun::kind_of(const Decl& d) const {
  if (d.decl.tune) return d.decl.live.empty() ? "restart" : "live";
  return "reload";
}

void LiveRun::control(const std::string& action, const json& args) {
  auto number = [&args](const char* key, double lo, double hi, double fallback) {
    if (!args.contains(key)) return fallback;
    const json& v = args[key];
    if (!v.is_number()) throw BadRequest(std::string(key) + " must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi)
      throw BadRequest(std::string(key) + " = " + v.dump() + " is out of range (" + script::param_value_text(lo) + " .. " +
                       script::param_value_text(hi) + ")");
    return x;
  };
  std::lock_guard<std::mutex> lock(m_);
  if (action == "pause") {
    paused_ = true;
  } else if (action == "resume") {
    paused_ = false;
    step_left_s_ = 0.0;
  } else if (action == "step") {
    step_left_s_ = number("seconds", 0.001, 60.0, 0.1);
    paused_ = true;
  } else if (action == "reset") {
    restart_ = true;
  } else if (action == "speed") {
    const double k = number("speed", 0.0, 1000.0, 1.0);
    if (k > 0.0 && k < 0.05) throw BadRequest("speed = " + std::to_string(k) + " is out of range (0.05 .. 1000, or 0: as fast as it goes)");
    speed_ = k;
    repace_ = true;  // the episode thread paces from now on at the new speed
  } else if (action == "loop") {
    if (!args.contains("on") || !args["on"].is_boolean()) throw BadRequest("loop needs on = true or false");
    loop_ = args["on"].get<bool>();
  } else {
    throw BadRequest("unknown action '" + action + "'; actions are: pause, resume, step, reset, speed, loop");
  }
  ++status_seq_;
  cv_.notify_all();
}

json LiveRun::set_params(const json& values) {
  if (!values.is_object() || values.empty())
    throw BadRequest("expected an object of parameter values, e.g. {\"kp_a\": 0.3}");
  const double now = now_seconds();
  std::lock_guard<std::mutex> lock(m_);
  if (decls_.empty()) throw BadRequest("the scene has not loaded (" + (error_.empty() ? state_ : error_) + ")");
  // Check all first: a bad value changes nothing.
  std::vector<std::pair<Decl*, script::ParamValue>> changes;
  for (auto it = values.begin(); it != values.end(); ++it) {
    const std::string& name = it.key();
    const json& v = it.value();
    Decl* d = find(name);
    if (!d) {
      std::string known;
      for (const Decl& x : decls_) known += (known.empty() ? "" : ", ") + x.decl.name;
      throw BadRequest("unknown parameter '" + name + "'; the scene's parameters are: " + known);
    }
    script::ParamValue value;
    const script::ParamDecl& decl = d->decl;
    switch (decl.type) {
      case script::ParamType::Number:
      case script::ParamType::Integer: {
        if (!v.is_number()) throw BadRequest(name + " must be a number, got " + v.dump());
        const double x = v.get<double>();
        if (!std::isfinite(x)) throw BadRequest(name + " must be finite");
        if ((decl.min && x < *decl.min) || (decl.max && x > *decl.max))
          throw BadRequest(name + " = " + v.dump() + " is out of range (" + (decl.min ? script::param_value_text(*decl.min) : "-inf") +
                           " .. " + (decl.max ? script::param_value_text(*decl.max) : "inf") + ")");
        if (decl.type == script::ParamType::Integer) {
          if (x != std::floor(x) || std::abs(x) > 1e15) throw BadRequest(name + " must be a whole number, got " + v.dump());
          value = static_cast<long long>(x);
        } else {
          value = x;
        }
        break;
      }
      case script::ParamType::Boolean:
        if (!v.is_boolean()) throw BadRequest(name + " must be true or false, got " + v.dump());
        value = v.get<bool>();
        break;
      case script::ParamType::String: {
        if (decl.choices.empty())
          throw BadRequest(name + " takes free text (a file name, say); the dashboard sets only parameters with choices: "
                                  "give it on the command line (--set " + name + "=...)");
        if (!v.is_string()) throw BadRequest(name + " must be one of its choices, got " + v.dump());
        const std::string s = v.get<std::string>();
        if (std::find(decl.choices.begin(), decl.choices.end(), s) == decl.choices.end()) {
          std::string known;
          for (const std::string& c : decl.choices) known += (known.empty() ? "" : ", ") + c;
          throw BadRequest(name + " = '" + s + "' is not one of its choices: " + known);
        }
        value = s;
        break;
      }
    }
    changes.emplace_back(d, std::move(value));
  }
  std::string applied = "live";
  json names = json::array(), shown = json::object();
  for (auto& [d, value] : changes) {
    Decl& target = *d;
    target.value = value;
    const std::string kind = kind_of(target);
    names.push_back(target.decl.name);
    shown[target.decl.name] = value_json(value);
    if (kind == "reload") {
      applied = "reload";
      std::erase_if(layout_sets_, [&](const auto& kv) { return kv.first == target.decl.name; });
      layout_sets_.emplace_back(target.decl.name, set_text(value));
    } else if (kind == "restart") {
      if (applied == "live") applied = "restart";
    } else {
      pending_.push_back({target.decl.name, std::get<double>(value), now});
    }
  }
  if (applied == "reload") reload_ = true;
  if (applied == "restart") restart_ = true;
  if (applied != "live") pending_.clear();
  last_change_ = {{"names", names}, {"values", shown}, {"applied", applied}, {"requested_at", now}, {"pending", true},
                  {"episode", episode_}};
  ++status_seq_;
  cv_.notify_all();
  const char* what = applied == "live"       ? "the running controller takes it at the next step"
                     : applied == "restart" ? "the episode starts again with it"
                                            : "the scene is loaded again with it (a layout parameter), then the episode starts";
  return {{"applied", applied}, {"names", names}, {"values", shown}, {"what", what}};
}

json LiveRun::status() const {
  std::lock_guard<std::mutex> lock(m_);
  json change = last_change_;
  if (change.is_object()) change.erase("requested_at");
  json r = {{"state", state_},
            {"scene", options_.run.scene_path},
            {"episode", episode_},
            {"t", t_},
            {"duration", duration_},
            {"speed", speed_},
            {"paused", paused_},
            {"loop", loop_},
            {"frame_seq", frame_seq_},
            {"frame_ms", frame_ms_},
            {"frames_drawn", frames_drawn_},
            {"cameras", cameras_},
            {"camera_seq", camera_seq_},
            {"render", render_status_},
            {"newest_sample", next_id_ - 1},
            {"last_change", change},
            {"live_latency_max_ms", applied_latency_max_ms_},
            {"setup_wait_max_ms", setup_wait_max_ms_},
            {"error", error_},
            {"controller", controller_},
            {"status_seq", status_seq_}};
  r["achieved_speed"] = achieved_speed_;
  r["view_fps"] = view_fps_;
  if (last_result_.is_object()) r["last_result"] = last_result_;
  return r;
}

json LiveRun::params() const {
  std::lock_guard<std::mutex> lock(m_);
  json out = json::array();
  for (const Decl& d : decls_) {
    json p = {{"name", d.decl.name},
              {"type", script::param_type_name(d.decl.type)},
              {"value", value_json(d.value)},
              {"default", value_json(d.decl.default_value)},
              {"doc", d.decl.doc},
              {"tune", d.decl.tune},
              {"live", d.decl.live},
              {"applies", kind_of(d)}};
    if (d.decl.min) p["min"] = *d.decl.min;
    if (d.decl.max) p["max"] = *d.decl.max;
    if (!d.decl.choices.empty()) p["choices"] = d.decl.choices;
    // Free text (file names) is not set from the dashboard.
    p["settable"] = d.decl.type != script::ParamType::String || !d.decl.choices.empty();
    out.push_back(std::move(p));
  }
  return out;
}

json LiveRun::params_export() const {
  std::lock_guard<std::mutex> lock(m_);
  json parameters = json::object(), sets = json::array();
  for (const Decl& d : decls_) {
    if (d.decl.tune) parameters[d.decl.name] = value_json(d.value);
  }
  for (const std::string& s : options_.run.sets) {
    const std::string name = s.substr(0, s.find('='));
    if (std::none_of(layout_sets_.begin(), layout_sets_.end(), [&](const auto& kv) { return kv.first == name; })) sets.push_back(s);
  }
  for (const auto& [k, v] : layout_sets_) sets.push_back(k + "=" + v);
  return {{"parameters", parameters},
          {"sets", sets},
          {"scene", options_.run.scene_path},
          {"note", "twinguard run SCENE --set params_file=THIS_FILE takes 'parameters'; give 'sets' as --set"}};
}

json LiveRun::samples(long long since, int limit) const {
  std::lock_guard<std::mutex> lock(m_);
  const long long newest = next_id_ - 1;
  long long from = std::max<long long>({since + 1, newest - static_cast<long long>(kRing) + 1, 1});
  if (newest - from + 1 > limit) from = newest - limit + 1;
  json rows = json::array();
  for (long long id = from; id <= newest; ++id) {
    const Sample& s = ring_[static_cast<std::size_t>(id) % kRing];
    json row = json::array({s.id, s.episode, s.t});
    for (int k = 0; k < s.n; ++k) row.push_back(finite_or_nan(s.v[static_cast<std::size_t>(k)]));
    rows.push_back(std::move(row));
  }
  return {{"episode", episode_}, {"names", names_}, {"newest", newest}, {"rows", rows},
          {"columns", "id, episode, t (s), then one value per name (null: none)"}};
}

bool LiveRun::frame_png(std::vector<std::uint8_t>& out, long long* seq) const {
  std::lock_guard<std::mutex> lock(m_);
  if (frame_.empty()) return false;
  out = frame_;
  if (seq) *seq = frame_seq_;
  return true;
}

bool LiveRun::camera_png(int index, std::vector<std::uint8_t>& out) {
  std::lock_guard<std::mutex> lock(m_);
  if (cameras_ == 0) throw BadRequest("this episode has no cameras (its obstacles are known, not perceived)");
  if (index < 0 || index >= cameras_)
    throw BadRequest("camera " + std::to_string(index) + " does not exist; cameras are 0 .. " + std::to_string(cameras_ - 1));
  if (index != camera_index_) {
    camera_index_ = index;
    camera_.clear();
  }
  camera_wanted_until_ = now_seconds() + 3.0;
  if (camera_.empty()) return false;
  out = camera_;
  return true;
}

long long LiveRun::newest_sample() const {
  std::lock_guard<std::mutex> lock(m_);
  return next_id_ - 1;
}

long long LiveRun::wait_for_update(long long since, double timeout_s) const {
  std::unique_lock<std::mutex> lock(m_);
  const long long seq = status_seq_;
  cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
               [&] { return quit_ || next_id_ - 1 > since || status_seq_ != seq; });
  return next_id_ - 1;
}

script::RunOptions LiveRun::sweep_options() const {
  const std::vector<std::pair<std::string, double>> tuned = tune_values();
  std::lock_guard<std::mutex> lock(m_);
  script::RunOptions o = options_.run;
  replace_sets(o.sets, layout_sets_);
  std::vector<std::pair<std::string, std::string>> values;
  for (const auto& kv : tuned) values.emplace_back(kv.first, script::param_value_text(script::ParamValue(kv.second)));
  replace_sets(o.sets, values);
  return o;
}

std::vector<std::pair<std::string, double>> LiveRun::tune_values() const {
  std::lock_guard<std::mutex> lock(m_);
  std::vector<std::pair<std::string, double>> out;
  for (const Decl& d : decls_)
    if (d.decl.tune)
      if (const double* v = std::get_if<double>(&d.value)) out.emplace_back(d.decl.name, *v);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace tg::app
