#include "sensors/depth_noise.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace tg::sensors {

double quantization_step(double z, int width, const DepthNoise& n) {
  const double f = n.focal_640 * width / 640.0;
  return z * z * n.disparity_step / (f * n.baseline);
}

void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n, std::mt19937_64& rng) {
  std::vector<float> scratch;
  apply_depth_noise(frame, K, n, rng, scratch);
}

namespace {

// Standard normal deviates from 64 random bits: the inverse CDF tabulated at 4096 quantiles
// and interpolated with 20 more bits (tails cut at 3.7 sigma, which moves sigma by < 0.1 %).
// Several times faster than std::normal_distribution, which dominated the noise model.
class FastGauss {
 public:
  FastGauss() {
    for (int i = 0; i <= kN; ++i) table_[static_cast<std::size_t>(i)] = inverse_cdf((i + 0.5) / (kN + 1.0));
  }
  double operator()(std::mt19937_64& rng) const {
    const std::uint64_t r = rng();
    const std::size_t k = static_cast<std::size_t>(r >> 52);                 // 12 bits: the quantile
    const double f = static_cast<double>((r >> 32) & 0xFFFFF) / 1048576.0;  // 20 bits: between
    return table_[k] + f * (table_[k + 1] - table_[k]);
  }

 private:
  static constexpr int kN = 4096;
  // Acklam's rational approximation (relative error < 1.2e-9), refined by one Newton step.
  static double inverse_cdf(double p) {
    static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                               1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
    static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                               6.680131188771972e+01,  -1.328068155288572e+01};
    static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                               -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
    static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00};
    double x;
    if (p < 0.02425) {
      const double q = std::sqrt(-2 * std::log(p));
      x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    } else if (p > 1 - 0.02425) {
      const double q = std::sqrt(-2 * std::log(1 - p));
      x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    } else {
      const double q = p - 0.5, r = q * q;
      x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
          (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
    }
    const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
    return x - e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  }
  std::array<double, kN + 1> table_{};
};

}  // namespace

void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n, std::mt19937_64& rng,
                       std::vector<float>& scratch) {
  if (!n.enabled) return;
  static const FastGauss gauss;
  const int W = frame.width, H = frame.height;
  scratch.assign(frame.depth.begin(), frame.depth.end());
  const float* truth = scratch.data();
  const double cos2_max = std::pow(std::cos(n.max_incidence_deg * M_PI / 180.0), 2);
  const double fb = n.focal_640 * W / 640.0 * n.baseline;
  const double inv_step = 1.0 / n.disparity_step;
  const double jump = 1.0 - n.edge_jump;  // z - zn > edge_jump z  <=>  zn < (1 - edge_jump) z
  const double ifx = 1.0 / K.fx, ify = 1.0 / K.fy;
  for (int v = 0; v < H; ++v) {
    const double y = (v - K.cy) * ify;
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u);
      const double z = truth[i];
      bool drop = !(z >= n.min_range && z <= n.max_range);
      if (!drop && u > 0 && u + 1 < W && v > 0 && v + 1 < H) {
        const double zl = truth[i - 1], zr = truth[i + 1], zu = truth[i - static_cast<std::size_t>(W)],
                     zd = truth[i + static_cast<std::size_t>(W)];
        const double zmin = jump * z;
        // Shadows: a pixel behind a nearer neighbour (a depth jump) has no measurement.
        if ((zl > 0 && zl < zmin) || (zr > 0 && zr < zmin) || (zu > 0 && zu < zmin) || (zd > 0 && zd < zmin)) {
          drop = true;
        } else if (zl > 0 && zr > 0 && zu > 0 && zd > 0) {
          // Incidence from the neighbours' 3-D points: the surface normal against the viewing
          // ray, compared squared (no square roots).
          const double xl = (u - 1 - K.cx) * ifx, xr = (u + 1 - K.cx) * ifx, x = (u - K.cx) * ifx;
          const Vec3 du(xr * zr - xl * zl, y * (zr - zl), zr - zl);
          const Vec3 dv(x * (zd - zu), (v + 1 - K.cy) * ify * zd - (v - 1 - K.cy) * ify * zu, zd - zu);
          const Vec3 nrm = du.cross(dv);
          const Vec3 ray(x, y, 1.0);
          const double dot = nrm.dot(ray);
          if (dot * dot < cos2_max * nrm.squaredNorm() * ray.squaredNorm()) drop = true;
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
      const double q = std::nearbyint(fb / noisy * inv_step) * n.disparity_step;
      frame.depth[i] = static_cast<float>(q > 0.0 ? fb / q : 0.0);
    }
  }
}

}  // namespace tg::sensors
