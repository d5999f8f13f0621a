#pragma once
// The episode loop, once: a simulation stepped for a duration by the twin's step (each step's
// stages timed), with a check between steps (deadlines, interrupts), and the batch evaluation of
// many episodes on worker threads.
#include <functional>

#include "twin/twin.h"

namespace tg::tuning {

// Watches every episode that run_episode steps on one thread (the dashboard's live view): begin()
// before the first step, after_step() after each. after_step may block (pause, pacing to real
// time) or throw tg::Error to end the episode, which then fails with that message.
struct EpisodeObserver {
  virtual ~EpisodeObserver() = default;
  virtual void begin(twin::Twin& /*data*/, double /*duration_s*/) {}
  virtual void after_step(twin::Twin& data) = 0;
};
// The observer of this thread's episodes (nullptr: none); not owned. Returns the previous one.
EpisodeObserver* set_thread_observer(EpisodeObserver* observer);

struct EpisodeRun {
  long long steps = 0;     // steps done
  bool stopped = false;    // the script hook ended it early
  double wall_s = 0.0;     // wall time of the loop
  double sim_s = 0.0;      // simulated time of this run: the state's time at the end less at the start
  double t_end = 0.0;      // the state's time at the end (a state run before starts later than 0)
};

// round(duration / dt) steps of twin::step. `check` runs before every 256th step (it throws to
// abort); a state that turns non-finite is a tg::Error (a tuning run then scores 0).
EpisodeRun run_episode(twin::Twin& data, double duration_s, twin::StepHooks* hooks = nullptr,
                       const std::function<void()>& check = {});

// Calls work(worker, item) for items 0..n-1 on `threads` threads (worker 0..threads-1, each
// worker's items in increasing order); the caller's thread is worker 0 when threads == 1. The
// first exception a worker throws is rethrown here after every thread has stopped.
void parallel_for(std::size_t n, int threads, const std::function<void(int worker, std::size_t item)>& work);

}  // namespace tg::tuning
