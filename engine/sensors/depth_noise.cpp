#include "sensors/depth_noise.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "core/cpu.h"
#include "core/flags.h"

#if TG_HAVE_AVX2_BUILD
#include <immintrin.h>
#endif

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
  template <class Generator>
  double operator()(Generator& rng) const {
    const std::uint64_t r = rng();
    const std::size_t k = static_cast<std::size_t>(r >> 52);                 // 12 bits: the quantile
    const double f = static_cast<double>((r >> 32) & 0xFFFFF) / 1048576.0;  // 20 bits: between
    return table_[k] + f * (table_[k + 1] - table_[k]);
  }
  // P(g < b) for the deviates operator() gives: their quantile function is the table,
  // interpolated linearly, so the distribution function is piecewise linear between its nodes.
  double cdf(double b) const {
    if (b <= table_[0]) return 0.0;
    if (b >= table_[kN]) return 1.0;
    const auto it = std::upper_bound(table_.begin(), table_.end(), b);
    const std::size_t k = static_cast<std::size_t>(it - table_.begin()) - 1;
    return (static_cast<double>(k) + (b - table_[k]) / (table_[k + 1] - table_[k])) / kN;
  }
  double lowest() const { return table_[0]; }
  double highest() const { return table_[kN]; }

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

// The model's constants for one camera, and its two per-pixel parts: whether a pixel has no
// measurement (range, shadow, incidence), and the noisy depth of one that has.
struct PixelModel {
  const DepthNoise& n;
  int W, H;
  double cos2_max, fb, inv_step, jump, ifx, ify, cx, cy;
  PixelModel(const render::Intrinsics& K, const DepthNoise& noise, int w, int h)
      : n(noise),
        W(w),
        H(h),
        cos2_max(std::pow(std::cos(noise.max_incidence_deg * M_PI / 180.0), 2)),
        fb(noise.focal_640 * w / 640.0 * noise.baseline),
        inv_step(1.0 / noise.disparity_step),
        jump(1.0 - noise.edge_jump),  // z - zn > edge_jump z  <=>  zn < (1 - edge_jump) z
        ifx(1.0 / K.fx),
        ify(1.0 / K.fy),
        cx(K.cx),
        cy(K.cy) {}

  bool dropped(const float* truth, int u, int v, std::size_t i) const {
    const double z = truth[i];
    if (!(z >= n.min_range && z <= n.max_range)) return true;
    if (!(u > 0 && u + 1 < W && v > 0 && v + 1 < H)) return false;
    const double zl = truth[i - 1], zr = truth[i + 1], zu = truth[i - static_cast<std::size_t>(W)],
                 zd = truth[i + static_cast<std::size_t>(W)];
    const double zmin = jump * z;
    // Shadows: a pixel behind a nearer neighbour (a depth jump) has no measurement.
    if ((zl > 0 && zl < zmin) || (zr > 0 && zr < zmin) || (zu > 0 && zu < zmin) || (zd > 0 && zd < zmin)) return true;
    if (!(zl > 0 && zr > 0 && zu > 0 && zd > 0)) return false;
    bool steep;
    grazing(static_cast<double>(u), v, zl, zr, zu, zd, steep);
    return steep;
  }
  // Incidence from the neighbours' 3-D points: the surface normal against the viewing ray,
  // compared squared (no square roots). Written out in scalars, in the order of the Eigen
  // expressions it replaced (du x dv, then dots summed left to right): the same bits, without
  // the packet shuffles. T is double (u a pixel's column) or a vector of them (four columns,
  // each lane the same arithmetic); steep is true (or -1) where the surface is too steep.
  template <class T, class B>
  TG_ALWAYS_INLINE void grazing(const T& u, int v, const T& zl, const T& zr, const T& zu, const T& zd, B& steep) const {
    const double y = (v - cy) * ify;
    const T xl = (u - 1.0 - cx) * ifx, xr = (u + 1.0 - cx) * ifx, x = (u - cx) * ifx;  // u - 1, u + 1: exact
    const T ux = xr * zr - xl * zl, uy = y * (zr - zl), uz = zr - zl;
    const T vx = x * (zd - zu), vy = (v + 1 - cy) * ify * zd - (v - 1 - cy) * ify * zu, vz = zd - zu;
    const T nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    const T dot = nx * x + ny * y + nz * 1.0;
    const T nn = nx * nx + ny * ny + nz * nz, rr = x * x + y * y + 1.0 * 1.0;
    steep = dot * dot < cos2_max * nn * rr;
  }
  // dropped() of the four pixels (u, v) to (u + 3, v), side by side: each lane the scalar
  // expression's IEEE arithmetic in its order. Only for pixels away from the image's border
  // (1 <= u, u + 4 < W, 0 < v < H - 1), whose four neighbours are all in the image. A lane is
  // nonzero where the pixel is dropped. (Vectors pass by reference: the baseline build has no
  // AVX registers to pass them in.)
  typedef double D4 __attribute__((vector_size(32)));
  typedef std::int64_t L4 __attribute__((vector_size(32)));
  typedef float F4 __attribute__((vector_size(16)));
  TG_ALWAYS_INLINE static void load4(const float* p, D4& out) {
    F4 f;
    std::memcpy(&f, p, sizeof f);
    out = __builtin_convertvector(f, D4);
  }
  TG_ALWAYS_INLINE void dropped4(const float* truth, int u, int v, std::size_t i, std::int64_t (&drop)[4]) const {
    const std::size_t Ws = static_cast<std::size_t>(W);
    D4 z, zl, zr, zu, zd;
    load4(truth + i, z);
    load4(truth + i - 1, zl);
    load4(truth + i + 1, zr);
    load4(truth + i - Ws, zu);
    load4(truth + i + Ws, zd);
    const L4 in_range = (z >= n.min_range) & (z <= n.max_range);
    const D4 zmin = jump * z;
    const L4 shadow = ((zl > 0) & (zl < zmin)) | ((zr > 0) & (zr < zmin)) | ((zu > 0) & (zu < zmin)) | ((zd > 0) & (zd < zmin));
    const L4 all_valid = (zl > 0) & (zr > 0) & (zu > 0) & (zd > 0);
    const D4 uu = D4{0.0, 1.0, 2.0, 3.0} + static_cast<double>(u);  // exact: small integers
    L4 steep;
    grazing(uu, v, zl, zr, zu, zd, steep);
    const L4 d = ~in_range | shadow | (all_valid & steep);
    std::memcpy(drop, &d, sizeof drop);
  }
  double sigma(double z) const { return n.sigma_a + n.sigma_b * (z - 0.4) * (z - 0.4); }
  // Axial noise (g a standard normal deviate), then quantization of the disparity.
  long long level(double z, double g) const { return static_cast<long long>(round_even(fb / (z + sigma(z) * g) * inv_step)); }
  // std::nearbyint in the default rounding mode (to nearest, ties to even), without its libm
  // call where |x| < 2^51: adding and subtracting 1.5 * 2^52 leaves x rounded to an integer.
  static double round_even(double x) {
    constexpr double kShift = 6755399441055744.0;  // 1.5 * 2^52
    if (!(std::fabs(x) < 2251799813685248.0)) return std::nearbyint(x);
    return (x + kShift) - kShift;  // not folded: the build keeps IEEE semantics (no -ffast-math)
  }
  float depth_of_level(long long k) const {
    const double q = static_cast<double>(k) * n.disparity_step;
    return static_cast<float>(q > 0.0 ? fb / q : 0.0);
  }
};

const FastGauss& fast_gauss() {
  static const FastGauss gauss;
  return gauss;
}

// Vigna's SplitMix64: 64 random bits in a few instructions, from any seed.
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t operator()() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
};


constexpr std::uint16_t kNotCached = 0xFFFF;
constexpr std::uint16_t kNever = 0x8000;  // a cut no 15-bit number reaches
constexpr int kMaxLevels = 8;
constexpr int kCuts = kMaxLevels - 1;

// The entry of pixel (u, v) from the cached true depths: its highest level and the cuts
// between it and the levels below (stored cut by cut, each over all pixels, so that the
// sampling runs along a row in vector registers).
void make_entry(const PixelModel& M, DepthNoiseCache& c, int u, int v) {
  const std::size_t N = c.level.size();
  const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(M.W) + static_cast<std::size_t>(u);
  std::uint16_t cut[kCuts];
  std::fill(cut, cut + kCuts, kNever);
  auto store = [&](std::uint16_t top) {
    c.level[i] = top;
    // Stored as cut - 1 in 16 signed bits (0: -1, which every number passes; kNever: 0x7FFF,
    // which none does), so that the sampling compares with SSE2's signed 16-bit compare.
    for (int k = 0; k < kCuts; ++k) c.cut[static_cast<std::size_t>(k) * N + i] = static_cast<std::int16_t>(static_cast<int>(cut[k]) - 1);
  };
  if (M.dropped(c.truth.data(), u, v, i)) return store(0);
  const FastGauss& gauss = fast_gauss();
  const double z = c.truth[i], s = M.sigma(z);
  if (!(z + s * gauss.lowest() > 0.0)) return store(kNotCached);
  long long top = M.level(z, gauss.lowest());
  const long long bottom = M.level(z, gauss.highest());
  if (top - bottom + 1 > kMaxLevels || top >= kNotCached || bottom < 0) return store(kNotCached);
  int n = 0;
  for (long long j = 0; j < top - bottom; ++j) {
    // Between levels top - j and top - j - 1: the disparity top - j - 1/2.
    const double d = (static_cast<double>(top - j) - 0.5) * M.n.disparity_step;
    const double g = (M.fb / d - z) / s;
    cut[n++] = static_cast<std::uint16_t>(std::lround(gauss.cdf(g) * 32768.0));
  }
  // Levels whose probability rounds to 0: a cut at 0 always passes (the top level never
  // occurs), a cut at 2^15 never does.
  int lead = 0;
  while (lead < n && cut[lead] == 0) ++lead;
  top -= lead;
  std::copy(cut + lead, cut + n, cut);
  std::fill(cut + n - lead, cut + kCuts, kNever);
  n -= lead;
  while (n > 0 && cut[n - 1] == kNever) --n;
  c.cuts_used = std::max(c.cuts_used, n);
  store(static_cast<std::uint16_t>(top));
}

}  // namespace

void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n, std::mt19937_64& rng,
                       std::vector<float>& scratch) {
  if (!n.enabled) return;
  const FastGauss& gauss = fast_gauss();
  const int W = frame.width, H = frame.height;
  scratch.assign(frame.depth.begin(), frame.depth.end());
  const float* truth = scratch.data();
  const PixelModel M(K, n, W, H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u);
      if (M.dropped(truth, u, v, i)) {
        frame.depth[i] = 0.0f;
        if (!frame.ids.empty()) frame.ids[i] = 0;
        continue;
      }
      frame.depth[i] = M.depth_of_level(M.level(truth[i], gauss(rng)));
    }
}

namespace {

// A row's noisy depths from its levels: out[u] = dol[top[u] - j[u]]. The AVX2 build gathers
// eight at a time (the same table entries).
TG_ALWAYS_INLINE void depths_of_levels(const float* dol, const std::uint16_t* top, const std::uint16_t* j, float* out,
                                       std::size_t n) {
  for (std::size_t u = 0; u < n; ++u) out[u] = dol[top[u] - j[u]];
}
#if TG_HAVE_AVX2_BUILD
TG_AVX2_TARGET inline void depths_of_levels_avx2(const float* dol, const std::uint16_t* top, const std::uint16_t* j,
                                                 float* out, std::size_t n) {
  std::size_t u = 0;
  for (; u + 8 <= n; u += 8) {
    const __m128i t = _mm_loadu_si128(reinterpret_cast<const __m128i*>(top + u));
    const __m128i d = _mm_loadu_si128(reinterpret_cast<const __m128i*>(j + u));
    const __m256i k = _mm256_cvtepu16_epi32(_mm_sub_epi16(t, d));  // j <= top: no wrap
    _mm256_storeu_ps(out + u, _mm256_i32gather_ps(dol, k, 4));
  }
  depths_of_levels(dol, top + u, j + u, out + u, n - u);
}
#endif

// The cached model's body, built twice (core/cpu.h): the baseline and AVX2 wrappers below
// (kAvx2: the AVX2 one, which may call intrinsics).
template <bool kAvx2>
TG_ALWAYS_INLINE void noise_through_cache(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n,
                                          std::mt19937_64& rng, DepthNoiseCache& c) {
  const FastGauss& gauss = fast_gauss();
  const int W = frame.width, H = frame.height;
  const std::size_t N = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  const PixelModel M(K, n, W, H);
  const std::array<double, 13> key = {K.fx, K.fy, K.cx, K.cy, n.min_range, n.max_range, n.sigma_a, n.sigma_b,
                                      n.baseline, n.focal_640, n.disparity_step, n.edge_jump, n.max_incidence_deg};
  if (c.width != W || c.height != H || key != c.key) {
    c.width = W;
    c.height = H;
    c.key = key;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    c.truth.assign(N, nan);
    c.previous.assign(N, nan);
    c.level.assign(N, kNotCached);
    c.cut.assign(kCuts * N, static_cast<std::int16_t>(kNever - 1));
    c.cuts_used = 0;
    c.frames = c.fast = c.full = 0;
    c.changed.assign(N, 1);
    c.held.assign(N, 0);
    c.remake.assign(N, 0);
    c.updated.clear();
    c.updated.reserve(N);
    // Every 16-bit level, kNotCached's too (what the sampling writes there the full model
    // overwrites), so that the sampling looks levels up without a test.
    c.depth_of_level.resize(std::size_t{kNotCached} + 1);
    for (long long k = 0; k <= kNotCached; ++k) c.depth_of_level[static_cast<std::size_t>(k)] = M.depth_of_level(k);
  }
  // Pixels whose true depth differs from the cached one; those that held it over two frames
  // are cached anew, with the entries of their neighbours (whose model reads them). The frame's
  // true depths replace the last frame's in c.previous as they are compared, and are read from
  // there (the frame's own buffer takes the noisy depths): no copy of the image.
  std::uint8_t* ch = c.changed.data();
  std::uint8_t* held = c.held.data();
  {
    // Five distinct buffers (restrict: the byte stores cannot alias the depths, so the loop
    // vectorizes without run-time overlap checks).
    std::uint8_t* __restrict out_ch = ch;
    std::uint8_t* __restrict out_held = held;
    const float* __restrict cached = c.truth.data();
    float* __restrict previous = c.previous.data();
    const float* __restrict input = frame.depth.data();
    for (std::size_t i = 0; i < N; ++i) {
      const float z = input[i];
      const bool changed = z != cached[i];  // NaN (no entry yet) compares unequal
      out_ch[i] = changed;
      out_held[i] = changed & (z == previous[i]);
      previous[i] = z;
    }
  }
  const float* truth = c.previous.data();
  c.updated.clear();
  for_each_set(held, N, [&](std::size_t i) {
    c.truth[i] = truth[i];
    c.updated.push_back(static_cast<int>(i));
    ch[i] = 0;
  });
  // Each entry made once: a pixel and its four neighbours are marked (neighbouring updates
  // share them), then the marked entries are made from the updated truth.
  std::uint8_t* remake = c.remake.data();
  for (int i : c.updated) {
    const int u = i % W, v = i / W;
    const std::size_t k = static_cast<std::size_t>(i);
    remake[k] = 1;
    if (u > 0) remake[k - 1] = 1;
    if (u + 1 < W) remake[k + 1] = 1;
    if (v > 0) remake[k - static_cast<std::size_t>(W)] = 1;
    if (v + 1 < H) remake[k + static_cast<std::size_t>(W)] = 1;
  }
  if (!c.updated.empty())
    for_each_set(remake, N, [&](std::size_t i) {
      remake[i] = 0;
      make_entry(M, c, static_cast<int>(i % static_cast<std::size_t>(W)), static_cast<int>(i / static_cast<std::size_t>(W)));
    });
  // The frame's random numbers: a SplitMix64 stream seeded from the camera's generator once per
  // frame (the Mersenne Twister cost more than the sampling itself).
  SplitMix64 bits{rng()};
  // Row by row: every pixel sampled from its entry, then the pixels whose neighbourhood
  // changed (or that have no entry) through the full model.
  const std::size_t Ws = static_cast<std::size_t>(W);
  c.row_random.resize(Ws + 4);
  c.row_level.resize(Ws);
  c.row_full.resize(Ws);
  std::int16_t* r = c.row_random.data();
  std::uint16_t* j = c.row_level.data();
  std::uint8_t* full = c.row_full.data();
  const float* dol = c.depth_of_level.data();
  const bool ids = !frame.ids.empty();
  for (int v = 0; v < H; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * Ws;
    const std::uint8_t* up = v > 0 ? ch + row - Ws : ch + row;
    const std::uint8_t* down = v + 1 < H ? ch + row + Ws : ch + row;
    const std::uint8_t* mid = ch + row;
    const std::uint16_t* top = c.level.data() + row;
    for (std::size_t u = 0; u < Ws; ++u)
      full[u] = static_cast<std::uint8_t>(mid[u] | up[u] | down[u] | (top[u] == kNotCached));
    for (std::size_t u = 1; u < Ws; ++u) full[u] |= mid[u - 1];
    for (std::size_t u = 0; u + 1 < Ws; ++u) full[u] |= mid[u + 1];
    for (std::size_t u = 0; u < Ws; u += 4) {
      const std::uint64_t w = bits();
      r[u] = static_cast<std::int16_t>(w & 0x7FFF);
      r[u + 1] = static_cast<std::int16_t>((w >> 16) & 0x7FFF);
      r[u + 2] = static_cast<std::int16_t>((w >> 32) & 0x7FFF);
      r[u + 3] = static_cast<std::int16_t>((w >> 48) & 0x7FFF);
    }
    std::fill(j, j + Ws, std::uint16_t{0});
    for (int k = 0; k < c.cuts_used; ++k) {
      const std::int16_t* below = c.cut.data() + static_cast<std::size_t>(k) * N + row;  // cut - 1
      for (std::size_t u = 0; u < Ws; ++u) j[u] = static_cast<std::uint16_t>(j[u] + (r[u] > below[u]));
    }
    float* out = frame.depth.data() + row;
#if TG_HAVE_AVX2_BUILD
    if constexpr (kAvx2) depths_of_levels_avx2(dol, top, j, out, Ws);
    else
#endif
      depths_of_levels(dol, top, j, out, Ws);
    if (ids) {
      std::int32_t* id = frame.ids.data() + row;
      for (std::size_t u = 0; u < Ws; ++u)
        if (top[u] == 0 && !full[u]) id[u] = 0;
    }
    // The full model, pixel by pixel in the row's order (the random stream's order): away from
    // the border, four pixels' tests at a time from the first one flagged (a block skips to its
    // end), each pixel's noisy depth then as the scalar call gives it.
    auto noisy = [&](std::size_t u, bool drop) {
      ++c.full;
      const std::size_t i = row + u;
      if (drop) {
        out[u] = 0.0f;
        if (ids) frame.ids[i] = 0;
      } else {
        const long long k = M.level(truth[i], gauss(bits));
        out[u] = k >= 0 && k < kNotCached ? dol[k] : M.depth_of_level(k);  // the same value, tabulated
      }
    };
    const bool inner_row = v > 0 && v + 1 < H;
    std::size_t next = 0;  // pixels before it are done
    for_each_set(full, Ws, [&](std::size_t u) {
      if (u < next) return;
      if (inner_row && u >= 1 && u + 4 < Ws) {
        std::int64_t drop[4];
        M.dropped4(truth, static_cast<int>(u), v, row + u, drop);
        for (std::size_t k = 0; k < 4; ++k)
          if (full[u + k]) noisy(u + k, drop[k] != 0);
        next = u + 4;
        return;
      }
      noisy(u, M.dropped(truth, static_cast<int>(u), v, row + u));
      next = u + 1;
    });
  }
  c.frames += 1;
  c.fast = c.frames * static_cast<long long>(N) - c.full;
}

TG_FLATTEN
void noise_through_cache_baseline(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n,
                                  std::mt19937_64& rng, DepthNoiseCache& c) {
  noise_through_cache<false>(frame, K, n, rng, c);
}
#if TG_HAVE_AVX2_BUILD
TG_FLATTEN
TG_AVX2_TARGET void noise_through_cache_avx2(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n,
                                             std::mt19937_64& rng, DepthNoiseCache& c) {
  noise_through_cache<true>(frame, K, n, rng, c);
}
#endif

}  // namespace

void apply_depth_noise(render::Frame& frame, const render::Intrinsics& K, const DepthNoise& n, std::mt19937_64& rng,
                       DepthNoiseCache& c) {
  if (!n.enabled) return;
#if TG_HAVE_AVX2_BUILD
  if (cpu::avx2()) return noise_through_cache_avx2(frame, K, n, rng, c);
#endif
  noise_through_cache_baseline(frame, K, n, rng, c);
}

}  // namespace tg::sensors
