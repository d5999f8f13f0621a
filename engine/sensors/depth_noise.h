#pragma once
// A structured-light depth noise model of the ASUS Xtion / Kinect class (published figures in
// DESIGN.md): valid range, axial noise growing with z^2 (Nguyen, Izadi & Lovell 2012), disparity
// quantization (1/8 px, 7.5 cm baseline), and missing depth at discontinuities and on grazing
// surfaces. Seeded: the same seed gives the same images.
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "render/scene.h"

namespace tg::sensors {

struct DepthNoise {
  bool enabled = true;
  double min_range = 0.8, max_range = 3.5;   // m; outside: no measurement (0)
  double sigma_a = 0.0012, sigma_b = 0.0019;  // sigma_z = a + b (z - 0.4)^2, m
  double baseline = 0.075;                    // m
  double focal_640 = 580.0;                   // px at 640 x 480 (scaled with the width)
  double disparity_step = 0.125;              // px
  double edge_jump = 0.05;                    // relative depth jump that shadows the far side
  double max_incidence_deg = 75.0;            // steeper surfaces return nothing
};

// Applies the model to frame.depth in place (and clears ids where depth was removed).
void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& noise, std::mt19937_64& rng);
// The same with a caller-owned copy buffer (no allocation once it has grown).
void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& noise, std::mt19937_64& rng,
                       std::vector<float>& scratch);

// What the model needs per pixel of a camera whose true depth does not change from frame to
// frame (the static cell seen by a fixed camera): given the true depths of a pixel and of its
// four neighbours, the model's output is one of a few disparity levels (at most eight are
// cached), with probabilities fixed by z. The cache keeps them per pixel, so that such a pixel
// costs one 15-bit random number (from a SplitMix64 stream seeded once per frame by the
// camera's generator) instead of a Gaussian deviate, two divisions and the neighbourhood tests.
// Pixels whose neighbourhood differs from the cached one (whatever moves) take the full model;
// a pixel whose true depth stays the same over two frames is cached anew. The output
// distribution is the model's to within 2^-15 in each level's probability.
struct DepthNoiseCache {
  int width = 0, height = 0;
  std::array<double, 13> key{};      // the intrinsics and noise parameters the entries were made for
  std::vector<float> truth;         // the true depth each pixel's entry was made from
  std::vector<float> previous;      // the true depth of the last frame (during a call: of this one)
  std::vector<std::uint16_t> level;  // per pixel: the highest disparity level (0: no measurement; 0xFFFF: not cached)
  std::vector<std::int16_t> cut;     // 7 thresholds between the levels (15 bits, stored minus 1), each over all pixels
  int cuts_used = 0;                  // the most thresholds any entry uses
  std::vector<float> depth_of_level;  // metric depth of each disparity level
  std::vector<std::uint8_t> changed;  // per pixel, this frame: truth differs from the cached one
  std::vector<std::uint8_t> held;     // per pixel, this frame: it differs and held over two frames
  std::vector<int> updated;           // pixels cached anew this frame
  std::vector<std::uint8_t> remake;   // per pixel: its entry is made again this frame (all 0 between frames)
  std::vector<std::int16_t> row_random;   // per row: random numbers (15 bits)
  std::vector<std::uint16_t> row_level;   // per row: levels below the top
  std::vector<std::uint8_t> row_full;                // per row: pixels through the full model
  long long frames = 0, fast = 0, full = 0;          // frames, and pixels through each path, since the cache began
};

// The same model through a cache (see DepthNoiseCache), which also keeps the frame's true
// depths (no copy buffer). Gives the same distribution of images as the uncached call, from a
// different use of the random stream.
void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& noise, std::mt19937_64& rng,
                       DepthNoiseCache& cache);

// Depth quantization step at distance z for a camera of the given width: z^2 dd / (f b).
double quantization_step(double z, int width, const DepthNoise& noise);

}  // namespace tg::sensors
