#include "report/video.h"

#include <dlfcn.h>
#include <unistd.h>

#include <filesystem>
#include <vector>

#include "core/error.h"

namespace tg::report {
namespace {

struct Module {
  void* (*open)(const char*, int, int, double, char*, int) = nullptr;
  int (*write)(void*, const unsigned char*) = nullptr;
  void (*close)(void*) = nullptr;
  std::string why;
};

// Next to the executable first, then where the build put it.
const Module& module() {
  static const Module m = [] {
    Module r;
    std::vector<std::string> tried;
    char exe[4096];
    const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
      exe[n] = '\0';
      tried.push_back((std::filesystem::path(exe).parent_path() / "libtg_video.so").string());
    }
#ifdef TG_VIDEO_MODULE
    tried.push_back(TG_VIDEO_MODULE);
#endif
    for (const std::string& path : tried) {
      void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!lib) {
        const char* e = dlerror();
        r.why += (r.why.empty() ? "" : "; ") + path + ": " + (e ? e : "cannot load");
        continue;
      }
      r.open = reinterpret_cast<decltype(r.open)>(dlsym(lib, "tg_video_open"));
      r.write = reinterpret_cast<decltype(r.write)>(dlsym(lib, "tg_video_write"));
      r.close = reinterpret_cast<decltype(r.close)>(dlsym(lib, "tg_video_close"));
      if (r.open && r.write && r.close) return r;
      r.why += (r.why.empty() ? "" : "; ") + path + ": not a video module";
      r.open = nullptr;
    }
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
