// The strict RFC 4180 reader on arbitrary text; every field it returns, written back with
// csv_field and read again, must come back as it was.
#include <cstdlib>

#include "fuzz_support.h"
#include "report/csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return tg::fuzz::expect_clear_errors([&] {
    const auto records = tg::report::parse_csv(tg::fuzz::text_of(data, size), "fuzz.csv");
    for (const auto& r : records)
      for (const auto& f : r) {
        const auto back = tg::report::parse_csv(tg::report::csv_field(f) + ",x\n", "round trip");
        if (back.size() != 1 || back[0].size() != 2 || back[0][0] != f) std::abort();
      }
  });
}
