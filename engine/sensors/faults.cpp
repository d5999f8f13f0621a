#include "sensors/faults.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace tg::sensors {
namespace {

constexpr FaultKind kKinds[] = {FaultKind::Dropout, FaultKind::Frozen, FaultKind::Latency, FaultKind::NanBurst,
                                FaultKind::Noise};

}  // namespace

const char* fault_kind_name(FaultKind kind) {
  switch (kind) {
    case FaultKind::Dropout: return "dropout";
    case FaultKind::Frozen: return "frozen";
    case FaultKind::Latency: return "latency";
    case FaultKind::NanBurst: return "nan_burst";
    case FaultKind::Noise: return "noise";
  }
  return "?";
}

FaultKind parse_fault_kind(const std::string& name) {
  for (FaultKind k : kKinds)
    if (name == fault_kind_name(k)) return k;
  std::string valid;
  for (FaultKind k : kKinds) valid += (valid.empty() ? "" : ", ") + std::string(fault_kind_name(k));
  throw Error("unknown fault kind '" + name + "' (valid: " + valid + ")");
}

bool fault_has_value(FaultKind kind) {
  return kind == FaultKind::Latency || kind == FaultKind::NanBurst || kind == FaultKind::Noise;
}

double fault_value_min(FaultKind kind) { return kind == FaultKind::Noise ? 1.0 : 0.0; }

double fault_value_max(FaultKind kind) {
  switch (kind) {
    case FaultKind::Latency: return 1.0;
    case FaultKind::NanBurst: return 1.0;
    case FaultKind::Noise: return 100.0;
    default: return 0.0;
  }
}

std::string fault_value_doc(FaultKind kind) {
  const char* meaning = kind == FaultKind::Latency    ? "the delay in seconds"
                        : kind == FaultKind::NanBurst ? "the fraction of NaN pixels"
                        : kind == FaultKind::Noise    ? "the factor on the noise's standard deviations"
                                                      : "unused";
  if (!fault_has_value(kind)) return meaning;
  return std::string(meaning) + ", in [" + number_text(fault_value_min(kind)) + ", " + number_text(fault_value_max(kind)) + "]";
}

void validate(const Fault& f, const std::string& where) {
  const std::string what = where + " (" + fault_kind_name(f.kind) + ")";
  if (!std::isfinite(f.from_s) || !std::isfinite(f.to_s))
    throw Error(what + ": from and to must be finite times (s), got from = " + number_text(f.from_s) + ", to = " + number_text(f.to_s));
  if (f.to_s < f.from_s)
    throw Error(what + ": to (" + number_text(f.to_s) + " s) must not be before from (" + number_text(f.from_s) + " s)");
  if (!fault_has_value(f.kind)) return;
  const double lo = fault_value_min(f.kind), hi = fault_value_max(f.kind);
  if (!(std::isfinite(f.value) && f.value >= lo && f.value <= hi))
    throw Error(what + ": value must be " + fault_value_doc(f.kind) + "; got " + number_text(f.value));
}

ActiveFaults active_faults(std::span<const Fault> faults, double t) {
  ActiveFaults a;
  for (const Fault& f : faults) {
    if (!active(f, t)) continue;
    switch (f.kind) {
      case FaultKind::Dropout: a.dropout = true; break;
      case FaultKind::Frozen: a.frozen = true; break;
      case FaultKind::Latency: a.latency = std::max(a.latency, f.value); break;
      case FaultKind::NanBurst: a.nan_fraction = std::max(a.nan_fraction, f.value); break;
      case FaultKind::Noise: a.noise_factor = std::max(a.noise_factor, f.value); break;
    }
  }
  return a;
}

void NanBurst::resize(int width, int height) {
  width_ = width;
  height_ = height;
  bw_ = (width + kBlock - 1) / kBlock;
  bh_ = (height + kBlock - 1) / kBlock;
  order_.resize(static_cast<std::size_t>(bw_) * static_cast<std::size_t>(bh_));
  for (std::size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
}

long long NanBurst::apply(render::Frame& frame, double fraction, std::mt19937_64& rng) {
  if (frame.width != width_ || frame.height != height_) resize(frame.width, frame.height);
  const std::size_t W = static_cast<std::size_t>(frame.width);
  const long long total = static_cast<long long>(frame.width) * frame.height;
  const long long target = std::llround(std::clamp(fraction, 0.0, 1.0) * static_cast<double>(total));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const bool ids = !frame.ids.empty();
  long long left = target;
  const std::size_t n = order_.size();
  for (std::size_t k = 0; k < n && left > 0; ++k) {
    // Partial Fisher-Yates: block k is drawn uniformly from those not drawn yet this frame.
    const std::size_t j = k + static_cast<std::size_t>(rng() % (n - k));
    std::swap(order_[k], order_[j]);
    const int b = order_[k];
    const int u0 = (b % bw_) * kBlock, v0 = (b / bw_) * kBlock;
    const int u1 = std::min(u0 + kBlock, frame.width), v1 = std::min(v0 + kBlock, frame.height);
    for (int v = v0; v < v1 && left > 0; ++v)
      for (int u = u0; u < u1 && left > 0; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + static_cast<std::size_t>(u);
        frame.depth[i] = nan;
        if (ids) frame.ids[i] = 0;
        --left;
      }
  }
  return target - left;
}

}  // namespace tg::sensors
