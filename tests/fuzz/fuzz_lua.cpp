// The Lua API on random call sequences: a fresh sandboxed Runtime per input (with a time and a
// memory budget, as a GA worker has) runs lua_api_driver.lua, which reads the bytes as a program
// of tg calls and object methods with random arguments. A call may fail with a clear message;
// an error that is not one, an internal error, a crash or a sanitizer report is a finding.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fuzz_support.h"
#include "script/runtime.h"

namespace {

std::string driver_text() {
  const std::string path = std::string(TWINGUARD_ROOT_DIR) + "/tests/fuzz/lua_api_driver.lua";
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "fuzz_lua: cannot read %s\n", path.c_str());
    std::abort();
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The bytes as a Lua string literal (every byte as a decimal escape).
std::string lua_literal(const std::uint8_t* data, std::size_t size) {
  std::string s = "\"";
  for (std::size_t i = 0; i < size; ++i) s += "\\" + std::to_string(static_cast<int>(data[i]));
  return s + "\"";
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string driver = driver_text();
  static const std::string out = [] {
    const char* tmp = std::getenv("TMPDIR");
    const std::string dir = std::string(tmp && *tmp ? tmp : "/tmp") + "/twinguard_fuzz_lua_" + std::to_string(getpid());
    std::filesystem::create_directories(dir);
    return dir;
  }();
  if (size > 4096) return 0;  // a program of at most 48 calls reads far fewer bytes
  return tg::fuzz::expect_clear_errors([&] {
    tg::script::RunOptions o;
    o.root = TWINGUARD_ROOT_DIR;
    o.out_dir = out;
    o.sandbox = true;
    o.time_limit_s = 2.0;
    o.memory_limit_mb = 256.0;
    tg::script::Runtime rt(o);
    rt.run_string(driver, "lua_api_driver.lua");
    const std::string result = rt.eval_string("return fuzz_main(" + lua_literal(data, size) + ")");
    if (result != "ok") {
      std::fprintf(stderr, "fuzz_lua: %s\n", result.c_str());
      std::abort();
    }
  });
}
