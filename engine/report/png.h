#pragma once
// PNG files through libpng: 8-bit RGB images and 16-bit single-channel images (depth in mm).
// libpng directly, not OpenCV's imgcodecs, whose dependencies cost every start of the program.
#include <cstdint>
#include <string>
#include <vector>

namespace tg::report {

// rgb holds width * height * 3 bytes, rows top to bottom. tg::Error naming the file on failure.
void write_png_rgb(const std::string& path, int width, int height, const std::uint8_t* rgb);
void write_png_gray16(const std::string& path, int width, int height, const std::uint16_t* values);
// The same RGB image as PNG bytes in `out` (its capacity reused), at zlib level `level` (0..9).
void encode_png_rgb(int width, int height, const std::uint8_t* rgb, std::vector<std::uint8_t>& out, int level = 1);

}  // namespace tg::report

namespace tg::report {

// A 16-bit single-channel PNG read whole (rows top to bottom). tg::Error naming the file when
// it is missing, not a PNG, or not 16-bit grey (a depth image saved as 8-bit or colour says so).
struct Gray16Image {
  int width = 0, height = 0;
  std::vector<std::uint16_t> values;
};
Gray16Image read_png_gray16(const std::string& path);

// An 8-bit RGB PNG read whole (as write_png_rgb and the plots write them); tg::Error otherwise.
struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3, rows top to bottom
};
RgbImage read_png_rgb(const std::string& path);

}  // namespace tg::report
