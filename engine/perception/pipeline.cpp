#include "perception/pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#if defined(__SSE2__)
#include <immintrin.h>
#endif
#include <limits>

#include "core/cpu.h"
#include "core/error.h"
#include "core/flags.h"
#include "core/hash.h"
#include "geometry/distance.h"
#include "perception/voxel_grid.h"

namespace tg::perception {
namespace {

// The biased cell indices of p in the voxel grid (the grid's range checked before).
void voxel_cells(const Vec3& p, double inv, std::uint32_t& X, std::uint32_t& Y, std::uint32_t& Z) {
  constexpr std::int64_t bias = 1 << 20;
  X = static_cast<std::uint32_t>(floor_cell(p.x() * inv) + bias);
  Y = static_cast<std::uint32_t>(floor_cell(p.y() * inv) + bias);
  Z = static_cast<std::uint32_t>(floor_cell(p.z() * inv) + bias);
}

using geometry::point_distance;

// Whether p is within `near` of volume v (point_distance(p, v) <= near) for a volume of more
// than two points (a track's), from two bounds where they are sure, and point_distance (GJK)
// only between them. The distance to the nearest support point, less the radius, is at least
// the distance to the volume: at most near - tol says yes. The separation along the direction
// u from a point inside (the track's centroid) to p, u.p - max u.s less the radius, is at most
// the distance (as along any direction): more than near + tol says no. tol (1e-9 of the magnitudes involved) is far above GJK's own
// tolerance (1e-13 of the squared distance) and the rounding of the bounds, so where GJK
// converges the answers are its answers. Where it stops at its iteration limit instead, its
// distance may be too large; the early yes is then the truer answer (it errs toward counting a
// removed point as near a person), and the early no never differs (GJK's distance is never
// below the true one).
bool within_reach(const Vec3& p, const geometry::Volume& v, const Vec3& centroid, double near) {
  if (v.points.size() <= 2) return point_distance(p, v) <= near;
  const double tol = 1e-9 * (1.0 + p.norm() + centroid.norm() + v.radius + near);
  const double reach = v.radius + near;
  double nearest2 = std::numeric_limits<double>::infinity();
  for (const Vec3& s : v.points) nearest2 = std::min(nearest2, (p - s).squaredNorm());
  if (reach - tol > 0.0 && nearest2 <= (reach - tol) * (reach - tol)) return true;
  const Vec3 u = p - centroid;
  const double len = u.norm();
  if (len > 0.0) {
    double extent = -std::numeric_limits<double>::infinity();
    for (const Vec3& s : v.points) extent = std::max(extent, u.dot(s));
    if ((u.dot(p) - extent) / len > reach + tol) return false;
  }
  return point_distance(p, v) <= near;
}

// The self-filter's test of many points against the links, four links at a time, which
// answers for most points with certainty and leaves the rest (a point within rounding of a
// link's surface or bounding sphere, or a link without a closed form) to the exact scalar test.
// Sure answers are ones the exact test gives too: each compares with a tolerance of 1e-12 of
// the squared magnitudes involved, far above the rounding of either computation.
typedef double D4 __attribute__((vector_size(32)));
typedef std::int64_t L4 __attribute__((vector_size(32)));
enum : std::uint8_t { kOffRobot = 0, kOnRobot = 1, kAskExactly = 2 };
// Per block of four links, four doubles per field (a lane per link; padding lanes are a link
// far away from everything).
enum LinkField { kSx, kSy, kSz, kSr2, kAx, kAy, kAz, kBx, kBy, kBz, kInvLen2, kRadius, kScale, kNoClosedForm, kLinkFields };
// Per block of four groups of four links.
enum GroupField { kGx, kGy, kGz, kGr2, kGscale, kGroupFields };
constexpr double kFar = 1e300;  // the centre of a padding lane's sphere
constexpr double kSure = 1e-12;

// Four doubles from memory (a GNU statement expression: a function returning a 32-byte vector
// has two ABIs, which the compiler warns of).
#define TG_LOAD4(p)                  \
  ({                                 \
    D4 v_;                           \
    std::memcpy(&v_, (p), sizeof v_); \
    v_;                              \
  })

// The sign bits of four 64-bit lanes (all ones or zeros each) as four bits: SSE2's movemask
// in the baseline build, AVX2's in the AVX2 build. The AVX2 one is a plain inline function
// (always_inline on a function of another target is refused where the caller is the body's
// template, which has no target of its own); the wrapper's flatten inlines it there.
TG_ALWAYS_INLINE int mask4_baseline(const L4& x) {
#if defined(__SSE2__)
  __m128d lo, hi;
  std::memcpy(&lo, &x, sizeof lo);
  std::memcpy(&hi, reinterpret_cast<const char*>(&x) + sizeof lo, sizeof hi);
  return _mm_movemask_pd(lo) | (_mm_movemask_pd(hi) << 2);
#else
  return static_cast<int>(x[0] < 0) | static_cast<int>(x[1] < 0) << 1 | static_cast<int>(x[2] < 0) << 2 |
         static_cast<int>(x[3] < 0) << 3;
#endif
}
#if TG_HAVE_AVX2_BUILD
TG_AVX2_TARGET inline int mask4_avx2(const L4& x) {
  __m256d v;
  std::memcpy(&v, &x, sizeof v);
  return _mm256_movemask_pd(v);
}
#endif
template <bool kAvx2>
TG_ALWAYS_INLINE int mask4(const L4& x) {
#if TG_HAVE_AVX2_BUILD
  if constexpr (kAvx2) return mask4_avx2(x);
#endif
  return mask4_baseline(x);
}

// state[i] for points pts[i] with margins margin[i] (or m_all when margin is null): on the
// robot, off it, or to be asked exactly. Built twice (core/cpu.h; kAvx2: the AVX2 build).
template <bool kAvx2>
TG_ALWAYS_INLINE void classify_points_body(const double* links, std::size_t link_blocks, const double* groups,
                                           std::size_t group_blocks, const Vec3* pts, std::size_t n, const double* margin,
                                           double m_all, std::uint8_t* state) {
  for (std::size_t i = 0; i < n; ++i) {
    const double px = pts[i].x(), py = pts[i].y(), pz = pts[i].z();
    const double m = margin ? margin[i] : m_all;
    const double pp = px * px + py * py + pz * pz;
    bool on = false, off = true;
    for (std::size_t gb = 0; gb < group_blocks && !on; ++gb) {
      const double* G = groups + gb * kGroupFields * 4;
      const D4 gx = px - TG_LOAD4(G + 4 * kGx), gy = py - TG_LOAD4(G + 4 * kGy), gz = pz - TG_LOAD4(G + 4 * kGz);
      const D4 g2 = gx * gx + gy * gy + gz * gz;
      // The groups the point may be in (outside a group's sphere: outside each of its links').
      int near = ~mask4<kAvx2>(g2 > TG_LOAD4(G + 4 * kGr2) + kSure * (1.0 + pp + TG_LOAD4(G + 4 * kGscale))) & 0xF;
      const std::size_t blocks_here = std::min<std::size_t>(4, link_blocks - 4 * gb);
      near &= (1 << blocks_here) - 1;
      while (near && !on) {
        const std::size_t b = 4 * gb + static_cast<std::size_t>(__builtin_ctz(static_cast<unsigned>(near)));
        near &= near - 1;
        const double* L = links + b * kLinkFields * 4;
        const D4 tol = kSure * (1.0 + pp + TG_LOAD4(L + 4 * kScale));
        const D4 sx = px - TG_LOAD4(L + 4 * kSx), sy = py - TG_LOAD4(L + 4 * kSy), sz = pz - TG_LOAD4(L + 4 * kSz);
        const D4 s2 = sx * sx + sy * sy + sz * sz, sr2 = TG_LOAD4(L + 4 * kSr2);
        const D4 bx = TG_LOAD4(L + 4 * kBx), by = TG_LOAD4(L + 4 * kBy), bz = TG_LOAD4(L + 4 * kBz);
        const D4 qx = px - TG_LOAD4(L + 4 * kAx), qy = py - TG_LOAD4(L + 4 * kAy), qz = pz - TG_LOAD4(L + 4 * kAz);
        D4 t = (qx * bx + qy * by + qz * bz) * TG_LOAD4(L + 4 * kInvLen2);
        t = t < 0.0 ? D4{} : (t > 1.0 ? D4{} + 1.0 : t);
        const D4 ex = qx - t * bx, ey = qy - t * by, ez = qz - t * bz;
        const D4 d2 = ex * ex + ey * ey + ez * ez;
        const D4 rm = TG_LOAD4(L + 4 * kRadius) + m;
        const D4 rm2 = rm >= 0.0 ? rm * rm : D4{} - 1.0;  // a negative reach takes nothing
        const L4 closed = TG_LOAD4(L + 4 * kNoClosedForm) == 0.0;
        on = mask4<kAvx2>((s2 < sr2 - tol) & (d2 < rm2 - tol) & closed) != 0;
        off = off && mask4<kAvx2>((s2 > sr2 + tol) | ((d2 > rm2 + tol) & closed)) == 0xF;
      }
    }
    state[i] = on ? kOnRobot : off ? kOffRobot : kAskExactly;
  }
}
TG_FLATTEN void classify_points_baseline(const double* links, std::size_t link_blocks, const double* groups,
                                         std::size_t group_blocks, const Vec3* pts, std::size_t n, const double* margin,
                                         double m_all, std::uint8_t* state) {
  classify_points_body<false>(links, link_blocks, groups, group_blocks, pts, n, margin, m_all, state);
}
#if TG_HAVE_AVX2_BUILD
TG_FLATTEN TG_AVX2_TARGET void classify_points_avx2(const double* links, std::size_t link_blocks, const double* groups,
                                                    std::size_t group_blocks, const Vec3* pts, std::size_t n,
                                                    const double* margin, double m_all, std::uint8_t* state) {
  classify_points_body<true>(links, link_blocks, groups, group_blocks, pts, n, margin, m_all, state);
}
#endif
void classify_points(const double* links, std::size_t link_blocks, const double* groups, std::size_t group_blocks,
                     const Vec3* pts, std::size_t n, const double* margin, double m_all, std::uint8_t* state) {
#if TG_HAVE_AVX2_BUILD
  if (cpu::avx2()) return classify_points_avx2(links, link_blocks, groups, group_blocks, pts, n, margin, m_all, state);
#endif
  classify_points_baseline(links, link_blocks, groups, group_blocks, pts, n, margin, m_all, state);
}

class Timer {
 public:
  explicit Timer(StageStats& s) : s_(s), t0_(now_seconds()) {}
  ~Timer() { s_.add(now_seconds() - t0_); }

 private:
  StageStats& s_;
  double t0_;
};

// Background subtraction's mask: depth in (lo, hi) and below the pixel's limit (false for NaN
// too); returns the count. Built twice (core/cpu.h).
TG_ALWAYS_INLINE unsigned foreground_mask_body(const float* depth, const float* lim, float lo, float hi,
                                               std::uint8_t* mask, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const float z = depth[i];
    mask[i] = static_cast<std::uint8_t>((z > lo) & (z < hi) & (z < lim[i]));
  }
  unsigned count = 0;
  for (std::size_t i = 0; i < n; ++i) count += mask[i];
  return count;
}
TG_FLATTEN
unsigned foreground_mask_baseline(const float* depth, const float* lim, float lo, float hi, std::uint8_t* mask,
                                  std::size_t n) {
  return foreground_mask_body(depth, lim, lo, hi, mask, n);
}
#if TG_HAVE_AVX2_BUILD
TG_FLATTEN
TG_AVX2_TARGET unsigned foreground_mask_avx2(const float* depth, const float* lim, float lo, float hi,
                                             std::uint8_t* mask, std::size_t n) {
  return foreground_mask_body(depth, lim, lo, hi, mask, n);
}
#endif
unsigned foreground_mask(const float* depth, const float* lim, float lo, float hi, std::uint8_t* mask, std::size_t n) {
#if TG_HAVE_AVX2_BUILD
  if (cpu::avx2()) return foreground_mask_avx2(depth, lim, lo, hi, mask, n);
#endif
  return foreground_mask_baseline(depth, lim, lo, hi, mask, n);
}

}  // namespace

void validate(const PerceptionParams& p) {
  auto nonneg = [](double v, const char* what) {
    if (!(std::isfinite(v) && v >= 0.0)) throw Error(std::string("perception: ") + what + " must be a number >= 0");
  };
  nonneg(p.bg_threshold, "bg_threshold");
  nonneg(p.bg_threshold_z2, "bg_threshold_z2");
  nonneg(p.self_margin, "self_margin");
  nonneg(p.self_margin_z2, "self_margin_z2");
  nonneg(p.inflate, "inflate");
  nonneg(p.near_person, "near_person");
  nonneg(p.coast_reach, "coast_reach");
  if (!(std::isfinite(p.frame_period) && p.frame_period > 0.0 && p.frame_period <= 10.0))
    throw Error("perception: frame_period must be in (0, 10] s, got " + std::to_string(p.frame_period));
  nonneg(p.voxel, "voxel");
  if (p.voxel > 0 && p.voxel < 1e-3) throw Error("perception: voxel must be 0 (off) or >= 0.001 m");
  if (!(p.min_depth >= 0 && p.max_depth > p.min_depth))
    throw Error("perception: needs 0 <= min_depth < max_depth, got min_depth " + number_text(p.min_depth) + " and max_depth " +
                number_text(p.max_depth) + " m");
  validate(p.cluster);
  geometry::validate(p.track);
}

namespace {

struct ParamRef {
  const char* name;
  double* number;
  int* count;
};

std::vector<ParamRef> param_refs(PerceptionParams& p) {
  return {{"bg_threshold", &p.bg_threshold, nullptr},
          {"bg_threshold_z2", &p.bg_threshold_z2, nullptr},
          {"min_depth", &p.min_depth, nullptr},
          {"max_depth", &p.max_depth, nullptr},
          {"voxel", &p.voxel, nullptr},
          {"self_margin", &p.self_margin, nullptr},
          {"self_margin_z2", &p.self_margin_z2, nullptr},
          {"tolerance", &p.cluster.tolerance, nullptr},
          {"min_points", nullptr, &p.cluster.min_points},
          {"max_points", nullptr, &p.cluster.max_points},
          {"r_init", &p.track.fit.r_init, nullptr},
          {"r_step", &p.track.fit.r_step, nullptr},
          {"n_max", nullptr, &p.track.fit.n_max},
          {"match_distance", &p.track.match_distance, nullptr},
          {"drop_distance", &p.track.drop_distance, nullptr},
          {"max_missed", nullptr, &p.track.max_missed},
          {"max_coast", nullptr, &p.track.max_coast},
          {"velocity_smoothing", &p.track.velocity_smoothing, nullptr},
          {"inflate", &p.inflate, nullptr},
          {"near_person", &p.near_person, nullptr},
          {"coast_reach", &p.coast_reach, nullptr},
          {"frame_period", &p.frame_period, nullptr}};
}

}  // namespace

const std::vector<std::string>& param_names() {
  static const std::vector<std::string> names = [] {
    PerceptionParams p;
    std::vector<std::string> out;
    for (const ParamRef& r : param_refs(p)) out.emplace_back(r.name);
    return out;
  }();
  return names;
}

void set_param(PerceptionParams& p, const std::string& name, double value) {
  for (const ParamRef& r : param_refs(p)) {
    if (name != r.name) continue;
    if (r.number) {
      *r.number = value;
      return;
    }
    if (!(std::isfinite(value) && value == std::floor(value) && std::fabs(value) <= 2e9))
      throw Error("perception: " + name + " must be a whole number, got " + std::to_string(value));
    *r.count = static_cast<int>(value);
    return;
  }
  std::string known;
  for (const std::string& n : param_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("perception: unknown parameter '" + name + "' (known: " + known + ")");
}

Perception::Perception(const PerceptionParams& params) : params_(params), tracker_(params.track) { validate(params_); }

void Perception::begin_background(int cameras) {
  if (cameras < 1) throw Error("perception: the background needs at least one camera");
  background_.assign(static_cast<std::size_t>(cameras), {});
  bg_size_.assign(static_cast<std::size_t>(cameras) * 2, 0);
  foreground_mask_.assign(static_cast<std::size_t>(cameras), {});
  bg_limit_.assign(static_cast<std::size_t>(cameras), {});
  bg_valid_.assign(static_cast<std::size_t>(cameras), 0);
}

long long Perception::background_pixels(int camera) const {
  if (camera < 0 || camera >= static_cast<int>(bg_valid_.size()))
    throw Error("perception: background camera " + std::to_string(camera) + " is not one of the " +
                std::to_string(bg_valid_.size()) + " begun");
  return bg_valid_[static_cast<std::size_t>(camera)];
}

void Perception::reset_tracks() {
  tracker_ = geometry::VolumeTracker(params_.track);
  last_stamp_ = std::numeric_limits<double>::quiet_NaN();
}

void Perception::frame_time(std::span<const DepthView> views) {
  // The newest capture of the set: a set of frozen frames (the same stamps again) is 0 s after
  // the one before, and moves no track's velocity.
  double stamp = views.empty() ? std::numeric_limits<double>::quiet_NaN() : -std::numeric_limits<double>::infinity();
  for (const DepthView& v : views) stamp = std::isfinite(v.stamp) ? std::max(stamp, v.stamp) : std::numeric_limits<double>::quiet_NaN();
  if (std::isfinite(stamp) && std::isfinite(last_stamp_)) frame_dt_ = std::max(0.0, stamp - last_stamp_);
  else frame_dt_ = params_.frame_period;
  last_stamp_ = std::isfinite(stamp) ? stamp : std::numeric_limits<double>::quiet_NaN();
}

void Perception::no_background(int camera, int width, int height) {
  if (camera < 0 || camera >= static_cast<int>(background_.size()))
    throw Error("perception: background camera " + std::to_string(camera) + " is not one of the " +
                std::to_string(background_.size()) + " begun");
  if (width <= 0 || height <= 0) throw Error("perception: camera " + std::to_string(camera) + " has an empty image size");
  const std::size_t c = static_cast<std::size_t>(camera);
  background_[c].assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0.0f);
  bg_size_[2 * c] = width;
  bg_size_[2 * c + 1] = height;
  bg_limit_[c].clear();
  bg_valid_[c] = 0;
}

void Perception::learn_background(int camera, const DepthView& view) {
  if (camera < 0 || camera >= static_cast<int>(background_.size()))
    throw Error("perception: background camera " + std::to_string(camera) + " is not one of the " +
                std::to_string(background_.size()) + " begun");
  const std::size_t c = static_cast<std::size_t>(camera);
  const int w = view.camera.width, h = view.camera.height;
  if (w <= 0 || h <= 0 || !view.depth) throw Error("perception: background frame of camera " + std::to_string(camera) + " is empty");
  auto& bg = background_[c];
  if (bg.empty()) {
    bg.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0.0f);
    bg_size_[2 * c] = w;
    bg_size_[2 * c + 1] = h;
  } else if (bg_size_[2 * c] != w || bg_size_[2 * c + 1] != h) {
    throw Error("perception: background frames of camera " + std::to_string(camera) + " change size");
  }
  // The nearest valid depth seen: noise never makes the background look closer than it was.
  for (std::size_t i = 0; i < bg.size(); ++i) {
    const float z = view.depth[i];
    if (!(z > 0.0f) || !std::isfinite(z)) continue;
    if (bg[i] <= 0.0f || z < bg[i]) bg[i] = z;
  }
  long long valid = 0;
  for (const float b : bg) valid += b > 0.0f;
  bg_valid_[c] = valid;
  bg_limit_[c].clear();  // made again from the background at the next update
}

void Perception::check_voxel_range(const Vec3& p) const {
  // The key holds 21 bits per axis: a point beyond the grid's range is an error, not a key
  // that wraps onto another voxel.
  const double inv = 1.0 / params_.voxel;
  constexpr double kCells = static_cast<double>((1 << 20) - 1);
  if (!(std::abs(p.x() * inv) < kCells && std::abs(p.y() * inv) < kCells && std::abs(p.z() * inv) < kCells))
    throw Error("perception: a point at (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " +
                std::to_string(p.z()) + ") m is beyond +-" + std::to_string(kCells * params_.voxel) +
                " m from the world origin, the range of the voxel grid at voxel " + std::to_string(params_.voxel) + " m");
}

// One image row's foreground points into the voxels: the points and their cells by coordinate,
// in loops the compiler vectorizes, then into their voxels in pixel order (the same sums as
// point by point). depth and fg are the row's; the ray of depth 1 through pixel u is
// ray0 + u step. Built twice (core/cpu.h).
TG_ALWAYS_INLINE void Perception::add_row_points_body(const float* depth, const std::uint8_t* fg, std::size_t W,
                                                      const Vec3& o, const Vec3& ray0, const Vec3& step, double inv) {
  RowPoints& b = row_points_;
  b.resize(W);
  std::size_t n = 0;
  {
    std::uint32_t* __restrict us = b.u.data();
    for_each_set(fg, W, [&](std::size_t u) { us[n++] = static_cast<std::uint32_t>(u); });
  }
  {
    const std::uint32_t* __restrict us = b.u.data();
    double* __restrict xs = b.x.data();
    double* __restrict ys = b.y.data();
    double* __restrict zs = b.z.data();
    double* __restrict ds = b.depth.data();
    const double ox = o.x(), oy = o.y(), oz = o.z();
    const double rx = ray0.x(), ry = ray0.y(), rz = ray0.z();
    const double tx = step.x(), ty = step.y(), tz = step.z();
    for (std::size_t i = 0; i < n; ++i) {
      const double z = depth[us[i]], u = static_cast<double>(us[i]);
      xs[i] = ox + z * (rx + u * tx);
      ys[i] = oy + z * (ry + u * ty);
      zs[i] = oz + z * (rz + u * tz);
      ds[i] = z;
    }
  }
  // The biased cells of voxel_cells (its floor in 32 bits: the range check keeps them below 2^20).
  {
    const double* __restrict xs = b.x.data();
    const double* __restrict ys = b.y.data();
    const double* __restrict zs = b.z.data();
    std::uint32_t* __restrict cx = b.cx.data();
    std::uint32_t* __restrict cy = b.cy.data();
    std::uint32_t* __restrict cz = b.cz.data();
    const auto cell = [inv](double c) {
      const double x = c * inv;
      const auto k = static_cast<std::int32_t>(x);
      return static_cast<std::uint32_t>(k - static_cast<std::int32_t>(x < static_cast<double>(k)) + (1 << 20));
    };
    for (std::size_t i = 0; i < n; ++i) {
      cx[i] = cell(xs[i]);
      cy[i] = cell(ys[i]);
      cz[i] = cell(zs[i]);
    }
  }
  double zmax = cloud_zmax_;
  for (std::size_t i = 0; i < n; ++i) zmax = std::max(zmax, b.depth[i]);
  cloud_zmax_ = zmax;
  // Into the voxels, in pixel order (the same sums as point by point).
  voxels_.add(b.cx.data(), b.cy.data(), b.cz.data(), b.x.data(), b.y.data(), b.z.data(), n);
}

TG_FLATTEN
void Perception::add_row_points_baseline(const float* depth, const std::uint8_t* fg, std::size_t W, const Vec3& o,
                                         const Vec3& ray0, const Vec3& step, double inv) {
  add_row_points_body(depth, fg, W, o, ray0, step, inv);
}

#if TG_HAVE_AVX2_BUILD
TG_FLATTEN
TG_AVX2_TARGET void Perception::add_row_points_avx2(const float* depth, const std::uint8_t* fg, std::size_t W,
                                                    const Vec3& o, const Vec3& ray0, const Vec3& step, double inv) {
  add_row_points_body(depth, fg, W, o, ray0, step, inv);
}
#endif

void Perception::add_row_points(const float* depth, const std::uint8_t* fg, std::size_t W, const Vec3& o,
                                const Vec3& ray0, const Vec3& step, double inv) {
#if TG_HAVE_AVX2_BUILD
  if (cpu::avx2()) return add_row_points_avx2(depth, fg, W, o, ray0, step, inv);
#endif
  add_row_points_baseline(depth, fg, W, o, ray0, step, inv);
}

void Perception::add_point(const Vec3& p) {
  check_voxel_range(p);
  std::uint32_t X, Y, Z;
  voxel_cells(p, 1.0 / params_.voxel, X, Y, Z);
  voxels_.add(X, Y, Z, p);
}

void Perception::begin_cloud() {
  cloud_zmax_ = 0.0;
  raw_.clear();
  raw_depth_.clear();
  voxels_.clear();
}

void Perception::end_cloud() {
  if (params_.voxel <= 0) return;
  raw_.resize(voxels_.size());
  for (std::size_t k = 0; k < voxels_.size(); ++k) {
    const VoxelGrid::Voxel& v = voxels_[k];
    raw_[k] = Vec3(v.x, v.y, v.z) / v.count;
  }
}

void Perception::update(std::span<const DepthView> views, std::span<const geometry::Volume> robot) {
  update_clusters(views, robot);
  update_volumes();
}

void Perception::update_clusters(std::span<const DepthView> views, std::span<const geometry::Volume> robot) {
  const double t_start = now_seconds();
  if (!has_background()) throw Error("perception: no background model (learn one before the first update)");
  if (views.size() != background_.size())
    throw Error("perception: " + std::to_string(views.size()) + " views for a background of " +
                std::to_string(background_.size()) + " cameras");
  const PerceptionParams& P = params_;
  frame_time(views);
  // 1. Background subtraction: per pixel a depth below which it is foreground (made once
  // from the background: closer than it by the threshold, or any depth where there is none).
  foreground_ = 0;
  {
    Timer t(timings_.background);
    for (std::size_t c = 0; c < views.size(); ++c) {
      const DepthView& v = views[c];
      if (v.camera.width != bg_size_[2 * c] || v.camera.height != bg_size_[2 * c + 1] || !v.depth)
        throw Error("perception: camera " + std::to_string(c) + " gives " + std::to_string(v.camera.width) + " x " +
                    std::to_string(v.camera.height) + " frames, its background is " + std::to_string(bg_size_[2 * c]) + " x " +
                    std::to_string(bg_size_[2 * c + 1]));
      const auto& bg = background_[c];
      auto& limit = bg_limit_[c];
      if (limit.size() != bg.size()) {
        limit.resize(bg.size());
        for (std::size_t i = 0; i < bg.size(); ++i) {
          const double b = bg[i];
          limit[i] = b <= 0.0 ? std::numeric_limits<float>::infinity()
                              : static_cast<float>(b - (P.bg_threshold + P.bg_threshold_z2 * b * b));
        }
      }
      auto& fg = foreground_mask_[c];
      fg.resize(bg.size());
      const float lo = static_cast<float>(P.min_depth), hi = static_cast<float>(P.max_depth);
      const float* depth = v.depth;
      const float* lim = limit.data();
      std::uint8_t* mask = fg.data();
      foreground_ += foreground_mask(depth, lim, lo, hi, mask, bg.size());
    }
  }
  // 2. Depth to world points, all cameras merged, downsampled to voxel centroids.
  {
    Timer t(timings_.cloud);
    begin_cloud();
    const double inv = P.voxel > 0 ? 1.0 / P.voxel : 0.0;
    for (std::size_t c = 0; c < views.size(); ++c) {
      const DepthCamera& K = views[c].camera;
      const Mat3 R = K.X_WC.linear();
      const Vec3 o = K.X_WC.translation();
      const double ifx = 1.0 / K.fx, ify = 1.0 / K.fy;
      const float* depth = views[c].depth;
      const std::uint8_t* fg = foreground_mask_[c].data();
      const std::size_t W = static_cast<std::size_t>(K.width);
      const auto& keep = stages_.keep;
      const bool kept_all = !keep;
      const int camera = static_cast<int>(c);
      // Every point of the camera within the voxel grid's range, when its origin plus the
      // longest ray at the largest foreground depth is: then no point needs the check.
      bool in_range = false;
      if (P.voxel > 0) {
        const double x = std::max(std::abs(K.cx), std::abs(K.width - 1 - K.cx)) * ifx;
        const double y = std::max(std::abs(K.cy), std::abs(K.height - 1 - K.cy)) * ify;
        const double reach = o.cwiseAbs().maxCoeff() + 1.01 * P.max_depth * std::sqrt(x * x + y * y + 1.0);
        in_range = reach * inv < static_cast<double>((1 << 20) - 1);
      }
      for (int v = 0; v < K.height; ++v) {
        const std::size_t row = static_cast<std::size_t>(v) * W;
        // The ray of depth 1 through (u, v) is R (x0 + u / fx, y, 1): a row's rays step by R.col(0) / fx.
        const Vec3 ray0 = R * Vec3(-K.cx * ifx, (v - K.cy) * ify, 1.0), step = R.col(0) * ifx;
        if (P.voxel > 0 && kept_all && in_range) {
          add_row_points(depth + row, fg + row, W, o, ray0, step, inv);
        } else if (P.voxel > 0) {
          for_each_set(fg + row, W, [&](std::size_t u) {
            const double z = depth[row + u];
            const Vec3 p = o + z * (ray0 + static_cast<double>(u) * step);
            if (!kept_all && !keep(camera, p)) return;
            if (!in_range) check_voxel_range(p);
            std::uint32_t X, Y, Z;
            voxel_cells(p, inv, X, Y, Z);
            voxels_.add(X, Y, Z, p);
            cloud_zmax_ = std::max(cloud_zmax_, z);
          });
        } else {
          for_each_set(fg + row, W, [&](std::size_t u) {
            const double z = depth[row + u];
            const Vec3 p = o + z * (ray0 + static_cast<double>(u) * step);
            if (!kept_all && !keep(camera, p)) return;
            raw_.push_back(p);
            raw_depth_.push_back(z);
          });
        }
      }
    }
    end_cloud();
  }
  select_cloud();
  filter_and_cluster(robot, t_start);
}

void Perception::update_points(std::span<const Vec3> points, std::span<const geometry::Volume> robot, double depth) {
  const double t_start = now_seconds();
  if (!(std::isfinite(depth) && depth >= 0.0)) throw Error("perception: the points' depth must be a number >= 0");
  frame_time({});
  foreground_ = 0;
  {
    Timer t(timings_.cloud);
    begin_cloud();
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Vec3& p = points[i];
      if (!p.allFinite())
        throw Error("perception: point " + std::to_string(i) + " of the cloud is not finite (NaN or infinity)");
      if (params_.voxel > 0) add_point(p);
      else raw_.push_back(p);
      raw_depth_.push_back(depth);
    }
    end_cloud();
  }
  select_cloud();
  filter_and_cluster(robot, t_start);
  update_volumes();
}

void Perception::select_cloud() {
  if (!stages_.select) return;
  selected_.assign(raw_.size(), 1);
  stages_.select(raw_, selected_);
  // Without voxels each point has its depth beside it; with voxels raw_depth_ only holds the
  // depths whose largest sets the margin, and stays as it is.
  const bool depths = params_.voxel <= 0 && raw_depth_.size() == raw_.size();
  std::size_t k = 0;
  for (std::size_t i = 0; i < raw_.size(); ++i) {
    if (!selected_[i]) continue;
    raw_[k] = raw_[i];
    if (depths) raw_depth_[k] = raw_depth_[i];
    ++k;
  }
  raw_.resize(k);
  if (depths) raw_depth_.resize(k);
}

void Perception::filter_and_cluster(std::span<const geometry::Volume> robot, double t_start) {
  clusters_start_ = t_start;
  const PerceptionParams& P = params_;
  points_before_ = static_cast<long long>(raw_.size());
  // 3. Robot self-filter: drop points within a depth-dependent margin of a link volume.
  {
    Timer t(timings_.self_filter);
    double zmax = cloud_zmax_;  // voxels: tracked while the cloud was made
    for (double z : raw_depth_) zmax = std::max(zmax, z);
    const double mmax = P.self_margin + P.self_margin_z2 * zmax * zmax;
    robot_spheres_.resize(robot.size());
    for (std::size_t k = 0; k < robot.size(); ++k) {
      robot_spheres_[k] = geometry::bounding_sphere(robot[k].points, robot[k].radius);
      robot_spheres_[k].radius += mmax;
    }
    // The link volumes and the largest margin, for the tracks the filter may hide (update_volumes).
    robot_.resize(robot.size());
    for (std::size_t k = 0; k < robot.size(); ++k) {
      robot_[k].points.assign(robot[k].points.begin(), robot[k].points.end());
      robot_[k].radius = robot[k].radius;
    }
    robot_margin_ = mmax;
    // The last frame set's tracks, grown by near_person: what a removed point may be near.
    const std::vector<geometry::Track>& tracks = tracker_.tracks();
    track_spheres_.resize(tracks.size());
    for (std::size_t j = 0; j < tracks.size(); ++j) {
      track_spheres_[j] = geometry::bounding_sphere(tracks[j].volume.points, tracks[j].volume.radius);
      track_spheres_[j].radius += P.near_person;
    }
    removed_near_ = 0;
    // The link spheres in groups of kGroup (consecutive links, mostly of one arm), each group
    // inside a sphere of its own: a point outside a group's sphere is outside each of its
    // links' (the group radius is grown by a relative 1e-9 so that rounding cannot say
    // otherwise), and skips their tests.
    constexpr std::size_t kGroup = 4;
    static_assert(kGroup == 4, "a group block holds four groups of four links: one link block per group");
    group_spheres_.resize((robot.size() + kGroup - 1) / kGroup);
    for (std::size_t g = 0; g < group_spheres_.size(); ++g) {
      const std::size_t k0 = g * kGroup, k1 = std::min(robot.size(), k0 + kGroup);
      Vec3 c = Vec3::Zero();
      for (std::size_t k = k0; k < k1; ++k) c += robot_spheres_[k].center;
      c /= static_cast<double>(k1 - k0);
      double r = 0.0;
      for (std::size_t k = k0; k < k1; ++k) r = std::max(r, (robot_spheres_[k].center - c).norm() + robot_spheres_[k].radius);
      group_spheres_[g] = {c, r * (1.0 + 1e-9) + 1e-12};
    }
    // The links and groups in blocks of four for classify_points (a group's links are one block).
    const std::size_t link_blocks = group_spheres_.size(), group_blocks = (link_blocks + 3) / 4;
    link_blocks_.assign(link_blocks * kLinkFields * 4, 0.0);
    group_blocks_.assign(group_blocks * kGroupFields * 4, 0.0);
    for (std::size_t k = 0; k < link_blocks * 4; ++k) {
      double* L = link_blocks_.data() + (k / 4) * kLinkFields * 4 + k % 4;
      if (k >= robot.size()) {  // padding: a sphere far away
        L[4 * kSx] = L[4 * kSy] = L[4 * kSz] = kFar;
        continue;
      }
      const geometry::BoundingSphere& bs = robot_spheres_[k];
      const geometry::Volume& vol = robot[k];
      const bool closed = vol.points.size() == 1 || vol.points.size() == 2;
      const Vec3 a = closed ? vol.points[0] : bs.center;
      const Vec3 ab = vol.points.size() == 2 ? Vec3(vol.points[1] - vol.points[0]) : Vec3::Zero();
      const double len2 = ab.squaredNorm();
      L[4 * kSx] = bs.center.x(), L[4 * kSy] = bs.center.y(), L[4 * kSz] = bs.center.z();
      L[4 * kSr2] = bs.radius * bs.radius;
      L[4 * kAx] = a.x(), L[4 * kAy] = a.y(), L[4 * kAz] = a.z();
      L[4 * kBx] = ab.x(), L[4 * kBy] = ab.y(), L[4 * kBz] = ab.z();
      L[4 * kInvLen2] = len2 > 0 ? 1.0 / len2 : 0.0;
      L[4 * kRadius] = vol.radius;
      L[4 * kScale] = a.squaredNorm() + len2 + bs.center.squaredNorm() + bs.radius * bs.radius +
                      (vol.radius + mmax) * (vol.radius + mmax);
      L[4 * kNoClosedForm] = closed ? 0.0 : 1.0;
    }
    for (std::size_t g = 0; g < group_blocks * 4; ++g) {
      double* G = group_blocks_.data() + (g / 4) * kGroupFields * 4 + g % 4;
      if (g >= group_spheres_.size()) {
        G[4 * kGx] = G[4 * kGy] = G[4 * kGz] = kFar;
        continue;
      }
      const geometry::BoundingSphere& gs = group_spheres_[g];
      G[4 * kGx] = gs.center.x(), G[4 * kGy] = gs.center.y(), G[4 * kGz] = gs.center.z();
      G[4 * kGr2] = gs.radius * gs.radius;
      G[4 * kGscale] = gs.center.squaredNorm() + gs.radius * gs.radius;
    }
    // Voxel centroids mix depths: use the largest depth of the frame for their margin.
    const auto margin_at = [&](double z) { return P.self_margin + P.self_margin_z2 * z * z; };
    if (P.voxel <= 0) {
      self_margin_.resize(raw_.size());
      for (std::size_t i = 0; i < raw_.size(); ++i) self_margin_[i] = margin_at(raw_depth_[i]);
    }
    self_state_.resize(raw_.size());
    classify_points(link_blocks_.data(), link_blocks, group_blocks_.data(), group_blocks, raw_.data(), raw_.size(),
                    P.voxel > 0 ? nullptr : self_margin_.data(), margin_at(zmax), self_state_.data());
    // A point is the robot's when it is within its margin of any link. Where classify_points
    // is not sure, the exact test: the link that took a point before is asked first
    // (neighbouring points mostly lie on one link), and the others only when it does not take
    // this one: the same answer as asking them in order.
    cloud_.clear();
    const auto on_link = [&](const Vec3& p, std::size_t k, double m) {
      if ((p - robot_spheres_[k].center).squaredNorm() > robot_spheres_[k].radius * robot_spheres_[k].radius) return false;
      return point_distance(p, robot[k]) <= m;
    };
    std::size_t last_link = robot.size();  // none yet
    for (std::size_t i = 0; i < raw_.size(); ++i) {
      const Vec3& p = raw_[i];
      bool on_robot = self_state_[i] == kOnRobot;
      if (self_state_[i] == kAskExactly) {
        const double m = P.voxel > 0 ? margin_at(zmax) : self_margin_[i];
        on_robot = last_link < robot.size() && on_link(p, last_link, m);
        for (std::size_t g = 0; g < group_spheres_.size() && !on_robot; ++g) {
          const geometry::BoundingSphere& gs = group_spheres_[g];
          if ((p - gs.center).squaredNorm() > gs.radius * gs.radius) continue;
          const std::size_t k1 = std::min(robot.size(), (g + 1) * kGroup);
          for (std::size_t k = g * kGroup; k < k1 && !on_robot; ++k) {
            if (k == last_link) continue;  // asked above
            if (on_link(p, k, m)) {
              on_robot = true;
              last_link = k;
            }
          }
        }
      }
      if (!on_robot) {
        cloud_.push_back(p);
        continue;
      }
      for (std::size_t j = 0; j < tracks.size(); ++j) {
        const geometry::BoundingSphere& b = track_spheres_[j];
        if ((p - b.center).squaredNorm() > b.radius * b.radius) continue;
        if (within_reach(p, tracks[j].volume, tracks[j].centroid, P.near_person)) {
          ++removed_near_;
          break;
        }
      }
    }
    removed_near_total_ += removed_near_;
  }
  // 4. Clustering.
  {
    Timer t(timings_.clustering);
    clustering_.run(cloud_, P.cluster);
    large_clusters_total_ += clustering_.dropped().large_clusters;
  }
}

void Perception::update_volumes() {
  TG_ASSERT(clusters_start_ >= 0.0, "perception: update_volumes without update_clusters");
  const PerceptionParams& P = params_;
  // 5. Cluster -> tracked volume (Algorithm 1), inflated.
  {
    Timer t(timings_.volumes);
    const int n = clustering_.cluster_count();
    if (static_cast<int>(cluster_points_.size()) < n) cluster_points_.resize(static_cast<std::size_t>(n));
    cluster_spans_.clear();
    for (int k = 0; k < n; ++k) {
      auto& pts = cluster_points_[static_cast<std::size_t>(k)];
      pts.clear();
      for (int i : clustering_.cluster(k)) pts.push_back(cloud_[static_cast<std::size_t>(i)]);
      cluster_spans_.emplace_back(pts);
    }
    geometry::TrackFrame frame;
    frame.dt = frame_dt_;
    frame.hiders = robot_;
    frame.reach = robot_margin_ + P.coast_reach;
    tracker_.update(cluster_spans_, frame);
    const std::vector<geometry::Track>& tracks = tracker_.tracks();
    // The volumes of tracks that retired stay in obstacles_ beyond the count, their storage
    // kept for the next tracks.
    if (obstacles_.size() < tracks.size()) obstacles_.resize(tracks.size());
    obstacle_count_ = tracks.size();
    speeds_.resize(tracks.size());
    coasting_ = 0;
    for (std::size_t k = 0; k < tracks.size(); ++k) {
      obstacles_[k].points = tracks[k].volume.points;
      obstacles_[k].radius = tracks[k].volume.radius + P.inflate;
      speeds_[k] = tracks[k].speed();
      coasting_ += tracks[k].coasting;
    }
    if (coasting_ > 0) hidden_s_ += frame_dt_;
  }
  timings_.total.add(now_seconds() - clusters_start_);
  clusters_start_ = -1.0;
}

}  // namespace tg::perception
