#include "core/module.h"

#include <dlfcn.h>
#include <unistd.h>

#include <filesystem>
#include <vector>

namespace tg {

void* load_module(const std::string& file_name, const char* build_path, const char* const* symbols, int n_symbols,
                  const std::string& what, std::string& why) {
  std::vector<std::string> tried;
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0) {
    exe[n] = '\0';
    tried.push_back((std::filesystem::path(exe).parent_path() / file_name).string());
  }
  if (build_path && *build_path) tried.emplace_back(build_path);
  why.clear();
  for (const std::string& path : tried) {
    void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
      const char* e = dlerror();
      why += (why.empty() ? "" : "; ") + path + ": " + (e ? e : "cannot load");
      continue;
    }
    bool all = true;
    for (int k = 0; k < n_symbols && all; ++k) all = dlsym(lib, symbols[k]) != nullptr;
    if (all) return lib;
    why += (why.empty() ? "" : "; ") + path + ": not " + what;
  }
  return nullptr;
}

}  // namespace tg
