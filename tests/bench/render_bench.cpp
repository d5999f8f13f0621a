// Rendering the demo scene (scenes/human_demo.lua's cell: both arms and a worker reaching over
// the table) headless (EGL; llvmpipe without a GPU): the paper's three 320 x 240 cameras and
// the single 640 x 480 camera, with and without the depth noise model, as one frame set into
// the cameras' own buffers, as the simulation loop renders them (sim:sense()).
// Run: build/tests/bench/render_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "core/heap.h"
#include "script/runtime.h"

namespace {

const char* kScene = R"(
local dual = require("dual_arm")
local cameras = require("cameras")
dual.build{ mode = "kinematic" }
tg.add_human{ name = "worker", xyz = { 2.6, -1.7, 0 }, heading_deg = 135 }
MODEL = tg.compile()
SIM = MODEL:new_state()
SIM:set_q(dual.home, "left")
SIM:set_q(dual.home, "right")
local w = SIM:human("worker")
w:walk_to({ 1.55, -0.45 }, 1.6)
w:turn(180, 0.6)
w:reach("right", { 1.0, -0.25, 0.95 }, 1.0)
SIM:run(4.0)
if THREE then
  for _, c in ipairs(cameras.three{ noise = NOISE }) do SIM:attach_camera(c) end
else
  SIM:attach_camera(cameras.single{ noise = NOISE })
end
)";

void run(benchmark::State& bs, bool noise, bool three) {
  tg::configure_heap();
  tg::script::RunOptions o;
  o.root = TWINGUARD_ROOT_DIR;
  tg::script::Runtime rt(o);
  const std::string code = "SIM:sense()";
  try {
    rt.run_string(std::string("NOISE = ") + (noise ? "true" : "false") + "\nTHREE = " + (three ? "true" : "false") + "\n" + kScene,
                  "=bench");
    rt.run_string(code, "=warmup");
  } catch (const std::exception& e) {
    bs.SkipWithError(e.what());
    return;
  }
  for (auto _ : bs) rt.run_string(code, "=frame");
}

void BM_ThreeCameras320x240_NoNoise(benchmark::State& bs) { run(bs, false, true); }
void BM_ThreeCameras320x240_Noise(benchmark::State& bs) { run(bs, true, true); }
void BM_OneCamera640x480_NoNoise(benchmark::State& bs) { run(bs, false, false); }
void BM_OneCamera640x480_Noise(benchmark::State& bs) { run(bs, true, false); }

}  // namespace

BENCHMARK(BM_ThreeCameras320x240_NoNoise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThreeCameras320x240_Noise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneCamera640x480_NoNoise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneCamera640x480_Noise)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
