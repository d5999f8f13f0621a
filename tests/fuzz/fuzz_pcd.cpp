// The PCD reader (our header check, then PCL's IO in its module) on arbitrary bytes written as
// a .pcd file: it either gives finite points or a tg::Error; never zeros for what did not parse.
#include <cstdlib>

#include "fuzz_support.h"
#include "recorded/recorded.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = tg::fuzz::as_file(data, size, ".pcd");
  return tg::fuzz::expect_clear_errors([&] {
    const tg::recorded::Cloud c = tg::recorded::read_pcd(path);
    if (c.dropped < 0) std::abort();
    for (const tg::Vec3& p : c.points)
      if (!p.allFinite()) std::abort();
  });
}
