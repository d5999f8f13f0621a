#include "tuning/metrics.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "twin/watchdog.h"

namespace tg::tuning {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
double finite_or_nan(double d) { return d < kInf ? d : kNaN; }
}  // namespace

double position_error(const control::Vec6& e) { return std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]); }

double Rms::value() const { return n_ > 0 ? std::sqrt(sum_ / static_cast<double>(n_)) : kNaN; }

void Activations::add(bool active, double t, double dt) {
  if (active && !active_) ++count_;
  if (active_ && !active) last_off_s_ = t;
  active_ = active;
  if (active) active_s_ += dt;
}

void JointLimits::add(const world::Model& m, const VecX& q, const VecX& qd) {
  for (int i = 0; i < q.size(); ++i) {
    if (q[i] < m.q_lower[i] - 1e-9 || q[i] > m.q_upper[i] + 1e-9) ok_ = false;
    max_speed_ratio_ = std::max(max_speed_ratio_, std::abs(qd[i]) / m.qd_max[i]);
  }
}

double rms_acceleration_xy(std::span<const double> t, std::span<const double> x, std::span<const double> y,
                           const std::vector<bool>& mask) {
  TG_ASSERT(t.size() == x.size() && t.size() == y.size() && t.size() == mask.size(), "rms_acceleration_xy: sizes differ");
  double acc2 = 0.0;
  long long n = 0;
  for (std::size_t i = 1; i + 1 < t.size(); ++i) {
    if (!mask[i]) continue;
    const double h = t[i + 1] - t[i];
    const double ax = (x[i + 1] - 2 * x[i] + x[i - 1]) / (h * h);
    const double ay = (y[i + 1] - 2 * y[i] + y[i - 1]) / (h * h);
    acc2 = acc2 + ax * ax + ay * ay;
    ++n;
  }
  return n > 0 ? std::sqrt(acc2 / static_cast<double>(n)) : kNaN;
}

ReturnTime return_time(std::span<const double> t, std::span<const double> error, const std::vector<bool>& calm,
                       const Activations& avoidance, double percentile, double margin, double fallback_band) {
  TG_ASSERT(t.size() == error.size() && t.size() == calm.size(), "return_time: sizes differ");
  std::vector<double> before;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (calm[i] && !std::isnan(error[i])) before.push_back(error[i]);
  std::sort(before.begin(), before.end());
  ReturnTime r;
  // The sample at that percentile, counting from 1 (the first sample at least).
  const std::size_t k = std::max<std::size_t>(1, static_cast<std::size_t>(std::floor(percentile * static_cast<double>(before.size()))));
  r.band_m = (before.empty() ? fallback_band : before[k - 1]) + margin;
  if (avoidance.count() == 0) {
    r.back_at_s = 0.0;  // never deflected: nothing to return from
    r.return_time_s = 0.0;
    return r;
  }
  if (avoidance.active()) return r;
  // Still outside the band at the last sample: not back by the end (NaN).
  if (!error.empty() && error.back() > r.band_m) return r;
  double back = kNaN;
  for (std::size_t i = t.size(); i-- > 0;)
    if (error[i] > r.band_m) {
      back = t[i];
      break;
    }
  r.back_at_s = std::max(std::isnan(back) ? avoidance.last_off_s() : back, avoidance.last_off_s());
  r.return_time_s = std::max(0.0, r.back_at_s - avoidance.last_off_s());
  return r;
}

void PerceptionMarginSum::add(double d_true, double d_perceived, double sample_dt) {
  if (!(d_true < near_)) return;  // nobody near, or nobody at all (NaN)
  const bool seen = std::isfinite(d_perceived);
  if (seen) excess_ = std::max(excess_, d_perceived - d_true);
  else unseen_s_ += sample_dt;
  if (d_true < blind_radius_ && !(seen && d_perceived < d_true + blind_margin_)) blind_s_ += sample_dt;
}

PerceptionMargin PerceptionMarginSum::result() const {
  PerceptionMargin m;
  m.excess_max_m = excess_ == -kInf ? kNaN : excess_;
  m.blind_s = blind_s_;
  m.unseen_s = unseen_s_;
  m.conservative = (std::isnan(m.excess_max_m) || m.excess_max_m <= tolerance_) && m.blind_s == 0.0 && m.unseen_s == 0.0;
  return m;
}

PerceptionMargin perception_margin(std::span<const double> d_true, std::span<const double> d_perceived, double sample_dt,
                                   double near, double blind_radius, double blind_margin, double tolerance) {
  TG_ASSERT(d_true.size() == d_perceived.size(), "perception_margin: sizes differ");
  PerceptionMarginSum sum(near, blind_radius, blind_margin, tolerance);
  for (std::size_t i = 0; i < d_true.size(); ++i) sum.add(d_true[i], d_perceived[i], sample_dt);
  return sum.result();
}

std::vector<double>& EpisodeTrace::column(const std::string& name) {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return columns[i];
  names.push_back(name);
  columns.emplace_back();
  return columns.back();
}

const std::vector<double>* EpisodeTrace::find(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return &columns[i];
  return nullptr;
}

namespace {

int task_index(const control::Controller& c, const std::string& name, const char* what) {
  const int t = c.find_task(name);
  if (t >= 0) return t;
  std::string known;
  for (int i = 0; i < c.task_count(); ++i) known += (known.empty() ? "" : ", ") + c.task_name(i);
  throw Error(std::string("metrics: ") + what + " '" + name + "' is not a task of the controller; its tasks are: " + known);
}

// The step's stages as the timing plot shows them: the sensing ones per frame set, the others
// as their mean per step over the frame set's interval.
constexpr Stage kPerFrameSet[] = {Stage::Sense, Stage::Perceive, Stage::Volumes};
bool per_frame_set(int k) {
  for (Stage s : kPerFrameSet)
    if (static_cast<int>(s) == k) return true;
  return false;
}

}  // namespace

AvoidanceMetrics::AvoidanceMetrics(std::shared_ptr<const world::Model> model, std::shared_ptr<twin::ControlChannel> channel,
                                   AvoidanceMetricsSpec spec)
    : model_(std::move(model)), channel_(std::move(channel)), spec_(std::move(spec)), proximity_(model_) {
  if (!channel_) throw Error("metrics: needs a controller");
  const control::Controller& c = channel_->controller();
  if (spec_.track_task.empty()) throw Error("metrics: needs track = the name of the leading pose task");
  track_ = task_index(c, spec_.track_task, "track task");
  if (!spec_.follow_task.empty()) follow_ = task_index(c, spec_.follow_task, "follow task");
  if (spec_.avoid_tasks.empty()) {
    for (int i = 0; i < c.task_count(); ++i)
      if (c.is_avoidance(i)) avoid_tasks_.push_back(i);
  } else {
    for (const auto& n : spec_.avoid_tasks) {
      const int t = task_index(c, n, "avoidance task");
      if (std::find(avoid_tasks_.begin(), avoid_tasks_.end(), t) != avoid_tasks_.end())
        throw Error("metrics: avoidance task '" + n + "' is listed twice");
      avoid_tasks_.push_back(t);
    }
  }
  if (!spec_.link.empty()) link_ = model_->link_index(spec_.link);
  if (spec_.trace_every < 1) throw Error("metrics: trace_every must be >= 1");
  if (spec_.human_every < 0) throw Error("metrics: human_every must be >= 0");
  if (spec_.window_steps < 0) throw Error("metrics: window must be >= 0 steps");
  if (!(spec_.warmup_s >= 0.0)) throw Error("metrics: warmup must be >= 0");
  J_.setZero(6, model_->dof());
  speed_steps_ = std::max(1LL, std::llround(0.1 / model_->settings.dt()));
  last_pelvis_.assign(model_->humans.size(), Vec3::Zero());
  last_present_.assign(model_->humans.size(), false);
  peak_speed_.assign(model_->humans.size(), 0.0);
  stage_last_total_.assign(static_cast<std::size_t>(Stage::Count), 0.0);
  stage_last_count_.assign(static_cast<std::size_t>(Stage::Count), 0.0);
  // Every column now, in row order: sampling then only appends.
  for (const char* name : {"t", "ref_x", "ref_y", "ref_z", "act_x", "act_y", "act_z", "track_error", "follow_error",
                           "true_distance", "perceived_distance", "acceleration"})
    trace_.column(name);
  for (int k : avoid_tasks_) trace_.column("weight_" + c.task_name(k));
  trace_.column("avoiding");
  trace_.column("obstacles");
  if (const control::SpeedSeparationMonitor* m = channel_->safety()) {
    safety_col_ = static_cast<int>(trace_.names.size());
    safety_robots_ = m->robot_count();
    for (int r = 0; r < m->robot_count(); ++r) {
      const std::string& n = m->robot(r).name;
      for (const char* what : {"ssm_protective_distance_", "ssm_separation_", "ssm_scale_", "ssm_state_"})
        trace_.column(what + n);
    }
  }
  stages_.column("t");
  for (const auto& name : kStageNames) stages_.column(std::string(name));
}

void AvoidanceMetrics::reserve(long long steps, long long frame_sets) {
  // On top of what earlier episodes recorded.
  const std::size_t rows = static_cast<std::size_t>(std::max(0LL, steps) / spec_.trace_every + 2);
  for (auto& c : trace_.columns) c.reserve(c.size() + rows);
  calm_.reserve(calm_.size() + rows);
  avoiding_.reserve(avoiding_.size() + rows);
  for (auto& c : stages_.columns) c.reserve(c.size() + static_cast<std::size_t>(std::max(0LL, frame_sets)) + 1);
}

void AvoidanceMetrics::begin(const twin::Twin& data, long long steps) {
  const twin::PerceptionUnit* unit = data.perception_source();
  const double rate = unit ? unit->cameras()[0]->spec().rate_hz : 0.0;
  reserve(steps, static_cast<long long>(std::ceil(static_cast<double>(steps) * data.model().settings.dt() * rate)) + 2);
}

double AvoidanceMetrics::perceived_distance() const {
  double d = kInf;
  for (int t : avoid_tasks_) d = std::min(d, channel_->controller().report(t).distance);
  return d;
}

void AvoidanceMetrics::sample(const twin::Twin& data) {
  const world::State& s = data.state();
  if (&s.model() != model_.get()) throw Error("metrics: the simulation belongs to another model");
  const control::Controller& c = channel_->controller();
  const double t = s.time(), dt = s.model().settings.dt();

  // Stage times since the last frame set, when a new one arrived.
  const twin::PerceptionUnit* unit = data.controller() == channel_.get() ? data.perception_source() : nullptr;
  if (unit && unit->cameras()[0]->frame_count() != frames_seen_) {
    frames_seen_ = unit->cameras()[0]->frame_count();
    stages_.columns[0].push_back(t);
    for (int k = 0; k < static_cast<int>(Stage::Count); ++k) {
      const StageStats& st = s.timings()[static_cast<std::size_t>(k)];
      const double total = st.total_s * 1e3, count = static_cast<double>(st.count);
      const double dtot = total - stage_last_total_[static_cast<std::size_t>(k)];
      const double dn = count - stage_last_count_[static_cast<std::size_t>(k)];
      stages_.columns[static_cast<std::size_t>(k) + 1].push_back(per_frame_set(k) ? dtot : (dn > 0 ? dtot / dn : 0.0));
      stage_last_total_[static_cast<std::size_t>(k)] = total;
      stage_last_count_[static_cast<std::size_t>(k)] = count;
    }
  }

  if (c.damper_report().infeasible) damper_infeasible_s_ += dt;
  if (c.damper_report().failed) damper_failed_s_ += dt;
  if (unit) {
    if (const twin::Watchdog* w = data.watchdog(*unit)) {
      if (w->health() != control::PerceptionHealth::Fresh) stale_s_ += dt;
      if (w->health() == control::PerceptionHealth::Lost) lost_s_ += dt;
    }
    hidden_s_ = unit->chain().hidden_s();
    removed_near_person_ = unit->chain().removed_near_person_total();
    large_clusters_dropped_ = unit->chain().large_clusters_dropped_total();
  }

  bool active = false;
  for (int k : avoid_tasks_) active = active || c.report(k).weight > 0.0;
  if (active && !avoid_.active()) entry_until_ = s.steps() + spec_.window_steps;
  if (!active && avoid_.active()) exit_until_ = s.steps() + spec_.window_steps;
  avoid_.add(active, t, dt);
  const double e_track = position_error(c.report(track_).error);
  const double e_follow = follow_ >= 0 ? position_error(c.report(follow_).error) : 0.0;
  if (active) {
    track_in_.add(e_track);
    if (follow_ >= 0) follow_in_.add(e_follow);
  } else if (spec_.warmup_s <= 0.0 || t > spec_.warmup_s) {
    track_out_.add(e_track);
    if (follow_ >= 0) follow_out_.add(e_follow);
  }
  const double d_perc = perceived_distance();
  min_perceived_ = std::min(min_perceived_, d_perc);
  if (safety_col_ >= 0) {
    const control::SpeedSeparationMonitor* m = channel_->safety();
    for (int r = 0; r < safety_robots_; ++r) {
      const control::SsmStatus& st = m->status(r);
      if (st.scale > 0.0 && st.robot_speed > 0.0 && st.separation < kInf)
        safety_margin_min_ = std::min(safety_margin_min_, st.separation - st.terms.S_p);
    }
  }
  limits_.add(*model_, s.q(), s.qd());

  // The flange's acceleration from its last three positions, every step.
  const Vec3 pos = link_ >= 0 ? Vec3(s.link_pose(link_).translation()) : Vec3(Vec3::Zero());
  double a = 0.0;
  if (samples_ >= 2) {
    a = (pos - 2 * p1_ + p2_).norm() / (dt * dt);
    acc_max_ = std::max(acc_max_, a);
    if (s.steps() <= entry_until_) entry_acc_max_ = std::max(entry_acc_max_, a);
    if (s.steps() <= exit_until_) exit_acc_max_ = std::max(exit_acc_max_, a);
  }
  p2_ = p1_;
  p1_ = pos;
  ++samples_;

  // The true distance to the humans, sampled every human_every steps and at each trace row:
  // every sample counts (the minimum, the contacts, the perception margin), each standing for
  // the time since the sample before it (at most human_every steps).
  double d_true = kNaN;
  const bool human_due = spec_.human_every > 0 && s.steps() % spec_.human_every == 0;
  const bool row_due = s.steps() % spec_.trace_every == 0;
  if (spec_.human_every > 0 && (human_due || row_due)) {
    const world::HumanDistance near = world::nearest_human(proximity_, s);
    const double every = static_cast<double>(spec_.human_every) * dt;
    const double span = std::isnan(last_human_t_) ? every : std::min(every, t - last_human_t_);
    last_human_t_ = t;
    margin_.add(finite_or_nan(near.distance), d_perc, span);
    if (near.distance < min_true_) {
      min_true_ = near.distance;
      min_true_at_ = t;
      min_true_link_ = near.link >= 0 ? model_->tree.link(near.link).name : "";
      min_true_part_ = {near.human, near.segment};
    }
    {  // contacts, at every sample
      const bool touching = near.distance <= 0.0 && near.link >= 0;
      // The speed at which the robot's command drives the link's material point nearest the
      // person (every sample: the one before a contact decides too), and in contact its actual
      // speed, which in dynamic mode includes a person's push.
      double v_cmd = 0.0;
      if (near.link >= 0) {
        model::point_jacobian(model_->tree, s.kinematics(), near.link, near.link_point, J_);
        v_cmd = (J_.topRows<3>() * (data.controller() == channel_.get() ? channel_->u() : s.qd())).norm();
      }
      if (touching) {
        contact_speed_max_ = std::max(contact_speed_max_, (J_.topRows<3>() * s.qd()).norm());
        contact_s_ += span;
        if (!in_contact_) {
          ++contacts_;
          contact_moving_ = false;
          if (std::isnan(first_contact_at_)) {
            first_contact_at_ = t;
            first_contact_part_ = {near.human, near.segment};
          }
        }
        // The robot moves at the contact when its command drove that point just before it (the
        // sample before) or drives it during it. The actual speed also holds what a person's
        // push does to an arm held at rest in dynamic mode; it is reported, not judged.
        const bool robot_moves = (!in_contact_ && pre_contact_speed_ > kMovingContactSpeed) || v_cmd > kMovingContactSpeed;
        if (robot_moves && !contact_moving_) {
          contact_moving_ = true;
          ++moving_contacts_;
          if (std::isnan(first_moving_contact_at_)) first_moving_contact_at_ = t;
        }
      } else if (in_contact_ && !contact_moving_) {
        ++stopped_contacts_;
      }
      in_contact_ = touching;
      pre_contact_speed_ = v_cmd;
    }
    d_true = finite_or_nan(near.distance);
  }
  // Walking speed of each person.
  if (spec_.human_every > 0 && s.steps() % speed_steps_ == 0) {
    for (int h = 0; h < s.human_count() && h < static_cast<int>(peak_speed_.size()); ++h) {
      const world::HumanPose& hp = s.human_pose(h);
      const std::size_t k = static_cast<std::size_t>(h);
      Vec3 p = hp.p_W[world::Pelvis];
      p.z() = 0.0;
      if (hp.present && last_present_[k])
        peak_speed_[k] = std::max(peak_speed_[k], (p - last_pelvis_[k]).norm() / (static_cast<double>(speed_steps_) * dt));
      last_pelvis_[k] = p;
      last_present_[k] = hp.present;
    }
  }
  if (!row_due) return;
  const control::Vec6& err = c.report(track_).error;
  const double row[] = {t, pos[0] + err[0], pos[1] + err[1], pos[2] + err[2], pos[0], pos[1], pos[2], e_track, e_follow,
                        d_true, finite_or_nan(d_perc), a};
  std::size_t k = 0;
  for (double v : row) trace_.columns[k++].push_back(v);
  for (int task : avoid_tasks_) trace_.columns[k++].push_back(c.report(task).weight);
  trace_.columns[k++].push_back(active ? 1.0 : 0.0);
  trace_.columns[k++].push_back(static_cast<double>(data.controller() == channel_.get() ? data.obstacles().size() : 0));
  if (safety_col_ >= 0) {
    const control::SpeedSeparationMonitor* m = channel_->safety();
    for (int r = 0; r < safety_robots_; ++r) {
      const control::SsmStatus& st = m->status(r);
      trace_.columns[k++].push_back(finite_or_nan(st.terms.S_p));
      trace_.columns[k++].push_back(finite_or_nan(st.separation));
      trace_.columns[k++].push_back(st.scale);
      trace_.columns[k++].push_back(static_cast<double>(static_cast<int>(st.state)));
    }
  }
  avoiding_.push_back(active);
  calm_.push_back(!active && !(d_true < spec_.calm_radius) && (spec_.warmup_s <= 0.0 || t > spec_.warmup_s));
}

std::vector<Figure> AvoidanceMetrics::figures(double wall_s, double sim_s) const {
  std::vector<Figure> f;
  auto num = [&](const char* name, double v) { f.push_back({name, v, {}, Figure::Kind::Number}); };
  auto flag = [&](const char* name, bool v) { f.push_back({name, v ? 1.0 : 0.0, {}, Figure::Kind::Flag}); };
  static const std::vector<double> none;
  const auto col = [&](const char* name) -> const std::vector<double>& {
    const auto* c = trace_.find(name);
    return c ? *c : none;
  };
  const ReturnTime back = return_time(col("t"), col("track_error"), calm_, avoid_);
  const PerceptionMargin margin = margin_.result();
  num("min_true_distance_m", min_true_);
  f.push_back({"min_true_distance_link", 0.0, min_true_link_, Figure::Kind::Text});
  num("min_true_distance_at_s", min_true_at_);
  num("min_perceived_distance_m", min_perceived_);
  // Contacts: an episode still in contact at the end counts as it was when the run ended.
  const int stopped = stopped_contacts_ + (in_contact_ && !contact_moving_ ? 1 : 0);
  num("contacts", contacts_);
  num("contacts_while_moving", moving_contacts_);
  num("contacts_while_stopped", stopped);
  num("contact_time_s", contact_s_);
  num("contact_speed_max_mps", contact_speed_max_);
  num("first_contact_at_s", first_contact_at_);
  num("first_moving_contact_at_s", first_moving_contact_at_);
  const auto part = [&](std::pair<int, int> hp) -> std::string {
    if (hp.first < 0 || hp.first >= static_cast<int>(model_->humans.size())) return "";
    return model_->humans[static_cast<std::size_t>(hp.first)].name + "/" + world::human_part_name(hp.second);
  };
  f.push_back({"min_true_distance_part", 0.0, part(min_true_part_), Figure::Kind::Text});
  f.push_back({"first_contact_part", 0.0, part(first_contact_part_), Figure::Kind::Text});
  double peak = 0.0;
  for (double v : peak_speed_) peak = std::max(peak, v);
  num("human_peak_speed_mps", peak);
  // The safety layer: the longest any arm was scaled and stopped, the stops of all of them, and
  // the smallest perceived separation minus S_p while an arm moved (negative: below S_p).
  double scaled = 0.0, stopped_s = 0.0, stops = 0.0;
  if (const control::SpeedSeparationMonitor* m = safety_col_ >= 0 ? channel_->safety() : nullptr)
    for (int r = 0; r < safety_robots_; ++r) {
      scaled = std::max(scaled, m->status(r).time_scaled_s);
      stopped_s = std::max(stopped_s, m->status(r).time_stopped_s);
      stops += static_cast<double>(m->status(r).stops);
    }
  flag("safety_monitor", safety_col_ >= 0);
  num("time_scaled_s", scaled);
  num("time_stopped_s", stopped_s);
  num("protective_stops", stops);
  num("safety_margin_min_m", safety_margin_min_);
  num("stale_s", stale_s_);
  num("lost_s", lost_s_);
  num("hidden_by_filter_s", hidden_s_);
  num("filtered_near_person_points", static_cast<double>(removed_near_person_));
  num("clusters_over_max_points", static_cast<double>(large_clusters_dropped_));
  num("first_human_peak_speed_mps", peak_speed_.empty() ? 0.0 : peak_speed_[0]);
  num("tracking_rms_outside_m", track_out_.value());
  num("tracking_rms_avoiding_m", track_in_.value());
  num("follow_rms_outside_m", follow_out_.value());
  num("follow_rms_avoiding_m", follow_in_.value());
  num("avoidance_time_s", avoid_.active_s());
  num("damper_infeasible_s", damper_infeasible_s_);
  num("damper_qp_failed_s", damper_failed_s_);
  num("recurrence", avoid_.count());
  // When the avoidance last switched off: none (NaN) while it is still on at the end, or if it
  // never switched on.
  num("avoidance_off_at_s", avoid_.count() == 0 || avoid_.active() ? kNaN : avoid_.last_off_s());
  num("back_on_trajectory_at_s", back.back_at_s);
  num("return_time_s", back.return_time_s);
  num("tracking_band_m", back.band_m);
  flag("limits_ok", limits_.ok());
  num("max_joint_speed_ratio", limits_.max_speed_ratio());
  num("real_time_factor", wall_s > 0 ? sim_s / wall_s : 0.0);
  num("wall_time_s", wall_s);
  num("sim_time_s", sim_s);
  num("perception_excess_max_m", margin.excess_max_m);
  num("perception_blind_s", margin.blind_s);
  num("perception_unseen_s", margin.unseen_s);
  flag("perception_conservative", margin.conservative);
  num("acceleration_rms_avoiding_mps2", rms_acceleration_xy(col("t"), col("act_x"), col("act_y"), avoiding_));
  num("acceleration_max_mps2", acc_max_);
  num("entry_acceleration_max_mps2", entry_acc_max_);
  num("exit_acceleration_max_mps2", exit_acc_max_);
  return f;
}

TaskRecorder::TaskRecorder(std::shared_ptr<twin::ControlChannel> channel, std::vector<int> links, long every)
    : channel_(std::move(channel)), links_(std::move(links)), every_(every) {
  if (!channel_) throw Error("task recorder: needs a controller");
  if (every_ < 1) throw Error("task recorder: every must be >= 1");
  const std::size_t n = static_cast<std::size_t>(channel_->controller().task_count());
  pos_.resize(links_.size() * 3);
  err_.resize(n);
  weight_.resize(n);
  dist_.resize(n);
  min_d_.assign(n, kInf);
  max_e_.assign(n, 0.0);
  activations_.assign(n, {});
}

void TaskRecorder::begin(const twin::Twin&, long long steps) {
  const std::size_t rows = static_cast<std::size_t>(std::max(0LL, steps) / every_ + 1);
  t_.reserve(rows);
  for (auto* group : {&pos_, &err_, &weight_, &dist_})
    for (auto& v : *group) v.reserve(rows);
}

void TaskRecorder::record(const twin::Twin& d) {
  const world::State& s = d.state();
  const control::Controller& c = channel_->controller();
  const int ntask = c.task_count();
  for (int i = 0; i < ntask; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const control::TaskReport& r = c.report(i);
    min_d_[k] = std::min(min_d_[k], r.distance);
    max_e_[k] = std::max(max_e_[k], position_error(r.error));
    activations_[k].add(r.weight > 0.0, s.time(), s.model().settings.dt());
  }
  if (s.steps() % every_ != 0) return;
  t_.push_back(s.time());
  for (std::size_t l = 0; l < links_.size(); ++l)
    for (int a = 0; a < 3; ++a) pos_[3 * l + static_cast<std::size_t>(a)].push_back(s.link_pose(links_[l]).translation()[a]);
  for (int i = 0; i < ntask; ++i) {
    const control::TaskReport& r = c.report(i);
    err_[static_cast<std::size_t>(i)].push_back(position_error(r.error));
    weight_[static_cast<std::size_t>(i)].push_back(r.weight);
    dist_[static_cast<std::size_t>(i)].push_back(r.distance);
  }
}

}  // namespace tg::tuning
