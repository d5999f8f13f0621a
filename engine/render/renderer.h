#pragma once
// Offscreen OpenGL renderer of a Snapshot: colour (simple headlight shading), metric depth along
// the optical axis, and object ids, read back into a Frame; or the depth alone. Needs a current
// GlContext. Closed meshes are drawn without their back faces.
#include <memory>
#include <string>

#include "render/gl_context.h"
#include "render/scene.h"

namespace tg::render {

// Where depth-only images are rasterized: by the GL, or by DepthRasterizer on the CPU (the
// faster where the GL itself is a software rasterizer).
enum class DepthBackend { Gl, Cpu };
// cpu when the GL renderer string names a software rasterizer (llvmpipe, softpipe, swrast,
// SwiftShader), gl otherwise; TWINGUARD_DEPTH_RENDERER=gl|cpu|auto overrides it (tg::Error for
// any other value).
DepthBackend default_depth_backend(const std::string& gl_renderer);

class Renderer {
 public:
  // tg::Error when shaders or framebuffers cannot be made (says which).
  explicit Renderer(GlContext& context);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Uploads the snapshot's meshes (once per set of meshes; instances may change every frame).
  void upload_meshes(const Snapshot& snapshot);
  // Renders the instances seen from a camera at X_WC (camera frame: x right, y down, z forward).
  // Images::Depth renders and reads back only the depth image (rgb and ids come back empty).
  void render(const Snapshot& snapshot, const Intrinsics& K, const Pose& X_WC, Frame& out, Images images = Images::All);
  // The same in two halves: draw() hands the frame to the GL and returns while it rasterizes
  // (on llvmpipe, in its own threads); read() waits for it and reads it back. Work between the
  // two overlaps the rasterization.
  void draw(const Snapshot& snapshot, const Intrinsics& K, const Pose& X_WC, Images images = Images::All);
  void read(Frame& out);

  // The backend of Images::Depth renders (colour and ids always come from the GL).
  DepthBackend depth_backend() const;
  void set_depth_backend(DepthBackend backend);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tg::render
