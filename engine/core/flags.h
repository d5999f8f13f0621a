#pragma once
// Scanning byte masks (one byte per pixel or point, non-zero = set) that are mostly zero.
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace tg {

// Calls f(i) for every non-zero byte of flags[0, n) in order, skipping zero bytes eight at a time.
template <class F>
void for_each_set(const std::uint8_t* flags, std::size_t n, F&& f) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    std::uint64_t word;
    std::memcpy(&word, flags + i, 8);
    if (!word) continue;
    for (std::size_t k = i; k < i + 8; ++k)
      if (flags[k]) f(k);
  }
  for (; i < n; ++i)
    if (flags[i]) f(i);
}

}  // namespace tg
