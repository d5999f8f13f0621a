#pragma once
// Three kinds of checks (DESIGN.md): internal invariants abort with file:line (TG_ASSERT);
// user input errors throw tg::Error with a message that says what, where and what was
// expected; numeric trouble is counted as a warning in the simulation state (world/state.h).
#include <stdexcept>
#include <string>

namespace tg {

// A user-facing error. The message is complete and printed as it is ("file:line: what").
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// A number in a message, short whatever its size ("%g": 1e+300, not 300 digits as std::to_string).
std::string number_text(double v);

[[noreturn]] void invariant_failed(const char* expr, const char* file, int line,
                                   const std::string& message);

}  // namespace tg

#define TG_ASSERT(cond, message)                                        \
  do {                                                                  \
    if (!(cond)) ::tg::invariant_failed(#cond, __FILE__, __LINE__, (message)); \
  } while (0)
