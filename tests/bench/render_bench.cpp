// Rendering the dual-arm cell headless (EGL; llvmpipe without a GPU): three 320 x 240 cameras
// and one 640 x 480 camera, with and without the depth noise model.
// Run: build/tests/bench/render_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "script/runtime.h"

namespace {

const char* kScene = R"(
local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
MODEL = tg.compile()
SIM = MODEL:new_state()
SIM:set_q(dual.home, "left")
SIM:set_q(dual.home, "right")
CAMS3 = {
  tg.camera{ width = 320, height = 240, eye = { 2.0, 0.0, 1.6 }, target = { 0.6, 0, 0.9 }, noise = NOISE },
  tg.camera{ width = 320, height = 240, eye = { 1.2, 1.6, 1.7 }, target = { 0.6, 0, 0.9 }, noise = NOISE },
  tg.camera{ width = 320, height = 240, eye = { 1.2, -1.6, 1.7 }, target = { 0.6, 0, 0.9 }, noise = NOISE },
}
CAM640 = tg.camera{ width = 640, height = 480, eye = { 2.0, 0.0, 1.6 }, target = { 0.6, 0, 0.9 }, noise = NOISE }
)";

void run(benchmark::State& bs, bool noise, bool three) {
  tg::script::RunOptions o;
  o.root = TWINGUARD_ROOT_DIR;
  tg::script::Runtime rt(o);
  try {
    rt.run_string(std::string("NOISE = ") + (noise ? "true" : "false") + "\n" + kScene, "=bench");
    rt.run_string(three ? "for _, c in ipairs(CAMS3) do c:capture(SIM) end" : "CAM640:capture(SIM)", "=warmup");
  } catch (const std::exception& e) {
    bs.SkipWithError(e.what());
    return;
  }
  const std::string code = three ? "for _, c in ipairs(CAMS3) do c:capture(SIM) end" : "CAM640:capture(SIM)";
  for (auto _ : bs) rt.run_string(code, "=frame");
}

void BM_ThreeCameras320x240_NoNoise(benchmark::State& bs) { run(bs, false, true); }
void BM_ThreeCameras320x240_Noise(benchmark::State& bs) { run(bs, true, true); }
void BM_OneCamera640x480_Noise(benchmark::State& bs) { run(bs, true, false); }
BENCHMARK(BM_ThreeCameras320x240_NoNoise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThreeCameras320x240_Noise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneCamera640x480_Noise)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
