// The video module (libtg_video.so): OpenCV's VideoWriter behind a C interface, loaded by
// report/video.cpp only when a video is written.
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <cstring>
#include <string>

namespace {

struct Writer {
  cv::VideoWriter writer;
  cv::Mat bgr;
  int width = 0, height = 0;
};

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

}  // namespace

extern "C" {

__attribute__((visibility("default"))) void* tg_video_open(const char* path, int width, int height, double fps,
                                                            char* err, int errlen) {
  const std::string p(path);
  int fourcc = 0;
  if (ends_with(p, ".mp4") || ends_with(p, ".m4v")) fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  else if (ends_with(p, ".avi")) fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  else {
    std::snprintf(err, static_cast<std::size_t>(errlen), "unknown video format (use .mp4 or .avi)");
    return nullptr;
  }
  try {
    auto* w = new Writer();
    w->width = width;
    w->height = height;
    w->bgr.create(height, width, CV_8UC3);
    if (!w->writer.open(p, cv::CAP_FFMPEG, fourcc, fps, cv::Size(width, height), true)) {
      delete w;
      std::snprintf(err, static_cast<std::size_t>(errlen), "OpenCV could not open it (missing folder or codec)");
      return nullptr;
    }
    return w;
  } catch (const std::exception& e) {
    std::snprintf(err, static_cast<std::size_t>(errlen), "%s", e.what());
    return nullptr;
  }
}

__attribute__((visibility("default"))) int tg_video_write(void* handle, const unsigned char* rgb) {
  auto* w = static_cast<Writer*>(handle);
  try {
    for (int r = 0; r < w->height; ++r) {
      unsigned char* dst = w->bgr.ptr<unsigned char>(r);
      const unsigned char* src = rgb + static_cast<std::size_t>(r) * static_cast<std::size_t>(w->width) * 3;
      for (int c = 0; c < w->width; ++c) {
        dst[3 * c] = src[3 * c + 2];
        dst[3 * c + 1] = src[3 * c + 1];
        dst[3 * c + 2] = src[3 * c];
      }
    }
    w->writer.write(w->bgr);
    return 0;
  } catch (const std::exception&) {
    return 1;
  }
}

__attribute__((visibility("default"))) void tg_video_close(void* handle) {
  auto* w = static_cast<Writer*>(handle);
  try {
    w->writer.release();
  } catch (const std::exception&) {
  }
  delete w;
}

}  // extern "C"
