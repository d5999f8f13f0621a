// The JSON reader on arbitrary text; what it accepts is walked whole.
#include "core/json.h"
#include "fuzz_support.h"

namespace {
std::size_t walk(const tg::JsonValue& v, int depth) {
  std::size_t n = 1;
  if (depth > 10000) return n;
  if (v.is_array())
    for (const auto& x : v.array()) n += walk(x, depth + 1);
  return n;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return tg::fuzz::expect_clear_errors([&] {
    const tg::JsonValue v = tg::parse_json(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.json");
    (void)walk(v, 0);
  });
}
