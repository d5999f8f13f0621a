#pragma once
// libFuzzer targets: each feeds the fuzzer's bytes to one reader or algorithm and lets only
// tg::Error (the clear, named error every bad input must give) pass. Anything else — a crash,
// a sanitizer report, another exception, a hang the fuzzer times out — is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"

namespace tg::fuzz {

template <class F>
int expect_clear_errors(F&& f) {
  try {
    f();
  } catch (const tg::Error&) {
    // the documented outcome for bad input
  }
  return 0;
}

inline std::string text_of(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace tg::fuzz
