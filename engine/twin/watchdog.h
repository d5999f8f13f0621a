#pragma once
// The perception watchdog of the safety layer: from the frame sets a PerceptionUnit perceives
// and its cameras' frames (their stamps, deliveries and valid pixels), the health of the
// obstacles the controller sees (control/health.h):
//
//   Fresh  the newest usable frame set is at most max_age_s old
//   Stale  it is older (frames dropped, frozen — their stamp does not advance — or late)
//   Lost   a camera has delivered no usable frame for lost_after_s (dropout; a frame with fewer
//          valid depth pixels than min_valid_fraction of its background, e.g. all NaN)
//
// and how much the data's age adds to the safety layer's reaction time. It reads only the
// unit's public API and the cameras' accessors; call update() once per step (or at least per
// frame tick) after the step's sense and perceive stages, with the simulation time. No
// allocation after construction; the same inputs give the same verdicts.
#include <span>
#include <vector>

#include "control/health.h"
#include "twin/twin.h"

namespace tg::twin {

struct WatchdogParams {
  double max_age_s = 0.1;           // newest perceived frame set older than this -> Stale (3 frames at 30 Hz)
  double lost_after_s = 0.5;        // a camera with no usable frame for this long -> Lost
  double min_valid_fraction = 0.5;  // a frame with fewer valid depth pixels than this fraction of its background is unusable
};

// tg::Error for times that are not finite and > 0, lost_after_s < max_age_s, or a fraction
// outside [0, 1].
void validate(const WatchdogParams& params);

// Why a camera is not delivering fresh, usable frames (its latest frame at the last update).
enum class CameraIssue { None, Waiting, NoFrame, Frozen, Late, Invalid };
// "ok", "waiting", "no_frame", "frozen", "late", "invalid".
const char* camera_issue_name(CameraIssue issue);

struct CameraWatch {
  CameraIssue issue = CameraIssue::Waiting;  // Waiting: no frame yet
  double last_usable_t = 0.0;  // delivery time of its last usable frame (the first update's t before one)
  double stamp = -1.0;         // render time of its latest frame
  double valid_fraction = 0.0;  // of its latest frame: valid pixels / its background's
  bool lost = false;
};

class Watchdog {
 public:
  // Per-camera state for the unit's cameras. tg::Error for params validate() rejects.
  explicit Watchdog(const PerceptionUnit& unit, const WatchdogParams& params = {});

  // The verdict at time t (s, not decreasing from one call to the next). tg::Error for a unit
  // with another number of cameras or a time before the last update's.
  void update(double t, const PerceptionUnit& unit);
  // Starts over (a new episode): the next update is the first.
  void reset();

  control::PerceptionHealth health() const { return health_; }
  // Age of the newest usable frame set perceived (s; the oldest stamp in that set).
  double age_s() const { return age_; }
  // How much older than nominal (one frame period of the slowest camera) the newest usable
  // frame set is or will be before the next one can arrive: max(0, its delivery - its stamp,
  // age - period). 0 with healthy cameras; the latency of late frames; the time since the last
  // fresh set when frames are dropped or frozen.
  double extra_latency_s() const { return extra_; }
  // Time spent Stale, time spent Lost, and the episodes of each (a Fresh -> Stale or Lost
  // transition is a stale episode; any transition into Lost a lost episode).
  double time_stale_s() const { return time_stale_; }
  double time_lost_s() const { return time_lost_; }
  long long stale_episodes() const { return stale_episodes_; }
  long long lost_episodes() const { return lost_episodes_; }
  // Per camera, in the unit's order.
  std::span<const CameraWatch> cameras() const { return cameras_; }
  const WatchdogParams& params() const { return params_; }

 private:
  WatchdogParams params_;
  std::vector<CameraWatch> cameras_;
  std::vector<long long> frames_seen_;  // per camera: frame_count at the last update
  std::vector<bool> usable_;            // per camera: its latest frame is usable
  double period_ = 0.0;                 // the slowest camera's frame period
  bool started_ = false;
  double t_ = 0.0;
  long long sets_seen_ = 0;  // unit.updates() at the last update
  double set_stamp_ = 0.0, set_received_ = 0.0;  // the newest usable frame set
  double age_ = 0.0, extra_ = 0.0;
  control::PerceptionHealth health_ = control::PerceptionHealth::Fresh;
  double time_stale_ = 0.0, time_lost_ = 0.0;
  long long stale_episodes_ = 0, lost_episodes_ = 0;
};

}  // namespace tg::twin
