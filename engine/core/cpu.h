#pragma once
// Hot loops built twice: for the x86-64 baseline (SSE2) and for AVX2, chosen at run time by
// what the CPU has. Both builds are compiled from one always-inline body, with IEEE arithmetic
// as written (AVX2 alone enables no fused multiply-add, and nothing is reassociated), so they
// give the same bits; tests run both and compare (the rasterizer's and the depth noise's own
// tests, and the pinned coexistence episode of twin_test on the baseline build). Only code
// without Eigen's vectorized expressions is built this way: Eigen's reductions sum in the order
// of its packet width, which differs between the two.
//
// The pattern: TG_ALWAYS_INLINE f_body(...); TG_FLATTEN f_baseline(...) and TG_FLATTEN
// TG_AVX2_TARGET f_avx2(...) each call it; f(...) calls f_avx2 when cpu::avx2(), else
// f_baseline. TWINGUARD_ISA=baseline in the environment runs the baseline builds on any CPU
// (to compare the two).
#include <string>

namespace tg::cpu {

// True when the AVX2 builds run: the CPU has AVX2 and they were not turned off.
bool avx2();
// Turns the AVX2 builds off (false) or back on (true, only where the CPU has AVX2); returns
// whether they are on afterwards. For tests and benchmarks that compare the two.
bool set_avx2(bool on);
// "avx2" or "baseline": what the run uses, for reports.
std::string isa();
// tg::Error naming the valid values when TWINGUARD_ISA is set to anything but auto or baseline.
void check_environment();

}  // namespace tg::cpu

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(TG_NO_CPU_DISPATCH)
#define TG_HAVE_AVX2_BUILD 1
#define TG_AVX2_TARGET __attribute__((target("avx2")))
#else
#define TG_HAVE_AVX2_BUILD 0
#define TG_AVX2_TARGET
#endif
#define TG_ALWAYS_INLINE inline __attribute__((always_inline))
// On the two wrappers: everything they call is inlined into them (the body's own helpers and
// lambdas too, which the inliner would otherwise leave out of a function grown this large).
#define TG_FLATTEN __attribute__((flatten))
