// The PNG readers (libpng through report/png) on arbitrary bytes written as a .png file: the
// 16-bit grey reader, the depth frame made from it, and the 8-bit RGB reader. Each gives an
// image of exactly width x height values or a tg::Error.
#include <cstdlib>

#include "fuzz_support.h"
#include "recorded/recorded.h"
#include "report/png.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = tg::fuzz::as_file(data, size, ".png");
  tg::fuzz::expect_clear_errors([&] {
    const tg::report::Gray16Image g = tg::report::read_png_gray16(path);
    if (g.width <= 0 || g.height <= 0) std::abort();
    if (g.values.size() != static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height)) std::abort();
    tg::recorded::CameraInfo info;
    info.camera.width = g.width;
    info.camera.height = g.height;
    info.source = "fuzz.json";
    const tg::recorded::DepthFrame f = tg::recorded::read_depth_frame(path, info);
    if (f.depth.size() != g.values.size() || f.valid < 0 || f.valid > static_cast<long long>(f.depth.size())) std::abort();
  });
  return tg::fuzz::expect_clear_errors([&] {
    const tg::report::RgbImage c = tg::report::read_png_rgb(path);
    if (c.width <= 0 || c.height <= 0) std::abort();
    if (c.rgb.size() != 3 * static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height)) std::abort();
  });
}
