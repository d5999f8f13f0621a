#include "report/png.h"

#include <png.h>

#include <cstdio>
#include <memory>

#include "core/error.h"

namespace tg::report {
namespace {

void write(const std::string& path, int width, int height, int bit_depth, int color_type, const std::uint8_t* data,
           std::size_t row_bytes, bool swap16) {
  if (width <= 0 || height <= 0) throw Error(path + ": cannot write an empty image");
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "wb"), &std::fclose);
  if (!f) throw Error(path + ": cannot open for writing");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    throw Error(path + ": out of memory writing PNG");
  }
  // libpng reports errors by longjmp: nothing with a destructor lives between here and the end.
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw Error(path + ": PNG write failed");
  }
  png_init_io(png, f.get());
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), bit_depth, color_type,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // Fast settings: plots and depth images compress well enough at a low level.
  png_set_compression_level(png, 2);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_write_info(png, info);
  if (swap16) png_set_swap(png);  // our 16-bit values are little-endian in memory; PNG is big-endian
  for (int y = 0; y < height; ++y)
    png_write_row(png, const_cast<png_bytep>(data + static_cast<std::size_t>(y) * row_bytes));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
}

}  // namespace

void write_png_rgb(const std::string& path, int width, int height, const std::uint8_t* rgb) {
  write(path, width, height, 8, PNG_COLOR_TYPE_RGB, rgb, static_cast<std::size_t>(width) * 3, false);
}

void write_png_gray16(const std::string& path, int width, int height, const std::uint16_t* values) {
  write(path, width, height, 16, PNG_COLOR_TYPE_GRAY, reinterpret_cast<const std::uint8_t*>(values),
        static_cast<std::size_t>(width) * 2, true);
}

}  // namespace tg::report
