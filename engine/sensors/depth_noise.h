#pragma once
// A structured-light depth noise model of the ASUS Xtion / Kinect class (published figures in
// DESIGN.md): valid range, axial noise growing with z^2 (Nguyen, Izadi & Lovell 2012), disparity
// quantization (1/8 px, 7.5 cm baseline), and missing depth at discontinuities and on grazing
// surfaces. Seeded: the same seed gives the same images.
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

// Depth quantization step at distance z for a camera of the given width: z^2 dd / (f b).
double quantization_step(double z, int width, const DepthNoise& noise);

}  // namespace tg::sensors
