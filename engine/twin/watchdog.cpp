#include "twin/watchdog.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace tg::twin {

void validate(const WatchdogParams& p) {
  auto positive = [](double v, const char* what) {
    if (!(std::isfinite(v) && v > 0.0))
      throw Error(std::string("watchdog: ") + what + " must be a finite number > 0 (s), got " + std::to_string(v));
  };
  positive(p.max_age_s, "max_age_s");
  positive(p.lost_after_s, "lost_after_s");
  if (p.lost_after_s < p.max_age_s)
    throw Error("watchdog: lost_after_s (" + std::to_string(p.lost_after_s) + " s) must not be below max_age_s (" +
                std::to_string(p.max_age_s) + " s)");
  if (!(std::isfinite(p.min_valid_fraction) && p.min_valid_fraction >= 0.0 && p.min_valid_fraction <= 1.0))
    throw Error("watchdog: min_valid_fraction must be in [0, 1], got " + std::to_string(p.min_valid_fraction));
}

const char* camera_issue_name(CameraIssue issue) {
  switch (issue) {
    case CameraIssue::None: return "ok";
    case CameraIssue::Waiting: return "waiting";
    case CameraIssue::NoFrame: return "no_frame";
    case CameraIssue::Frozen: return "frozen";
    case CameraIssue::Late: return "late";
    case CameraIssue::Invalid: return "invalid";
  }
  return "?";
}

Watchdog::Watchdog(const PerceptionUnit& unit, const WatchdogParams& params) : params_(params) {
  validate(params_);
  const std::size_t n = unit.cameras().size();
  cameras_.resize(n);
  frames_seen_.resize(n);
  usable_.resize(n);
  for (const auto& c : unit.cameras()) period_ = std::max(period_, 1.0 / c->spec().rate_hz);
  reset();
}

void Watchdog::reset() {
  started_ = false;
  std::fill(cameras_.begin(), cameras_.end(), CameraWatch{});
  std::fill(frames_seen_.begin(), frames_seen_.end(), 0);
  std::fill(usable_.begin(), usable_.end(), false);
  t_ = 0.0;
  sets_seen_ = 0;
  set_stamp_ = set_received_ = 0.0;
  age_ = extra_ = 0.0;
  health_ = control::PerceptionHealth::Fresh;
  time_stale_ = time_lost_ = 0.0;
  stale_episodes_ = lost_episodes_ = 0;
}

void Watchdog::update(double t, const PerceptionUnit& unit) {
  const auto& cams = unit.cameras();
  if (cams.size() != cameras_.size())
    throw Error("watchdog: made for " + std::to_string(cameras_.size()) + " cameras, the perception has " +
                std::to_string(cams.size()));
  if (!std::isfinite(t)) throw Error("watchdog: update time is not finite");
  if (started_ && t < t_)
    throw Error("watchdog: update at t = " + std::to_string(t) + " s is before the last one (" + std::to_string(t_) +
                " s); reset() starts over");
  // The health decided at the last update held until now.
  if (started_) {
    if (health_ == control::PerceptionHealth::Stale) time_stale_ += t - t_;
    if (health_ == control::PerceptionHealth::Lost) time_lost_ += t - t_;
  } else {
    // A grace period from the first update: no camera is lost and no set is old before it.
    started_ = true;
    for (CameraWatch& w : cameras_) w.last_usable_t = t;
    set_stamp_ = set_received_ = t;
  }
  t_ = t;

  // The cameras' deliveries since the last update: is their latest frame usable?
  const perception::Perception& chain = unit.chain();
  bool lost = false;
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const sensors::Camera& c = *cams[i];
    CameraWatch& w = cameras_[i];
    const long long n = c.frame_count();
    if (n > frames_seen_[i]) {
      frames_seen_[i] = n;
      const render::Intrinsics& K = c.spec().K;
      const long long bg = chain.has_background() ? chain.background_pixels(static_cast<int>(i)) : 0;
      const double all = bg > 0 ? static_cast<double>(bg) : static_cast<double>(K.width) * K.height;
      w.valid_fraction = static_cast<double>(c.valid_pixels()) / all;
      w.stamp = c.stamp();
      usable_[i] = w.valid_fraction >= params_.min_valid_fraction;
      if (usable_[i]) w.last_usable_t = std::max(w.last_usable_t, c.last_time());
    }
    const double period = 1.0 / c.spec().rate_hz;
    if (n == 0) w.issue = CameraIssue::Waiting;
    else if (t - c.last_time() > 1.5 * period) w.issue = CameraIssue::NoFrame;  // a tick went by without a frame
    else if (!usable_[i]) w.issue = CameraIssue::Invalid;
    else if (!c.fresh()) w.issue = CameraIssue::Frozen;
    else if (c.last_time() - c.stamp() > 1e-6) w.issue = CameraIssue::Late;
    else w.issue = CameraIssue::None;
    w.lost = t - w.last_usable_t > params_.lost_after_s;
    lost = lost || w.lost;
  }

  // A new frame set perceived: it is the newest usable one when all its frames are usable and
  // its oldest frame is newer than that of the last one (frozen frames leave it as it was).
  if (unit.updates() > sets_seen_) {
    sets_seen_ = unit.updates();
    bool all_usable = true;
    double oldest = t, received = -1.0;
    for (std::size_t i = 0; i < cams.size(); ++i) {
      all_usable = all_usable && usable_[i];
      oldest = std::min(oldest, cams[i]->stamp());
      received = std::max(received, cams[i]->last_time());
    }
    if (all_usable && oldest > set_stamp_) {
      set_stamp_ = oldest;
      set_received_ = received;
    }
  }
  age_ = t - set_stamp_;
  extra_ = std::max({0.0, set_received_ - set_stamp_, age_ - period_});

  const control::PerceptionHealth before = health_;
  health_ = lost                                ? control::PerceptionHealth::Lost
            : age_ > params_.max_age_s + 1e-9 ? control::PerceptionHealth::Stale
                                                : control::PerceptionHealth::Fresh;
  if (before == control::PerceptionHealth::Fresh && health_ != control::PerceptionHealth::Fresh) ++stale_episodes_;
  if (before != control::PerceptionHealth::Lost && health_ == control::PerceptionHealth::Lost) ++lost_episodes_;
}

}  // namespace tg::twin
