#pragma once
// Named, timed step stages (DESIGN.md): each stage of a step accumulates its wall time here.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <string_view>

namespace tg {

// In the order of a step (engine/twin/twin.h).
enum class Stage : int { Sense, Perceive, Volumes, Distance, Control, Safety, Record, Script, Act, View, Count };

constexpr std::array<std::string_view, static_cast<int>(Stage::Count)> kStageNames = {
    "sense", "perceive", "volumes", "distance", "control", "safety", "record", "script", "act", "view"};

struct StageStats {
  std::int64_t count = 0;
  double last_s = 0.0;
  double total_s = 0.0;
  double total_sq_s = 0.0;
  double max_s = 0.0;

  void add(double seconds) {
    ++count;
    last_s = seconds;
    total_s += seconds;
    total_sq_s += seconds * seconds;
    if (seconds > max_s) max_s = seconds;
  }
  double mean_s() const { return count ? total_s / static_cast<double>(count) : 0.0; }
  double stddev_s() const;
};

using StageTimings = std::array<StageStats, static_cast<int>(Stage::Count)>;

inline double now_seconds() {
  using clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

// Adds the time from construction to destruction to one stage.
class ScopedStage {
 public:
  ScopedStage(StageTimings& timings, Stage stage)
      : stats_(timings[static_cast<int>(stage)]), start_(now_seconds()) {}
  ~ScopedStage() { stats_.add(now_seconds() - start_); }
  ScopedStage(const ScopedStage&) = delete;
  ScopedStage& operator=(const ScopedStage&) = delete;

 private:
  StageStats& stats_;
  double start_;
};

// Adds the time from construction to destruction to one stage, less the time that other
// stages recorded in between (a scene callback that runs a control cycle itself, say).
class ExclusiveStage {
 public:
  ExclusiveStage(StageTimings& timings, Stage stage)
      : timings_(timings), stage_(stage), nested_(others()), start_(now_seconds()) {}
  ~ExclusiveStage() {
    const double elapsed = now_seconds() - start_;
    timings_[static_cast<int>(stage_)].add(std::max(0.0, elapsed - (others() - nested_)));
  }
  ExclusiveStage(const ExclusiveStage&) = delete;
  ExclusiveStage& operator=(const ExclusiveStage&) = delete;

 private:
  double others() const {
    double t = 0.0;
    for (int k = 0; k < static_cast<int>(Stage::Count); ++k)
      if (k != static_cast<int>(stage_)) t += timings_[static_cast<std::size_t>(k)].total_s;
    return t;
  }
  StageTimings& timings_;
  Stage stage_;
  double nested_, start_;
};

}  // namespace tg
