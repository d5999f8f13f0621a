#pragma once
// `twinguard repl`: a Lua prompt over a Runtime with the scene loaded (tuning mode, so that its
// episode is registered). Line editing and history through libedit when the input is a
// terminal; plain lines otherwise (scripts, tests). Errors print and return to the prompt.
#include <cstdint>
#include <iosfwd>
#include <string>

namespace tg::app {

int run_repl(const std::string& scene, const std::string& root, std::uint64_t seed, std::istream& in, std::ostream& out,
             bool interactive);

}  // namespace tg::app
