// JSON out and in (engine/core/json): a metrics.json as a coexistence run writes it (about 60
// metrics, three simulations with their stage timings) and an X_volumes.json of `twinguard
// perceive` (20 volumes of 16 points). Run: build/tests/bench/json_bench
//   --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "core/json.h"

namespace {

// One entry of metrics.json's run.simulations, twelve stages with their timings.
void write_simulation(tg::JsonWriter& m) {
  m.begin_object();
  m.key("mode").value("dynamic");
  m.key("sim_time_s").value(13.0);
  m.key("steps").value(13000ll);
  m.key("real_time_factor").value(1.0530136);
  m.key("warnings").begin_object();
  m.key("non_finite_command").value(0ll).key("non_finite_state").value(0ll).key("velocity_clamped").value(3ll);
  m.end_object();
  m.key("stages").begin_object();
  for (const char* st : {"sense", "background", "self_filter", "cloud", "cluster", "volumes", "track", "distance", "control",
                         "safety", "act", "record"})
    m.key(st).begin_object().key("mean_ms").value(0.0123456789).key("std_ms").value(0.00456).key("max_ms").value(0.98765)
        .key("count").value(13000ll).end_object();
  m.end_object().end_object();
}

std::string metrics_json() {
  tg::JsonWriter m;
  m.begin_object();
  m.key("scene").value("/work/twinguard/scenes/coexistence.lua");
  m.key("seed").value(1ll);
  m.key("status").value("ok");
  m.key("metrics").begin_object();
  for (int k = 0; k < 50; ++k) m.key("metric_" + std::to_string(k) + "_m").value(0.001 * k + std::sqrt(2.0) * k);
  for (int k = 0; k < 5; ++k) m.key("flag_" + std::to_string(k)).value(k % 2 == 0);
  for (int k = 0; k < 5; ++k) m.key("timing_" + std::to_string(k) + "_ms").begin_array().value(1.25 * k).value(0.1 * k).value(3.5 * k).end_array();
  m.key("params").value("GA optimized");
  m.end_object();
  m.key("run").begin_object().key("wall_time_s").value(12.345678).key("simulations").begin_array();
  for (int s = 0; s < 3; ++s) write_simulation(m);
  m.end_array().end_object().end_object();
  return m.str();
}

std::string volumes_json() {
  tg::JsonWriter j;
  j.begin_object();
  j.key("input").value("rec/frame_1.png");
  j.key("volumes").begin_array();
  for (int v = 0; v < 20; ++v) {
    j.begin_object().key("track").value(static_cast<long long>(v)).key("radius").value(0.0123 * v);
    j.key("points").begin_array();
    for (int p = 0; p < 16; ++p) j.begin_array().value(0.1 * p + v).value(std::sin(p * 0.3)).value(std::cos(v * 0.7)).end_array();
    j.end_array().end_object();
  }
  j.end_array();
  j.end_object();
  return j.str();
}

void write(benchmark::State& bs, std::string (*make)()) {
  std::size_t bytes = 0;
  for (auto _ : bs) {
    const std::string s = make();
    bytes = s.size();
    benchmark::DoNotOptimize(s.data());
  }
  bs.SetBytesProcessed(static_cast<std::int64_t>(bs.iterations() * bytes));
}

void parse(benchmark::State& bs, std::string (*make)()) {
  const std::string text = make();
  for (auto _ : bs) {
    const tg::JsonValue v = tg::parse_json(text, "bench.json");
    benchmark::DoNotOptimize(v.members().size());
  }
  bs.SetBytesProcessed(static_cast<std::int64_t>(bs.iterations() * text.size()));
}

void BM_WriteMetrics(benchmark::State& bs) { write(bs, metrics_json); }
void BM_ParseMetrics(benchmark::State& bs) { parse(bs, metrics_json); }
void BM_WriteVolumes(benchmark::State& bs) { write(bs, volumes_json); }
void BM_ParseVolumes(benchmark::State& bs) { parse(bs, volumes_json); }

}  // namespace

BENCHMARK(BM_WriteMetrics);
BENCHMARK(BM_ParseMetrics);
BENCHMARK(BM_WriteVolumes);
BENCHMARK(BM_ParseVolumes);
BENCHMARK_MAIN();
