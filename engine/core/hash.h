#pragma once
// FNV-1a over the exact bits of values: two states hash alike only when they are bit-identical.
#include <cstdint>
#include <cstring>
#include <span>

namespace tg {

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
