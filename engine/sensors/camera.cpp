#include "sensors/camera.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "core/cpu.h"
#include "core/error.h"

namespace tg::sensors {
namespace {

// The faults' random stream is the camera's seed through another constant than the noise's.
constexpr std::uint64_t kFaultStream = 0x6661756c7473ull;  // "faults"

std::string camera_name(const CameraSpec& spec) { return "camera '" + spec.name + "'"; }

// The frames a latency ring keeps: the one rendered at t - latency is at most ceil(latency *
// rate) + 1 ticks back. Bounded, as each is a whole image.
constexpr std::size_t kMaxPastFrames = 256;
std::size_t past_frames(double latency, double rate_hz) {
  return static_cast<std::size_t>(std::ceil(latency * rate_hz - 1e-9)) + 2;
}

// Pixels with a measurement (depth > 0 and finite): 32-bit counts in chunks (so that the loop
// vectorizes), summed in 64 bits. Built twice (core/cpu.h).
TG_ALWAYS_INLINE long long count_valid_body(const float* depth, std::size_t n_px) {
  const float inf = std::numeric_limits<float>::infinity();
  long long n = 0;
  constexpr std::size_t kChunk = std::size_t{1} << 30;
  for (std::size_t i0 = 0; i0 < n_px; i0 += kChunk) {
    const std::size_t i1 = std::min(n_px, i0 + kChunk);
    std::uint32_t c = 0;
    for (std::size_t i = i0; i < i1; ++i)
      c += static_cast<std::uint32_t>(depth[i] > 0.0f) & static_cast<std::uint32_t>(depth[i] < inf);  // false for NaN
    n += c;
  }
  return n;
}
TG_FLATTEN
long long count_valid_baseline(const float* depth, std::size_t n) { return count_valid_body(depth, n); }
#if TG_HAVE_AVX2_BUILD
TG_FLATTEN
TG_AVX2_TARGET long long count_valid_avx2(const float* depth, std::size_t n) { return count_valid_body(depth, n); }
#endif

long long count_valid(const std::vector<float>& depth) {
#if TG_HAVE_AVX2_BUILD
  if (cpu::avx2()) return count_valid_avx2(depth.data(), depth.size());
#endif
  return count_valid_baseline(depth.data(), depth.size());
}

}  // namespace

void validate(const CameraSpec& spec) {
  render::validate(spec.K);
  if (!(std::isfinite(spec.rate_hz) && spec.rate_hz > 0.0 && spec.rate_hz <= 1000.0))
    throw Error(camera_name(spec) + ": rate_hz must be in (0, 1000], got " + std::to_string(spec.rate_hz));
  for (std::size_t i = 0; i < spec.faults.size(); ++i) {
    const Fault& f = spec.faults[i];
    const std::string where = camera_name(spec) + ": fault " + std::to_string(i + 1);
    validate(f, where);
    if (f.kind == FaultKind::Latency && past_frames(f.value, spec.rate_hz) > kMaxPastFrames)
      throw Error(where + " (latency): " + number_text(f.value) + " s at " + number_text(spec.rate_hz) + " Hz needs " +
                  std::to_string(past_frames(f.value, spec.rate_hz)) + " past frames, more than " +
                  std::to_string(kMaxPastFrames) + " (lower the latency or the rate)");
  }
}

Camera::Camera(CameraSpec spec) : spec_(std::move(spec)), rng_(spec_.seed), fault_rng_(spec_.seed ^ kFaultStream) {
  validate(spec_);
  nan_burst_.resize(spec_.K.width, spec_.K.height);
  size_ring();
}

void Camera::add_fault(const Fault& fault) {
  spec_.faults.push_back(fault);
  try {
    validate(spec_);
  } catch (...) {
    spec_.faults.pop_back();
    throw;
  }
  size_ring();
}

void Camera::size_ring() {
  double latency = -1.0;
  for (const Fault& f : spec_.faults)
    if (f.kind == FaultKind::Latency) latency = std::max(latency, f.value);
  if (latency < 0.0) return;
  const std::size_t n = past_frames(latency, spec_.rate_hz);
  if (n <= ring_.size()) return;
  // Reorder the frames kept so far oldest first, then grow; the buffers are sized now.
  std::vector<Past> ring(n);
  for (std::size_t j = 0; j < ring_count_; ++j) {
    const std::size_t from = (ring_head_ + ring_.size() - ring_count_ + j) % ring_.size();
    ring[j] = std::move(ring_[from]);
  }
  const std::size_t px = static_cast<std::size_t>(spec_.K.width) * static_cast<std::size_t>(spec_.K.height);
  const bool all = spec_.images == render::Images::All;
  for (Past& p : ring) {
    p.frame.depth.reserve(px);
    if (all) {
      p.frame.rgb.reserve(3 * px);
      p.frame.ids.reserve(px);
    }
  }
  frame_.depth.reserve(px);
  if (all) {
    frame_.rgb.reserve(3 * px);
    frame_.ids.reserve(px);
  }
  ring_head_ = ring_count_ % n;
  ring_ = std::move(ring);
}

bool Camera::due(double t) const {
  // Tick k is at k / rate; 1e-6 absorbs the rounding of t accumulated step by step.
  return static_cast<long long>(std::floor(t * spec_.rate_hz + 1e-6)) > last_tick_;
}

void Camera::capture(render::Renderer& renderer, const render::Snapshot& snapshot, const Pose& X_WC, double t) {
  Camera* self = this;
  capture_set(renderer, snapshot, std::span<Camera* const>(&self, 1), std::span<const Pose>(&X_WC, 1), t);
}

Camera::Tick Camera::begin_tick(double t, const Pose& X_WC) {
  last_tick_ = static_cast<long long>(std::floor(t * spec_.rate_hz + 1e-6));
  tick_faults_ = active_faults(spec_.faults, t);
  tick_t_ = t;
  tick_X_WC_ = X_WC;
  if (tick_faults_.dropout) {
    ++counts_.dropped;
    return Tick::Skip;
  }
  if (tick_faults_.frozen) {
    if (frames_ == 0) {  // no good frame to resend yet
      ++counts_.dropped;
      return Tick::Skip;
    }
    ++counts_.frozen;
    ++frames_;
    last_time_ = t;
    fresh_ = false;
    return Tick::Skip;
  }
  return Tick::Render;
}

void Camera::finish_tick() {
  render::Frame& f = target();
  const ActiveFaults& a = tick_faults_;
  if (a.noise_factor > 1.0 && spec_.noise.enabled) {
    // Its own cache: the nominal one stays valid for the frames after the fault, and the
    // cache's key (the exact parameters) makes a changed factor start its entries anew.
    DepthNoise n = spec_.noise;
    n.sigma_a *= a.noise_factor;
    n.sigma_b *= a.noise_factor;
    apply_depth_noise(f, spec_.K, n, rng_, fault_noise_cache_);
    ++counts_.noisy;
  } else {
    apply_depth_noise(f, spec_.K, spec_.noise, rng_, noise_cache_);
  }
  if (a.nan_fraction > 0.0) counts_.nan_pixels += nan_burst_.apply(f, a.nan_fraction, fault_rng_);
  if (ring_.empty()) {
    deliver(tick_t_, tick_X_WC_);
    return;
  }
  Past& rendered = ring_[ring_head_];
  rendered.X_WC = tick_X_WC_;
  rendered.t = tick_t_;
  ring_head_ = (ring_head_ + 1) % ring_.size();
  ring_count_ = std::min(ring_count_ + 1, ring_.size());
  // The newest frame at least `latency` old, if it is newer than the one delivered last (a
  // latency that sets in delays the frames: nothing arrives until the first is old enough).
  const double newest = tick_t_ - a.latency + 1e-6;
  for (std::size_t j = 0; j < ring_count_; ++j) {
    const Past& p = ring_[(ring_head_ + ring_.size() - 1 - j) % ring_.size()];
    if (p.t > newest) continue;
    if (frames_ > 0 && !(p.t > stamp_)) break;
    frame_ = p.frame;  // the buffers' capacity is reused
    if (p.t < tick_t_ - 1e-9) ++counts_.late;
    deliver(p.t, p.X_WC);
    return;
  }
  ++counts_.dropped;
}

void Camera::deliver(double stamp, const Pose& X_WC) {
  stamp_ = stamp;
  X_WC_ = X_WC;
  last_time_ = tick_t_;
  ++frames_;
  fresh_ = true;
  valid_pixels_ = count_valid(frame_.depth);
}

void capture_set(render::Renderer& renderer, const render::Snapshot& snapshot, std::span<Camera* const> cameras,
                 std::span<const Pose> X_WC, double t) {
  TG_ASSERT(cameras.size() == X_WC.size(), "capture_set: one pose per camera");
  // The camera rendered before this one, whose noise (and faults) run while this one rasterizes.
  Camera* pending = nullptr;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    Camera& c = *cameras[i];
    if (c.begin_tick(t, X_WC[i]) == Camera::Tick::Skip) continue;
    renderer.draw(snapshot, c.spec_.K, X_WC[i], c.spec_.images);
    if (pending) pending->finish_tick();
    renderer.read(c.target());
    pending = &c;
  }
  if (pending) pending->finish_tick();
}

}  // namespace tg::sensors
