#pragma once
// Helpers of the tests that run Lua scenes in-process and may need headless rendering.
#include <gtest/gtest.h>

#include <string>

#include "render/gl_context.h"
#include "script/runtime.h"
#include "test_support.h"

namespace tg::test {

// Whether an EGL display can be opened here (asked once).
inline bool have_gl() {
  std::string why;
  static const bool ok = render::GlContext::create(&why) != nullptr;
  return ok;
}

// Runs a scene given as text; "" on success, else the error the user would read.
inline std::string run_scene(const std::string& code) {
  TempDir dir;
  script::RunOptions o;
  o.scene_path = dir.file("scene.lua", code);
  o.root = TWINGUARD_ROOT_DIR;
  script::Runtime rt(o);
  try {
    rt.run();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace tg::test

#define TG_REQUIRE_GL() \
  if (!::tg::test::have_gl()) GTEST_SKIP() << "no EGL display: headless rendering unavailable here"
