#include "report/png.h"

#include <png.h>

#include <cstdio>
#include <cstring>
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

void append_bytes(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}

void flush_nothing(png_structp) {}

}  // namespace

void encode_png_rgb(int width, int height, const std::uint8_t* rgb, std::vector<std::uint8_t>& out, int level) {
  if (width <= 0 || height <= 0) throw Error("cannot encode an empty image as PNG");
  out.clear();
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    throw Error("out of memory encoding a PNG");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw Error("PNG encoding failed");
  }
  png_set_write_fn(png, &out, append_bytes, flush_nothing);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, level < 0 ? 0 : (level > 9 ? 9 : level));
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_write_info(png, info);
  const std::size_t row = static_cast<std::size_t>(width) * 3;
  for (int y = 0; y < height; ++y) png_write_row(png, const_cast<png_bytep>(rgb + static_cast<std::size_t>(y) * row));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
}

void write_png_rgb(const std::string& path, int width, int height, const std::uint8_t* rgb) {
  write(path, width, height, 8, PNG_COLOR_TYPE_RGB, rgb, static_cast<std::size_t>(width) * 3, false);
}

void write_png_gray16(const std::string& path, int width, int height, const std::uint16_t* values) {
  write(path, width, height, 16, PNG_COLOR_TYPE_GRAY, reinterpret_cast<const std::uint8_t*>(values),
        static_cast<std::size_t>(width) * 2, true);
}

}  // namespace tg::report

namespace tg::report {
namespace {

const char* color_name(int color_type) {
  switch (color_type) {
    case PNG_COLOR_TYPE_GRAY: return "grey";
    case PNG_COLOR_TYPE_GRAY_ALPHA: return "grey with alpha";
    case PNG_COLOR_TYPE_PALETTE: return "palette";
    case PNG_COLOR_TYPE_RGB: return "RGB";
    case PNG_COLOR_TYPE_RGB_ALPHA: return "RGBA";
    default: return "unknown colour type";
  }
}

// libpng errors go through longjmp; the message is kept for the tg::Error thrown afterwards.
void on_png_error(png_structp png, png_const_charp message) {
  auto* why = static_cast<std::string*>(png_get_error_ptr(png));
  if (why) *why = message ? message : "libpng error";
  png_longjmp(png, 1);
}

void on_png_warning(png_structp, png_const_charp) {}

}  // namespace

namespace {

// Reads a whole PNG of the given bit depth and colour type into `pixels` (rows top to bottom,
// bytes_per_pixel each); `kind` names what was expected in the error for another format.
void read_png(const std::string& path, int want_depth, int want_color, const char* kind, std::size_t bytes_per_pixel,
              int& width, int& height, std::vector<std::uint8_t>& pixels) {
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw Error(path + ": cannot open (missing file?)");
  unsigned char sig[8] = {0};
  if (std::fread(sig, 1, 8, f.get()) != 8 || png_sig_cmp(sig, 0, 8) != 0) throw Error(path + ": not a PNG file");
  std::string why;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &why, on_png_error, on_png_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw Error(path + ": out of memory reading PNG");
  }
  std::vector<png_bytep> rows;
  // Nothing declared between setjmp and the end needs its destructor skipped: pixels and rows
  // live outside, and a longjmp lands here before they are used again.
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw Error(path + ": corrupt PNG (" + why + ")");
  }
  png_init_io(png, f.get());
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  const int depth = png_get_bit_depth(png, info), color = png_get_color_type(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  if (depth != want_depth || color != want_color) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw Error(path + ": " + kind + "; this one is " + std::to_string(depth) + "-bit " + color_name(color));
  }
  if (w == 0 || h == 0 || w > 20000 || h > 20000) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw Error(path + ": image size " + std::to_string(w) + " x " + std::to_string(h) + " is out of range");
  }
  if (depth == 16) png_set_swap(png);  // to the machine's little-endian uint16
  png_read_update_info(png, info);
  width = static_cast<int>(w);
  height = static_cast<int>(h);
  const std::size_t row_bytes = static_cast<std::size_t>(w) * bytes_per_pixel;
  pixels.resize(row_bytes * h);
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = pixels.data() + static_cast<std::size_t>(y) * row_bytes;
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
}

}  // namespace

Gray16Image read_png_gray16(const std::string& path) {
  Gray16Image img;
  std::vector<std::uint8_t> bytes;
  read_png(path, 16, PNG_COLOR_TYPE_GRAY, "a depth image must be a 16-bit single-channel (grey) PNG", 2, img.width,
           img.height, bytes);
  img.values.resize(bytes.size() / 2);
  std::memcpy(img.values.data(), bytes.data(), bytes.size());
  return img;
}

RgbImage read_png_rgb(const std::string& path) {
  RgbImage img;
  read_png(path, 8, PNG_COLOR_TYPE_RGB, "expected an 8-bit RGB PNG", 3, img.width, img.height, img.rgb);
  return img;
}

}  // namespace tg::report
