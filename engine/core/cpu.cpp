#include "core/cpu.h"

#include <atomic>
#include <cstdlib>
#include <string_view>

#include "core/error.h"

namespace tg::cpu {
namespace {

bool has_avx2() {
#if TG_HAVE_AVX2_BUILD
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

// TWINGUARD_ISA=baseline in the environment turns the AVX2 builds off for the whole run
// (check_environment refuses values other than auto and baseline).
bool wanted() {
  const char* isa = std::getenv("TWINGUARD_ISA");
  return !(isa && std::string_view(isa) == "baseline");
}

std::atomic<bool>& enabled() {
  static std::atomic<bool> on{has_avx2() && wanted()};
  return on;
}

}  // namespace

bool avx2() { return enabled().load(std::memory_order_relaxed); }

bool set_avx2(bool on) {
  enabled().store(on && has_avx2(), std::memory_order_relaxed);
  return avx2();
}

std::string isa() { return avx2() ? "avx2" : "baseline"; }

void check_environment() {
  const char* isa = std::getenv("TWINGUARD_ISA");
  if (!isa || std::string_view(isa) == "auto" || std::string_view(isa) == "baseline") return;
  throw Error("TWINGUARD_ISA=" + std::string(isa) +
              ": unknown; valid values are auto (the AVX2 builds of the hot loops where the CPU has AVX2) and baseline "
              "(the SSE2 builds everywhere)");
}

}  // namespace tg::cpu
