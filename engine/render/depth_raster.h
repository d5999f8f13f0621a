#pragma once
// A depth-only triangle rasterizer on the CPU, for perception cameras where the GL is itself a
// software rasterizer (Mesa's llvmpipe): the same pinhole projection, pixel centres and
// coverage as the GL path (a pixel is covered when its centre is inside a triangle or within
// 1e-6 px of an edge), depth interpolated perspective-correctly (1/z is affine in the image),
// triangles clipped at the near plane and depths beyond the far plane dropped, back faces of
// closed meshes culled. One thread, no GL state: per-vertex frustum outcodes skip parts and
// triangles a camera cannot see, and a triangle costs its setup and its rows' covered spans.
// On llvmpipe it is faster than the GL for the cameras' few thousand small triangles
// (render_bench compares the two in the same run); with a GPU the GL path stays.
#include <cstdint>
#include <span>
#include <vector>

#include "core/cpu.h"
#include "render/scene.h"

namespace tg::render {

// Triangles in the world frame: vertex positions (x, y, z first of `stride` floats per vertex),
// triangle indices into them, and the parts the indices come in (one per instance).
struct RasterBatch {
  struct Part {
    std::uint32_t first_index = 0, index_count = 0;    // into indices
    std::uint32_t first_vertex = 0, vertex_count = 0;  // the vertices its indices use
    bool closed = false;                               // back faces may be culled
    bool fixed = false;                                // unchanged while fixed_revision is
  };
  const float* positions = nullptr;
  std::size_t stride = 3;
  std::span<const std::uint32_t> indices;
  std::span<const Part> parts;
  // Changes whenever a fixed part's vertices change: the image of the fixed parts seen from one
  // camera pose is kept and reused while it stays the same.
  std::uint64_t fixed_revision = 0;
};

class DepthRasterizer {
 public:
  // Depth along the optical axis (m; 0 where nothing is hit) of the batch seen from a camera at
  // X_WC (x right, y down, z forward), into depth[K.width * K.height], row 0 at the top.
  void render(const RasterBatch& batch, const Intrinsics& K, const Pose& X_WC, float* depth);

  // Triangles rasterized and parts skipped by the bounding-sphere test, in the last render.
  long long triangles() const { return triangles_; }
  long long parts_skipped() const { return skipped_; }
  // Whether the last render reused the image of the fixed parts.
  bool reused_fixed() const { return reused_; }

 private:
  struct Vertex {
    float x, y, z;   // camera frame
    float sx, sy;    // image coordinates (pixel centres at integers), when z > near
  };
  // Into a buffer of 1/z (0: nothing yet), which keeps the nearest surface by its largest value.
  void triangle(const Vertex& a, const Vertex& b, const Vertex& c, const Intrinsics& K, float inv_far, float* inv_depth);
  // The camera's world-to-camera rotation and translation, as plain numbers.
  struct View {
    double R[3][3];
    double t[3];
  };
  // The batch's fixed or moving parts into a buffer of 1/z. Built twice (core/cpu.h): draw
  // calls the baseline or the AVX2 build of one body.
  void draw(const RasterBatch& batch, const Intrinsics& K, const View& view, float* inv_depth, bool fixed);
  void draw_baseline(const RasterBatch& batch, const Intrinsics& K, const View& view, float* inv_depth, bool fixed);
  TG_AVX2_TARGET void draw_avx2(const RasterBatch& batch, const Intrinsics& K, const View& view, float* inv_depth,
                                bool fixed);
  void draw_body(const RasterBatch& batch, const Intrinsics& K, const View& view, float* inv_depth, bool fixed);
  // Images of the fixed parts, one per camera view (the few most recent).
  struct FixedImage {
    Intrinsics K;
    Eigen::Matrix4d X_WC;
    std::uint64_t revision = 0;
    std::vector<float> depth;
    long long used = 0;
  };
  std::vector<FixedImage> fixed_;
  long long clock_ = 0;
  std::vector<Vertex> cam_;
  std::vector<unsigned> codes_;  // per vertex: the frustum planes it is outside of
  long long triangles_ = 0, skipped_ = 0;
  bool reused_ = false;
};

}  // namespace tg::render
