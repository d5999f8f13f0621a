#pragma once
// Offscreen OpenGL renderer of a Snapshot: colour (simple headlight shading), metric depth along
// the optical axis, and object ids, read back into a Frame. Needs a current GlContext.
#include <memory>

#include "render/gl_context.h"
#include "render/scene.h"

namespace tg::render {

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
  void render(const Snapshot& snapshot, const Intrinsics& K, const Pose& X_WC, Frame& out);
  // The same in two halves: draw() hands the frame to the GL and returns while it rasterizes
  // (on llvmpipe, in its own threads); read() waits for it and reads it back. Work between the
  // two overlaps the rasterization.
  void draw(const Snapshot& snapshot, const Intrinsics& K, const Pose& X_WC);
  void read(Frame& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tg::render
