#pragma once
// Named, timed step stages (DESIGN.md): each stage of a step accumulates its wall time here.
#include <array>
#include <chrono>
#include <cstdint>
#include <string_view>

namespace tg {

enum class Stage : int { Sense, Perceive, Volumes, Distance, Control, Act, Record, Count };

constexpr std::array<std::string_view, static_cast<int>(Stage::Count)> kStageNames = {
    "sense", "perceive", "volumes", "distance", "control", "act", "record"};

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

}  // namespace tg
