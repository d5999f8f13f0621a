#include "render/gl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>

#include <cstring>
#include <vector>

namespace tg::render {
namespace {

template <class F>
F proc(const char* name) {
  return reinterpret_cast<F>(eglGetProcAddress(name));
}

bool has_extension(const char* list, const char* ext) {
  if (!list) return false;
  const std::size_t n = std::strlen(ext);
  for (const char* p = std::strstr(list, ext); p; p = std::strstr(p + 1, ext))
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

// Displays to try, best first: NVIDIA devices, other devices, then Mesa surfaceless.
std::vector<std::pair<EGLDisplay, std::string>> candidate_displays() {
  std::vector<std::pair<EGLDisplay, std::string>> out;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_display = proc<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (!get_display) return out;
  if (has_extension(client, "EGL_EXT_platform_device")) {
    auto query_devices = proc<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
    auto query_string = proc<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
    EGLDeviceEXT devices[16];
    EGLint n = 0;
    if (query_devices && query_devices(16, devices, &n)) {
      std::vector<std::pair<EGLDisplay, std::string>> nvidia, other;
      for (EGLint i = 0; i < n; ++i) {
        const char* ext = query_string ? query_string(devices[i], EGL_EXTENSIONS) : nullptr;
        const bool is_nvidia = ext && std::strstr(ext, "EGL_NV_device_cuda");
        EGLDisplay d = get_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (d != EGL_NO_DISPLAY) (is_nvidia ? nvidia : other).emplace_back(d, "device");
      }
      out.insert(out.end(), nvidia.begin(), nvidia.end());
      out.insert(out.end(), other.begin(), other.end());
    }
  }
  if (has_extension(client, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay d = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (d != EGL_NO_DISPLAY) out.emplace_back(d, "surfaceless");
  }
  return out;
}

}  // namespace

std::unique_ptr<GlContext> GlContext::create(std::string* why) {
  for (auto& [display, platform] : candidate_displays()) {
    EGLint major = 0, minor = 0;
    if (!eglInitialize(display, &major, &minor)) continue;
    if (!eglBindAPI(EGL_OPENGL_API)) {
      eglTerminate(display);
      continue;
    }
    const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint count = 0;
    if (!eglChooseConfig(display, config_attribs, &config, 1, &count) || count == 0) {
      // Surfaceless displays may offer configs without pbuffer support.
      const EGLint any[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      if (!eglChooseConfig(display, any, &config, 1, &count) || count == 0) {
        eglTerminate(display);
        continue;
      }
    }
    const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                  EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    EGLContext ctx = eglCreateContext(display, config, EGL_NO_CONTEXT, ctx_attribs);
    if (ctx == EGL_NO_CONTEXT) {
      eglTerminate(display);
      continue;
    }
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
      eglDestroyContext(display, ctx);
      eglTerminate(display);
      continue;
    }
    std::unique_ptr<GlContext> c(new GlContext());
    c->display_ = display;
    c->context_ = ctx;
    c->platform_ = platform;
    const GLubyte* r = glGetString(GL_RENDERER);
    c->renderer_ = r ? reinterpret_cast<const char*>(r) : "unknown";
    return c;
  }
  if (why) *why = "no EGL display with OpenGL 3.3 could be opened (headless rendering needs Mesa's EGL or an NVIDIA driver)";
  return nullptr;
}

GlContext::~GlContext() {
  if (display_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context_) eglDestroyContext(display_, context_);
    eglTerminate(display_);
  }
}

void GlContext::make_current() { eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_); }

}  // namespace tg::render
