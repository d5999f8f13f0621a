#include "perception/pipeline.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/cpu.h"
#include "core/error.h"
#include "core/flags.h"
#include "core/hash.h"
#include "geometry/distance.h"

namespace tg::perception {
namespace {

std::int64_t voxel_key(const Vec3& p, double inv) {
  constexpr std::int64_t bias = 1 << 20;
  const auto c = [&](double v) { return floor_cell(v * inv) + bias; };
  return (c(p.x()) << 42) | (c(p.y()) << 21) | c(p.z());
}


// Distance from p to a volume's surface (negative inside): closed forms for spheres and
// capsules (every robot link here), GJK otherwise.
double point_distance(const Vec3& p, const geometry::Volume& v) {
  if (v.points.size() == 1) return (p - v.points[0]).norm() - v.radius;
  if (v.points.size() == 2) {
    const Vec3 ab = v.points[1] - v.points[0];
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - v.points[0]).dot(ab) / len2, 0.0, 1.0) : 0.0;
    return (p - (v.points[0] + t * ab)).norm() - v.radius;
  }
  geometry::DistanceInput in;
  in.a = std::span<const Vec3>(&p, 1);
  in.b = v.points;
  in.radius_b = v.radius;
  return geometry::distance(in).distance;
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
  if (!(p.min_depth >= 0 && p.max_depth > p.min_depth)) throw Error("perception: needs 0 <= min_depth < max_depth");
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

void Perception::reserve_voxels(std::size_t more) {
  // Grow the table (rarely) so that it stays at most half full with `more` voxels added.
  if (2 * (voxel_sum_.size() + more) <= voxel_table_.size()) return;
  std::size_t cap = std::max<std::size_t>(1024, voxel_table_.size());
  while (2 * (voxel_sum_.size() + more) > cap) cap *= 2;
  std::vector<VoxelSlot> old(cap, VoxelSlot{});
  old.swap(voxel_table_);
  const std::size_t mask = cap - 1;
  for (const VoxelSlot& v : old) {  // by their keys (a centroid may round across a voxel's face)
    if (v.key == -1) continue;
    std::size_t s = grid_slot(v.key, mask);
    while (voxel_table_[s].key != -1) s = (s + 1) & mask;
    voxel_table_[s] = v;
    voxel_slot_[static_cast<std::size_t>(v.index)] = static_cast<std::uint32_t>(s);
  }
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

// A point into its voxel: the table has room (reserve_voxels) and the point is in the grid's
// range (check_voxel_range, or a bound on the camera's points); key is its voxel_key. Returns
// the voxel's index.
inline std::size_t Perception::add_voxel_point(const Vec3& p, std::int64_t key) {
  // Neighbouring pixels mostly fall into the voxel of the one before: no table lookup then.
  if (key == last_key_) {
    voxel_sum_[last_voxel_] += p;
    ++voxel_count_[last_voxel_];
    return last_voxel_;
  }
  const std::size_t mask = voxel_table_.size() - 1;
  std::size_t s = grid_slot(key, mask);
  while (voxel_table_[s].key != -1 && voxel_table_[s].key != key) s = (s + 1) & mask;
  if (voxel_table_[s].key == -1) {
    voxel_table_[s] = {key, static_cast<std::int64_t>(voxel_sum_.size())};
    voxel_sum_.push_back(p);
    voxel_count_.push_back(1);
    voxel_slot_.push_back(static_cast<std::uint32_t>(s));
  } else {
    const std::size_t k = static_cast<std::size_t>(voxel_table_[s].index);
    voxel_sum_[k] += p;
    ++voxel_count_[k];
  }
  last_key_ = key;
  last_voxel_ = static_cast<std::size_t>(voxel_table_[s].index);
  return last_voxel_;
}

// One image row's foreground points into the voxels: the points and their keys by coordinate,
// in loops the compiler vectorizes, then into their voxels in pixel order (the same sums as
// point by point). depth and fg are the row's; the ray of depth 1 through pixel u is
// ray0 + u step. Built twice (core/cpu.h).
TG_ALWAYS_INLINE void Perception::add_row_points_body(const float* depth, const std::uint8_t* fg, std::size_t W,
                                                      const Vec3& o, const Vec3& ray0, const Vec3& step, double inv) {
  reserve_voxels(W);  // room for the row's points
  RowPoints& b = row_points_;
  b.resize(W);
  std::size_t n = 0;
  for_each_set(fg, W, [&](std::size_t u) { b.u[n++] = static_cast<std::uint32_t>(u); });
  for (std::size_t i = 0; i < n; ++i) {
    const double z = depth[b.u[i]], u = static_cast<double>(b.u[i]);
    b.x[i] = o.x() + z * (ray0.x() + u * step.x());
    b.y[i] = o.y() + z * (ray0.y() + u * step.y());
    b.z[i] = o.z() + z * (ray0.z() + u * step.z());
    b.depth[i] = z;
  }
  // voxel_key's cells (its floor, in 32 bits: the range check keeps them below 2^20).
  for (std::size_t i = 0; i < n; ++i) {
    const auto cell = [inv](double c) {
      const double x = c * inv;
      const auto k = static_cast<std::int32_t>(x);
      return k - static_cast<std::int32_t>(x < static_cast<double>(k));
    };
    b.cx[i] = cell(b.x[i]);
    b.cy[i] = cell(b.y[i]);
    b.cz[i] = cell(b.z[i]);
  }
  double zmax = cloud_zmax_;
  for (std::size_t i = 0; i < n; ++i) zmax = std::max(zmax, b.depth[i]);
  cloud_zmax_ = zmax;
  // Into the voxels: the last point's voxel without a lookup (neighbouring pixels share
  // one), else the table's.
  voxel_sum_.reserve(voxel_sum_.size() + n);
  voxel_count_.reserve(voxel_count_.size() + n);
  Vec3* sum = voxel_sum_.data();
  int* count = voxel_count_.data();
  constexpr std::int64_t bias = std::int64_t{1} << 20;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t key = ((b.cx[i] + bias) << 42) | ((b.cy[i] + bias) << 21) | (b.cz[i] + bias);
    const Vec3 p(b.x[i], b.y[i], b.z[i]);
    if (key == last_key_) {
      sum[last_voxel_] += p;
      ++count[last_voxel_];
    } else {
      add_voxel_point(p, key);
    }
  }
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
  reserve_voxels(1);
  check_voxel_range(p);
  add_voxel_point(p, voxel_key(p, 1.0 / params_.voxel));
}

void Perception::begin_cloud() {
  last_key_ = -1;
  cloud_zmax_ = 0.0;
  raw_.clear();
  raw_depth_.clear();
  // Only the slots the last cloud filled are emptied (the table is sized for the largest).
  for (const std::uint32_t s : voxel_slot_) voxel_table_[s] = VoxelSlot{};
  voxel_slot_.clear();
  voxel_sum_.clear();
  voxel_count_.clear();
}

void Perception::end_cloud() {
  if (params_.voxel <= 0) return;
  raw_.resize(voxel_sum_.size());
  for (std::size_t k = 0; k < voxel_sum_.size(); ++k) raw_[k] = voxel_sum_[k] / voxel_count_[k];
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
          reserve_voxels(W);
          for_each_set(fg + row, W, [&](std::size_t u) {
            const double z = depth[row + u];
            const Vec3 p = o + z * (ray0 + static_cast<double>(u) * step);
            if (!kept_all && !keep(camera, p)) return;
            if (!in_range) check_voxel_range(p);
            add_voxel_point(p, voxel_key(p, inv));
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
    // Voxel centroids mix depths: use the largest depth of the frame for their margin.
    // A point is the robot's when it is within its margin of any link; the link that took the
    // point before is asked first (neighbouring points mostly lie on one link), and the others
    // only when it does not take this one: the same answer as asking them in order.
    cloud_.clear();
    const auto on_link = [&](const Vec3& p, std::size_t k, double m) {
      if ((p - robot_spheres_[k].center).squaredNorm() > robot_spheres_[k].radius * robot_spheres_[k].radius) return false;
      return point_distance(p, robot[k]) <= m;
    };
    std::size_t last_link = robot.size();  // none yet
    for (std::size_t i = 0; i < raw_.size(); ++i) {
      const Vec3& p = raw_[i];
      const double z = P.voxel > 0 ? zmax : raw_depth_[i];
      const double m = P.self_margin + P.self_margin_z2 * z * z;
      bool on_robot = last_link < robot.size() && on_link(p, last_link, m);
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
      if (!on_robot) {
        cloud_.push_back(p);
        continue;
      }
      for (std::size_t j = 0; j < tracks.size(); ++j) {
        const geometry::BoundingSphere& b = track_spheres_[j];
        if ((p - b.center).squaredNorm() > b.radius * b.radius) continue;
        if (point_distance(p, tracks[j].volume) <= P.near_person) {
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
    obstacles_.resize(tracks.size());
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
