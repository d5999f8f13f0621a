#include "tuning/episode.h"

#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

#include "core/error.h"

namespace tg::tuning {

namespace {
thread_local EpisodeObserver* t_observer = nullptr;
}

EpisodeObserver* set_thread_observer(EpisodeObserver* observer) {
  EpisodeObserver* before = t_observer;
  t_observer = observer;
  return before;
}

EpisodeRun run_episode(twin::Twin& data, double duration_s, twin::StepHooks* hooks, const std::function<void()>& check) {
  if (!(std::isfinite(duration_s) && duration_s >= 0.0)) throw Error("episode: duration must be a number >= 0");
  world::State& s = data.state();
  const long long steps = std::llround(duration_s / s.model().settings.dt());
  EpisodeRun r;
  data.begin_episode(steps);
  EpisodeObserver* const observer = t_observer;
  if (observer) observer->begin(data, duration_s);
  const double t0 = s.time();
  const double w0 = now_seconds();
  for (long long k = 0; k < steps; ++k) {
    if (check && (k & 255) == 0) check();
    if (!twin::step(s.model(), data, hooks)) {
      r.stopped = true;
      break;
    }
    ++r.steps;
    if (observer) observer->after_step(data);
    if (!s.q().allFinite()) throw Error("episode: the simulation state became non-finite at t = " + std::to_string(s.time()) + " s");
  }
  r.wall_s = now_seconds() - w0;
  r.t_end = s.time();
  r.sim_s = r.t_end - t0;
  return r;
}

void parallel_for(std::size_t n, int threads, const std::function<void(int, std::size_t)>& work) {
  if (threads < 1) throw Error("parallel_for: threads must be >= 1");
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex m;
  auto run = [&](int worker) {
    for (std::size_t i = next++; i < n; i = next++) {
      try {
        work(worker, i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(m);
        if (!failure) failure = std::current_exception();
        next = n;  // the others stop after their current item
      }
    }
  };
  if (threads == 1) {
    run(0);
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(run, t);
    for (auto& th : pool) th.join();
  }
  if (failure) std::rethrow_exception(failure);
}

}  // namespace tg::tuning
