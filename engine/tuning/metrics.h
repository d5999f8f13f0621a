#pragma once
// The paper's episode metrics, one definition each, and the recorder that samples them from the
// twin's step (its record stage: the state at t and the controller's cycle for it). Scenes,
// ctl:run, tg.evaluate episodes and the GA all take their figures from here.
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "twin/twin.h"

namespace tg::tuning {

// The position part of a task error (reference - actual): its length, summed x, y, z in order.
double position_error(const control::Vec6& error);

// Root mean square of the values added (NaN for none: no samples, no figure).
class Rms {
 public:
  void add(double e) { sum_ += e * e, ++n_; }
  double value() const;
  long long count() const { return n_; }

 private:
  double sum_ = 0.0;
  long long n_ = 0;
};

// Recurrence: how often a task (or a group of tasks) switched on — an activation is a sample
// that is active after one that was not, the first sample included — how long it was on, and
// when it last switched off.
class Activations {
 public:
  void add(bool active, double t, double dt);
  int count() const { return count_; }
  double active_s() const { return active_s_; }
  double last_off_s() const { return last_off_s_; }
  bool active() const { return active_; }

 private:
  int count_ = 0;
  double active_s_ = 0.0, last_off_s_ = 0.0;
  bool active_ = false;
};

// Joint position limits (1e-9 rad of rounding allowed) and the largest joint speed as a
// fraction of its limit.
class JointLimits {
 public:
  void add(const world::Model& m, const VecX& q, const VecX& qd);
  bool ok() const { return ok_ && max_speed_ratio_ <= 1.0 + 1e-9; }
  bool positions_ok() const { return ok_; }
  double max_speed_ratio() const { return max_speed_ratio_; }

 private:
  bool ok_ = true;
  double max_speed_ratio_ = 0.0;
};

// RMS of the horizontal (x, y) acceleration of a sampled path, by second differences over the
// samples whose `mask` is set (the first and last sample have no second difference); NaN for none.
double rms_acceleration_xy(std::span<const double> t, std::span<const double> x, std::span<const double> y,
                           const std::vector<bool>& mask);

// The time back on the trajectory after the avoidance last switched off: the time of the last
// sample whose tracking error is outside the free-running band — the `percentile` of the error
// over the `calm` samples (no avoidance, nobody near), plus `margin` — (and at least the switch
// off); the error stays within the band after it.
struct ReturnTime {
  double band_m = 0.0;
  // NaN: still avoiding at the end, or still outside the band at the last sample.
  double back_at_s = std::numeric_limits<double>::quiet_NaN();
  double return_time_s = std::numeric_limits<double>::quiet_NaN();
};
ReturnTime return_time(std::span<const double> t, std::span<const double> error, const std::vector<bool>& calm,
                       const Activations& avoidance, double percentile = 0.99, double margin = 0.005,
                       double fallback_band = 0.02);

// Perceived against true distance over samples (NaN where nobody; NaN or infinity where nothing
// was perceived): the most the perceived distance ever exceeded the true one while someone was
// within `near` and something was perceived (positive: perception missed something), the time
// someone was within `blind_radius` of a link with nothing perceived within `blind_margin` of
// that, and the time someone was within `near` with nothing perceived at all. Conservative:
// excess <= tolerance, never blind, never unseen.
struct PerceptionMargin {
  double excess_max_m = std::numeric_limits<double>::quiet_NaN();  // NaN: nobody was near while something was perceived
  double blind_s = 0.0;
  double unseen_s = 0.0;
  bool conservative = true;
};
// The same, sample by sample (AvoidanceMetrics adds each sample of the true distance).
class PerceptionMarginSum {
 public:
  explicit PerceptionMarginSum(double near = 1.0, double blind_radius = 0.5, double blind_margin = 0.3,
                               double tolerance = 0.03)
      : near_(near), blind_radius_(blind_radius), blind_margin_(blind_margin), tolerance_(tolerance) {}
  // One sample, standing for `sample_dt` seconds.
  void add(double d_true, double d_perceived, double sample_dt);
  PerceptionMargin result() const;

 private:
  double near_, blind_radius_, blind_margin_, tolerance_;
  double excess_ = -std::numeric_limits<double>::infinity();
  double blind_s_ = 0.0, unseen_s_ = 0.0;
};
PerceptionMargin perception_margin(std::span<const double> d_true, std::span<const double> d_perceived, double sample_dt,
                                   double near = 1.0, double blind_radius = 0.5, double blind_margin = 0.3,
                                   double tolerance = 0.03);

// The speed above which a link point in contact with a person counts as moving (ISO/TS 15066
// counts a contact with a moving robot as a failure; a stopped one is reported apart).
inline constexpr double kMovingContactSpeed = 0.01;  // m/s

// What the avoidance recorder samples, and how often.
struct AvoidanceMetricsSpec {
  std::string track_task;               // the leading pose task (tracking error)
  std::string follow_task;              // optional second pose / keep-parallel task
  std::vector<std::string> avoid_tasks; // empty: every avoidance task of the controller
  std::string link;                     // the flange whose path is traced (acceleration)
  double warmup_s = 0.0;                // tracking RMS outside avoidance only after this time
  int human_every = 0;                  // steps between true human distance samples (0: none)
  int trace_every = 10;                 // steps between trace rows
  double calm_radius = 1.0;             // return band: samples with nobody nearer than this
  int window_steps = 20;                // acceleration peaks in this many steps after switching
};

// The trace rows of an episode, columns by name (NaN where undefined).
struct EpisodeTrace {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  std::vector<double>& column(const std::string& name);
  const std::vector<double>* find(const std::string& name) const;
  std::size_t rows() const { return columns.empty() ? 0 : columns[0].size(); }
};

// The named figures of an episode: numbers, flags and strings in a fixed order.
struct Figure {
  std::string name;
  double number = 0.0;
  std::string text;
  enum class Kind { Number, Flag, Text } kind = Kind::Number;
};

// Samples an avoidance episode every record stage (or by hand with sample(), after a scene's
// own control cycle): tracking RMS of the leading and following task outside and during
// avoidance, recurrence, time avoiding, minimum true (humans) and perceived distance, joint
// limits and speed ratio, the flange's acceleration (peak per step, on entering and leaving the
// zone, RMS over the trace while avoiding), and per-frame-set stage timings.
class AvoidanceMetrics : public twin::Recorder {
 public:
  AvoidanceMetrics(std::shared_ptr<const world::Model> model, std::shared_ptr<twin::ControlChannel> channel,
                   AvoidanceMetricsSpec spec);
  void record(const twin::Twin& data) override { sample(data); }
  void begin(const twin::Twin& data, long long steps) override;
  void sample(const twin::Twin& data);
  // Room for an episode of `steps` steps (and `frame_sets` frame sets): sampling then allocates
  // nothing (DESIGN.md: no allocation in the step loop).
  void reserve(long long steps, long long frame_sets = 0);
  // Ends the episode: the figures over everything sampled (call once, after the last step).
  std::vector<Figure> figures(double wall_s, double sim_s) const;
  const EpisodeTrace& trace() const { return trace_; }
  const EpisodeTrace& stage_trace() const { return stages_; }
  const AvoidanceMetricsSpec& spec() const { return spec_; }
  const Activations& activations() const { return avoid_; }

 private:
  double perceived_distance() const;
  std::shared_ptr<const world::Model> model_;
  std::shared_ptr<twin::ControlChannel> channel_;
  AvoidanceMetricsSpec spec_;
  int track_ = -1, follow_ = -1, link_ = -1;
  std::vector<int> avoid_tasks_;
  world::Proximity proximity_;
  Activations avoid_;
  Rms track_out_, track_in_, follow_out_, follow_in_;
  JointLimits limits_;
  double min_true_ = std::numeric_limits<double>::infinity(), min_perceived_ = std::numeric_limits<double>::infinity();
  double min_true_at_ = std::numeric_limits<double>::quiet_NaN();
  std::string min_true_link_;
  // The person and body part (world::human_part_name) nearest at the minimum, and at the first contact.
  std::pair<int, int> min_true_part_{-1, -1}, first_contact_part_{-1, -1};
  // Contacts (true distance <= 0 at a sample), as ISO/TS 15066 counts them: an episode of
  // contact is one while the robot moves when the robot's command drove the link point nearest
  // the person faster than kMovingContactSpeed at the sample before it began, or drives the
  // point at the contact faster than that at any of its samples; otherwise it is a contact with a stopped robot (which a person may still
  // push: contact_speed_max_ is the point's actual speed, pushes included).
  Mat6X J_;
  bool in_contact_ = false, contact_moving_ = false;
  double pre_contact_speed_ = 0.0;  // commanded, at the last human sample
  double last_human_t_ = std::numeric_limits<double>::quiet_NaN();  // time of the last human sample
  PerceptionMarginSum margin_;  // perceived against true distance, at every human sample
  int contacts_ = 0, moving_contacts_ = 0, stopped_contacts_ = 0;
  double contact_s_ = 0.0, contact_speed_max_ = 0.0, first_contact_at_ = std::numeric_limits<double>::quiet_NaN();
  double first_moving_contact_at_ = std::numeric_limits<double>::quiet_NaN();
  // The safety layer (when the channel has one): per robot, trace columns from safety_col_ on,
  // and the smallest margin separation - S_p while that robot moved.
  int safety_col_ = -1, safety_robots_ = 0;
  double safety_margin_min_ = std::numeric_limits<double>::infinity();
  // The perception's watchdog (time not Fresh, time Lost) and the self-filter's accounting
  // (time a tracked person coasted hidden by it, points it removed beside a tracked person).
  double stale_s_ = 0.0, lost_s_ = 0.0, hidden_s_ = 0.0;
  double damper_infeasible_s_ = 0.0;  // velocity dampers: cycles whose QP needed its slack
  double damper_failed_s_ = 0.0;      // velocity dampers: cycles whose QP gave no command (the arm stopped)
  long long large_clusters_dropped_ = 0;  // perceived clusters left out for exceeding max_points (no volume)
  long long removed_near_person_ = 0;
  // People's walking speed: their pelvis's horizontal displacement over speed_steps_ steps.
  long long speed_steps_ = 100;
  std::vector<Vec3> last_pelvis_;
  std::vector<bool> last_present_;
  std::vector<double> peak_speed_;
  // Per step: the flange's last positions and its acceleration peaks.
  Vec3 p1_ = Vec3::Zero(), p2_ = Vec3::Zero();
  long long samples_ = 0, entry_until_ = -1, exit_until_ = -1;
  double acc_max_ = 0.0, entry_acc_max_ = 0.0, exit_acc_max_ = 0.0;
  EpisodeTrace trace_, stages_;
  std::vector<bool> calm_, avoiding_;
  long long frames_seen_ = 0;
  std::vector<double> stage_last_total_, stage_last_count_;
};

// Every task of a controller per step: its smallest distance, largest position error and
// activations, and every `every` steps a row of the listed links' positions and each task's
// position error, weight and distance (what ctl:run returns and tuning episodes score).
class TaskRecorder : public twin::Recorder {
 public:
  TaskRecorder(std::shared_ptr<twin::ControlChannel> channel, std::vector<int> links, long every);
  void record(const twin::Twin& data) override;
  void begin(const twin::Twin& data, long long steps) override;
  long every() const { return every_; }
  const std::vector<int>& links() const { return links_; }
  const std::vector<double>& t() const { return t_; }
  const std::vector<double>& position(std::size_t link, int axis) const { return pos_[3 * link + static_cast<std::size_t>(axis)]; }
  const std::vector<double>& error(int task) const { return err_[static_cast<std::size_t>(task)]; }
  const std::vector<double>& weight(int task) const { return weight_[static_cast<std::size_t>(task)]; }
  const std::vector<double>& distance(int task) const { return dist_[static_cast<std::size_t>(task)]; }
  double min_distance(int task) const { return min_d_[static_cast<std::size_t>(task)]; }
  double max_error(int task) const { return max_e_[static_cast<std::size_t>(task)]; }
  const Activations& activations(int task) const { return activations_[static_cast<std::size_t>(task)]; }

 private:
  std::shared_ptr<twin::ControlChannel> channel_;
  std::vector<int> links_;
  long every_ = 1;
  std::vector<double> t_;
  std::vector<std::vector<double>> pos_, err_, weight_, dist_;
  std::vector<double> min_d_, max_e_;
  std::vector<Activations> activations_;
};

}  // namespace tg::tuning
