#pragma once
// Video files through OpenCV's VideoWriter. OpenCV's video I/O pulls in FFmpeg and GStreamer
// (about 0.2 s of dynamic linking at start-up), so it lives in a module (libtg_video.so) that
// is loaded only when a video is written.
#include <cstdint>
#include <string>

namespace tg::report {

class VideoWriter {
 public:
  // Opens `path` for frames of width x height at fps (the codec follows the extension: .mp4
  // -> MPEG-4 part 2, .avi -> MJPEG). tg::Error when the module, the codec or the file fails.
  VideoWriter(const std::string& path, int width, int height, double fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // One frame of width * height * 3 bytes, RGB, row 0 at the top.
  void write(const std::uint8_t* rgb);
  int width() const { return width_; }
  int height() const { return height_; }
  long long frames() const { return frames_; }
  const std::string& path() const { return path_; }

 private:
  void* handle_ = nullptr;
  std::string path_;
  int width_ = 0, height_ = 0;
  long long frames_ = 0;
};

}  // namespace tg::report
