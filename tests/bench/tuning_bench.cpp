// One step_pole episode (10 s simulated, 1 kHz physics and control) in both modes, through the
// same worker path the GA uses. Run: build/tests/bench/tuning_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "script/runtime.h"

namespace {

void episode(benchmark::State& bs, const char* mode) {
  tg::script::RunOptions o;
  o.scene_path = std::string(TWINGUARD_ROOT_DIR) + "/scenes/step_pole.lua";
  o.root = TWINGUARD_ROOT_DIR;
  o.tuning = true;
  o.sets = {"duration=10", std::string("mode=") + mode};
  tg::script::Runtime rt(o);
  rt.run();
  double f = 0.0;
  for (auto _ : bs) {
    const auto r = rt.run_episode({}, 600.0);
    if (!r.failure.empty()) bs.SkipWithError(r.failure.c_str());
    const double v = r.f;
    benchmark::DoNotOptimize(v);
    f = v;
  }
  bs.SetLabel("f " + std::to_string(f));
  bs.counters["real_time_factor"] = benchmark::Counter(10.0 * static_cast<double>(bs.iterations()), benchmark::Counter::kIsRate);
}

void BM_StepPoleEpisode10s_Kinematic(benchmark::State& bs) { episode(bs, "kinematic"); }
void BM_StepPoleEpisode10s_Dynamic(benchmark::State& bs) { episode(bs, "dynamic"); }
BENCHMARK(BM_StepPoleEpisode10s_Kinematic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StepPoleEpisode10s_Dynamic)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
