#pragma once
// A headless OpenGL 3.3+ core context through EGL, with no X server: the EGL device platform
// (preferring an NVIDIA device when there is one) or Mesa's surfaceless platform (llvmpipe).
#include <memory>
#include <string>

namespace tg::render {

class GlContext {
 public:
  // nullptr with one sentence in *why when no EGL display or GL context can be had.
  static std::unique_ptr<GlContext> create(std::string* why);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  void make_current();
  const std::string& renderer() const { return renderer_; }  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  const std::string& platform() const { return platform_; }  // "device" or "surfaceless"

 private:
  GlContext() = default;
  void* display_ = nullptr;
  void* context_ = nullptr;
  std::string renderer_, platform_;
};

}  // namespace tg::render
