#pragma once
// Sensor faults of a camera, scheduled in simulated time: what a real RGB-D driver does when a
// cable, a USB hub or a sensor misbehaves. A camera (sensors/camera.h) holds a list of faults,
// each active for from_s <= t < to_s:
//
//   dropout    no frame is delivered (frame_count does not advance; nothing is rendered)
//   frozen     the last good frame is delivered again (frame_count advances; image, pose and
//              stamp stay those of that frame), as a stuck driver resends a buffer
//   latency    the frame delivered at tick t is the one rendered at t - value (s, 0..1); its
//              stamp is its render time
//   nan_burst  value (0..1) of the pixels of each frame set to NaN, in random 8 x 8 blocks
//   noise      the depth noise's standard deviations times value (1..100)
//
// Overlapping faults: dropout wins over frozen, frozen over latency; nan_burst and noise apply
// to every frame rendered while they are active (their largest values when several are).
// Randomness (the NaN blocks) comes from a stream seeded by the camera's seed, apart from the
// noise model's, so a run is reproducible and a fault leaves the other pixels' noise unchanged.
#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "render/scene.h"

namespace tg::sensors {

enum class FaultKind { Dropout, Frozen, Latency, NanBurst, Noise };

struct Fault {
  FaultKind kind = FaultKind::Dropout;
  double from_s = 0.0, to_s = 0.0;  // active for from_s <= t < to_s
  double value = 0.0;               // latency: s; nan_burst: fraction; noise: factor; else unused
};

// "dropout", "frozen", "latency", "nan_burst", "noise".
const char* fault_kind_name(FaultKind kind);
// tg::Error for a name that is none of them, listing the valid ones.
FaultKind parse_fault_kind(const std::string& name);
// Whether a kind takes a value (latency, nan_burst, noise), and its valid range (inclusive).
bool fault_has_value(FaultKind kind);
double fault_value_min(FaultKind kind);
double fault_value_max(FaultKind kind);
// What a kind's value means, with its range: "the delay in seconds, in [0, 1]" (latency).
std::string fault_value_doc(FaultKind kind);

// tg::Error, prefixed by `where` (e.g. "camera 'front': fault 2"), for from/to that are not
// finite or to < from, or a value outside its kind's range (dropout and frozen ignore it).
void validate(const Fault& fault, const std::string& where);

inline bool active(const Fault& f, double t) { return t >= f.from_s && t < f.to_s; }

// What the faults active at time t do to a frame tick.
struct ActiveFaults {
  bool dropout = false, frozen = false;
  double latency = 0.0;       // s
  double nan_fraction = 0.0;  // 0..1
  double noise_factor = 1.0;  // >= 1
};
ActiveFaults active_faults(std::span<const Fault> faults, double t);

// Per camera, since it was made.
struct FaultCounts {
  long long dropped = 0;     // frame ticks that delivered nothing (dropout; the latency pipeline still filling)
  long long frozen = 0;      // ticks that delivered the last good frame again
  long long late = 0;        // frames delivered after the tick they were rendered at (latency)
  long long nan_pixels = 0;  // pixels set to NaN by nan_burst
  long long noisy = 0;       // frames rendered with a noise factor above 1
};

// Sets a fraction of a frame's depth pixels to NaN (and their ids to 0) in random square
// blocks: exactly round(fraction * pixels) of them, the last block filled partly. The block
// order is a permutation kept here; each frame draws its blocks from it with a partial
// Fisher-Yates shuffle (a uniform random set of blocks, no allocation once sized).
class NanBurst {
 public:
  static constexpr int kBlock = 8;  // px
  // Sizes the permutation for width x height images (allocates; call before the frame loop).
  void resize(int width, int height);
  // The number of pixels set to NaN. Resizes itself first when the frame's size changed.
  long long apply(render::Frame& frame, double fraction, std::mt19937_64& rng);

 private:
  int width_ = 0, height_ = 0, bw_ = 0, bh_ = 0;
  std::vector<int> order_;
};

}  // namespace tg::sensors
