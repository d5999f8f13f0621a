#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace tg {

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void invariant_failed(const char* expr, const char* file, int line, const std::string& message) {
  std::fprintf(stderr, "twinguard: internal error at %s:%d: %s (%s)\n", file, line,
               message.c_str(), expr);
  std::abort();
}

}  // namespace tg
