#pragma once
// Optional modules (shared libraries loaded with dlopen when first needed, so that heavy
// dependencies cost nothing to runs that never use them): looked for next to the executable
// first, then where the build put them.
#include <string>

namespace tg {

// The module's handle, or nullptr with `why` saying what was tried and why each failed.
// `symbols` must all resolve (a library without them is "not <what>").
void* load_module(const std::string& file_name, const char* build_path, const char* const* symbols, int n_symbols,
                  const std::string& what, std::string& why);

}  // namespace tg
