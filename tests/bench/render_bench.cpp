// Rendering the demo scene (scenes/human_demo.lua's cell: both arms and a worker reaching over
// the table) headless (EGL; llvmpipe without a GPU): the paper's three 320 x 240 cameras and
// the single 640 x 480 camera, with and without the depth noise model, as one frame set into
// the cameras' own buffers, as the simulation loop renders them (sim:sense()).
// Run: build/tests/bench/render_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <random>

#include "core/heap.h"
#include "sensors/depth_noise.h"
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
  for _, c in ipairs(cameras.three{ noise = NOISE, images = IMAGES }) do SIM:attach_camera(c) end
else
  SIM:attach_camera(cameras.single{ noise = NOISE, images = IMAGES })
end
)";

// backend: the depth renderer (TWINGUARD_DEPTH_RENDERER: "auto" is the CPU rasterizer on
// llvmpipe); images: "depth" (perception cameras) or "all" (colour and ids too, always the GL).
void run(benchmark::State& bs, bool noise, bool three, const char* backend = "auto", const char* images = "depth") {
  tg::configure_heap();
  setenv("TWINGUARD_DEPTH_RENDERER", backend, 1);
  tg::script::RunOptions o;
  o.root = TWINGUARD_ROOT_DIR;
  tg::script::Runtime rt(o);
  const std::string code = "SIM:sense()";
  try {
    rt.run_string(std::string("NOISE = ") + (noise ? "true" : "false") + "\nTHREE = " + (three ? "true" : "false") +
                      "\nIMAGES = \"" + images + "\"\n" + kScene,
                  "=bench");
    rt.run_string(code, "=warmup");
  } catch (const std::exception& e) {
    bs.SkipWithError(e.what());
    return;
  }
  for (auto _ : bs) rt.run_string(code, "=frame");
}

void BM_ThreeCameras320x240_NoNoise(benchmark::State& bs) { run(bs, false, true); }
void BM_ThreeCameras320x240_NoNoise_GlDepth(benchmark::State& bs) { run(bs, false, true, "gl"); }
void BM_ThreeCameras320x240_Noise_GlDepth(benchmark::State& bs) { run(bs, true, true, "gl"); }
void BM_ThreeCameras320x240_Noise_AllImages(benchmark::State& bs) { run(bs, true, true, "gl", "all"); }
void BM_ThreeCameras320x240_Noise(benchmark::State& bs) { run(bs, true, true); }
void BM_OneCamera640x480_NoNoise(benchmark::State& bs) { run(bs, false, false); }
void BM_OneCamera640x480_Noise(benchmark::State& bs) { run(bs, true, false); }

// The noise model alone on one 320 x 240 image of a static cell (a floor, a wall, a table-like
// step): every pixel through the full model, and through the cache (the image unchanged, so
// every pixel after the second frame is cached).
tg::render::Frame noise_input() {
  tg::render::Frame f;
  f.width = 320;
  f.height = 240;
  f.depth.resize(320 * 240);
  for (int v = 0; v < 240; ++v)
    for (int u = 0; u < 320; ++u) {
      double z = v < 120 ? 3.2 : 3.2 - 0.012 * (v - 120);        // wall, then the floor coming closer
      if (u > 100 && u < 220 && v > 100 && v < 170) z = 1.6 + 0.002 * u;  // the table
      f.depth[static_cast<std::size_t>(v * 320 + u)] = static_cast<float>(z);
    }
  return f;
}

void noise(benchmark::State& bs, bool cached) {
  const tg::render::Frame truth = noise_input();
  tg::render::Frame f = truth;
  tg::render::Intrinsics K;
  std::mt19937_64 rng(1);
  std::vector<float> scratch;
  tg::sensors::DepthNoiseCache cache;
  for (auto _ : bs) {
    f.depth = truth.depth;
    if (cached) tg::sensors::apply_depth_noise(f, K, tg::sensors::DepthNoise{}, rng, cache);
    else tg::sensors::apply_depth_noise(f, K, tg::sensors::DepthNoise{}, rng, scratch);
    benchmark::DoNotOptimize(f.depth.data());
  }
}
void BM_DepthNoise320x240_Full(benchmark::State& bs) { noise(bs, false); }
void BM_DepthNoise320x240_Cached(benchmark::State& bs) { noise(bs, true); }

// Through the cache as in an episode: the static cell cached, and a slanted 90 x 110 px object
// (a person's size at 2.5 m) whose depth changes every frame, so that its pixels and their
// neighbours (about 10,300) take the full model: somewhat more than a camera of the coexistence
// scene sees move (4,600 to 9,100 per frame).
void BM_DepthNoise320x240_CachedMoving(benchmark::State& bs) {
  const tg::render::Frame truth = noise_input();
  tg::render::Frame f = truth;
  tg::render::Intrinsics K;
  std::mt19937_64 rng(1);
  tg::sensors::DepthNoiseCache cache;
  long long frame = 0;
  for (auto _ : bs) {
    bs.PauseTiming();
    f.depth = truth.depth;
    const float shift = 0.001f * static_cast<float>(frame++ % 64);
    for (int v = 70; v < 180; ++v)
      for (int u = 120; u < 210; ++u) f.depth[static_cast<std::size_t>(v * 320 + u)] = 2.4f + 0.003f * static_cast<float>(u - 120) + shift;
    bs.ResumeTiming();
    tg::sensors::apply_depth_noise(f, K, tg::sensors::DepthNoise{}, rng, cache);
    benchmark::DoNotOptimize(f.depth.data());
  }
  bs.counters["full_px_per_frame"] = static_cast<double>(cache.full) / static_cast<double>(std::max(1LL, cache.frames));
}

}  // namespace

BENCHMARK(BM_DepthNoise320x240_Full)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DepthNoise320x240_Cached)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DepthNoise320x240_CachedMoving)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThreeCameras320x240_NoNoise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThreeCameras320x240_Noise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThreeCameras320x240_NoNoise_GlDepth)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThreeCameras320x240_Noise_GlDepth)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThreeCameras320x240_Noise_AllImages)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneCamera640x480_NoNoise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneCamera640x480_Noise)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
