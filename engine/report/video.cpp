#include "report/video.h"

#include <dlfcn.h>


#include "core/error.h"
#include "core/module.h"

namespace tg::report {
namespace {

struct Module {
  void* (*open)(const char*, int, int, double, char*, int) = nullptr;
  int (*write)(void*, const unsigned char*) = nullptr;
  void (*close)(void*) = nullptr;
  std::string why;
};

const Module& module() {
  static const Module m = [] {
    Module r;
    static const char* const names[] = {"tg_video_open", "tg_video_write", "tg_video_close"};
#ifdef TG_VIDEO_MODULE
    const char* built = TG_VIDEO_MODULE;
#else
    const char* built = nullptr;
#endif
    void* lib = load_module("libtg_video.so", built, names, 3, "a video module", r.why);
    if (!lib) return r;
    r.open = reinterpret_cast<decltype(r.open)>(dlsym(lib, names[0]));
    r.write = reinterpret_cast<decltype(r.write)>(dlsym(lib, names[1]));
    r.close = reinterpret_cast<decltype(r.close)>(dlsym(lib, names[2]));
    return r;
  }();
  return m;
}

}  // namespace

VideoWriter::VideoWriter(const std::string& path, int width, int height, double fps)
    : path_(path), width_(width), height_(height) {
  if (width < 2 || height < 2 || width % 2 || height % 2)
    throw Error("video '" + path + "': width and height must be even and >= 2, got " + std::to_string(width) + " x " +
                std::to_string(height));
  if (!(fps > 0.0 && fps <= 1000.0)) throw Error("video '" + path + "': fps must be in (0, 1000]");
  const Module& m = module();
  if (!m.open) throw Error("cannot write video '" + path + "': the video module is missing (" + m.why + ")");
  char err[512] = {0};
  handle_ = m.open(path.c_str(), width, height, fps, err, sizeof err);
  if (!handle_) throw Error("cannot write video '" + path + "': " + err);
}

VideoWriter::~VideoWriter() {
  if (handle_) module().close(handle_);
}

void VideoWriter::write(const std::uint8_t* rgb) {
  if (module().write(handle_, rgb) != 0) throw Error("video '" + path_ + "': writing a frame failed");
  ++frames_;
}

}  // namespace tg::report
