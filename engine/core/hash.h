#pragma once
// FNV-1a over the exact bits of values: two states hash alike only when they are bit-identical.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

namespace tg {

// A 64-bit integer key mixed so that every bit of it moves every bit of the result (SplitMix64's
// finalizer): the slot of a key in an open-addressing table of a power-of-two size is
// mix64(key) & (size - 1). Packed grid keys need it: a plain multiply's middle bits leave out
// the high cells.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The home slot of a packed grid key in an open-addressing table of mask + 1 slots (a power of
// two): the voxel grid's and the clustering grid's.
inline std::size_t grid_slot(std::int64_t key, std::size_t mask) {
  return static_cast<std::size_t>(mix64(static_cast<std::uint64_t>(key))) & mask;
}

// floor of a value well inside the int64 range, without a libm call (x86-64's baseline has no
// rounding instruction): the cell index of a grid coordinate.
inline std::int64_t floor_cell(double x) {
  const auto i = static_cast<std::int64_t>(x);
  return i - (x < static_cast<double>(i));
}

class Hasher {
 public:
  void add_bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= p[i];
      h_ *= 1099511628211ull;
    }
  }
  void add(double v) { add_bytes(&v, sizeof v); }
  void add(std::span<const double> v) { add_bytes(v.data(), v.size_bytes()); }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

}  // namespace tg
