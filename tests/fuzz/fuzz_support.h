#pragma once
// libFuzzer targets: each feeds the fuzzer's bytes to one reader or algorithm and lets only
// tg::Error (the clear, named error every bad input must give) pass. Anything else — a crash,
// a sanitizer report, another exception, a hang the fuzzer times out — is a finding.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <unistd.h>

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

// The bytes as a file (for readers that take a path): one file per process, rewritten for every
// input, under TMPDIR (or /tmp), named with the suffix the reader expects.
inline std::string as_file(const std::uint8_t* data, std::size_t size, const char* suffix) {
  const char* tmp = std::getenv("TMPDIR");
  const std::string path = std::string(tmp && *tmp ? tmp : "/tmp") + "/twinguard_fuzz_" + std::to_string(getpid()) + suffix;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();  // the harness cannot run: not a finding of the code under test
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

}  // namespace tg::fuzz
