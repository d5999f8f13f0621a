#include "sensors/depth_noise.h"

#include <cmath>
#include <vector>

namespace tg::sensors {

double quantization_step(double z, int width, const DepthNoise& n) {
  const double f = n.focal_640 * width / 640.0;
  return z * z * n.disparity_step / (f * n.baseline);
}

void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n, std::mt19937_64& rng) {
  if (!n.enabled) return;
  const int W = frame.width, H = frame.height;
  const std::vector<float> truth = frame.depth;
  auto at = [&](int u, int v) { return truth[static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u)]; };
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double cos_max = std::cos(n.max_incidence_deg * M_PI / 180.0);
  const double f = n.focal_640 * W / 640.0;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u);
      const double z = truth[i];
      bool drop = !(z >= n.min_range && z <= n.max_range);
      // Shadows: a pixel behind a nearer neighbour (a depth jump) has no measurement.
      if (!drop && u > 0 && u + 1 < W && v > 0 && v + 1 < H) {
        for (const auto& [du, dv] : {std::pair{-1, 0}, std::pair{1, 0}, std::pair{0, -1}, std::pair{0, 1}}) {
          const double zn = at(u + du, v + dv);
          if (zn > 0.0 && z - zn > n.edge_jump * z) drop = true;
        }
        if (!drop) {
          // Incidence from the neighbours' 3-D points: the surface normal against the viewing ray.
          if (at(u + 1, v) > 0 && at(u - 1, v) > 0 && at(u, v + 1) > 0 && at(u, v - 1) > 0) {
            auto point = [&](int uu, int vv) {
              const double zz = at(uu, vv);
              return Vec3((uu - K.cx) / K.fx * zz, (vv - K.cy) / K.fy * zz, zz);
            };
            const Vec3 nrm = (point(u + 1, v) - point(u - 1, v)).cross(point(u, v + 1) - point(u, v - 1)).normalized();
            const Vec3 ray = point(u, v).normalized();
            if (std::abs(nrm.dot(ray)) < cos_max) drop = true;
          }
        }
      }
      if (drop) {
        frame.depth[i] = 0.0f;
        if (!frame.ids.empty()) frame.ids[i] = 0;
        continue;
      }
      // Axial noise, then quantization of the disparity.
      const double sigma = n.sigma_a + n.sigma_b * (z - 0.4) * (z - 0.4);
      const double noisy = z + sigma * gauss(rng);
      const double disparity = f * n.baseline / noisy;
      const double q = std::round(disparity / n.disparity_step) * n.disparity_step;
      frame.depth[i] = static_cast<float>(q > 0.0 ? f * n.baseline / q : 0.0);
    }
}

}  // namespace tg::sensors
