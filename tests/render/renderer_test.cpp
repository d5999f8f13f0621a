// Rendered depth against closed forms; skips when no EGL display can be opened (the
// rasterizer's pinned images need none).
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "core/cpu.h"
#include "core/error.h"
#include "core/hash.h"
#include "render/depth_raster.h"
#include "render/renderer.h"

namespace tg::render {
namespace {

std::unique_ptr<GlContext> context_or_skip() {
  std::string why;
  auto c = GlContext::create(&why);
  return c;
}

#define TG_REQUIRE_GL(ctx)                                                     \
  auto ctx = context_or_skip();                                                \
  if (!ctx) GTEST_SKIP() << "no EGL display: headless rendering unavailable here"

// Camera at the origin looking along +x (camera z = world x, camera x = world -y, camera y = -z).
Pose camera_along_x() {
  Mat3 R;
  R.col(0) = Vec3(0, -1, 0);
  R.col(1) = Vec3(0, 0, -1);
  R.col(2) = Vec3(1, 0, 0);
  return make_pose(Vec3::Zero(), R);
}

TEST(Renderer, BoxFaceDepthIsAnalytic) {
  TG_REQUIRE_GL(ctx);
  Renderer r(*ctx);
  Snapshot s;
  s.meshes.push_back(box_mesh(Vec3(0.4, 2.0, 2.0)));
  s.instances.push_back({0, make_pose(Vec3(1.7, 0.0, 0.0), Mat3::Identity()), {0.8f, 0.2f, 0.2f}, 7});
  Intrinsics K;
  Frame f;
  r.render(s, K, camera_along_x(), f);
  ASSERT_EQ(f.width, 320);
  // The face at x = 1.5 fills the view: depth 1.5 m everywhere it is hit.
  int hit = 0;
  for (std::size_t i = 0; i < f.depth.size(); ++i) {
    if (f.ids[i] != 7) continue;
    ++hit;
    ASSERT_NEAR(f.depth[i], 1.5f, 1e-3f) << "pixel " << i;
  }
  EXPECT_GT(hit, 320 * 240 * 9 / 10);
  EXPECT_GT(f.rgb[(120 * 320 + 160) * 3], 150);  // lit red
}

// The depth along the optical axis of the ray through pixel (u, v = cy) to the sphere of radius
// 0.2 centred at (0.3, 0, 2) in the camera frame: d = ((u - cx)/fx, 0, 1), z = t (d.z = 1).
double sphere_depth_at(int u, const Intrinsics& K) {
  const Vec3 d((u - K.cx) / K.fx, 0, 1), c(0.3, 0, 2.0);
  const double a = d.squaredNorm(), b = -2 * d.dot(c), cc = c.squaredNorm() - 0.04;
  return (-b - std::sqrt(b * b - 4 * a * cc)) / (2 * a);
}

TEST(Renderer, SphereCentreDepthAndProjectedPosition) {
  TG_REQUIRE_GL(ctx);
  Renderer r(*ctx);
  Snapshot s;
  s.meshes.push_back(sphere_mesh(0.2, 96));
  // Sphere centred 2 m ahead and 0.3 m to the camera's right (world -y).
  s.instances.push_back({0, make_pose(Vec3(2.0, -0.3, 0.0), Mat3::Identity()), {0.2f, 0.8f, 0.2f}, 3});
  Intrinsics K;
  Frame f;
  r.render(s, K, camera_along_x(), f);
  // Its nearest point projects at u = cx + fx * 0.3 / 1.8 (approximately); the pixel at the
  // centre's projection sees depth 2 - sqrt(0.2^2 - 0) = 1.8 m along that ray, z = 1.8 * cos.
  const int u = static_cast<int>(std::lround(K.cx + K.fx * 0.3 / 2.0)), v = static_cast<int>(std::lround(K.cy));
  const std::size_t i = static_cast<std::size_t>(v) * 320 + static_cast<std::size_t>(u);
  ASSERT_EQ(f.ids[i], 3);
  EXPECT_NEAR(f.depth[i], sphere_depth_at(u, K), 1.5e-3);
  EXPECT_EQ(f.ids[0], 0);
  EXPECT_EQ(f.depth[0], 0.0f);
}

TEST(Renderer, DeprojectedPlanePointsLieOnThePlane) {
  TG_REQUIRE_GL(ctx);
  Renderer r(*ctx);
  Snapshot s;
  s.meshes.push_back(box_mesh(Vec3(0.01, 4.0, 4.0)));
  // A plane tilted 30 degrees about the world z axis, 2 m ahead.
  s.instances.push_back({0, make_pose(Vec3(2.0, 0, 0), rpy_to_matrix(0, 0, M_PI / 6)), {1, 1, 1}, 1});
  Intrinsics K;
  Frame f;
  const Pose X_WC = camera_along_x();
  r.render(s, K, X_WC, f);
  const Vec3 n_W = rpy_to_matrix(0, 0, M_PI / 6) * Vec3::UnitX();
  const Vec3 p0 = Vec3(2.0, 0, 0) - 0.005 * n_W;  // the face towards the camera
  double worst = 0.0;
  for (int v = 0; v < K.height; v += 7)
    for (int u = 0; u < K.width; u += 7) {
      const float z = f.depth[static_cast<std::size_t>(v) * 320 + static_cast<std::size_t>(u)];
      if (z <= 0) continue;
      const Vec3 p_C((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
      worst = std::max(worst, std::abs(n_W.dot(X_WC * p_C - p0)));
    }
  EXPECT_LT(worst, 1e-3);
}

TEST(Renderer, BadIntrinsicsAreAnError) {
  TG_REQUIRE_GL(ctx);
  Renderer r(*ctx);
  Snapshot s;
  Intrinsics K;
  K.near_m = 0;
  Frame f;
  EXPECT_THROW(r.render(s, K, Pose::Identity(), f), Error);
}

// ---- the CPU depth rasterizer against the GL, on the same snapshot ----

// A cell-like snapshot: a floor that extends behind the camera (clipped at the near plane), a
// table, spheres, cylinders and a stretched capsule (closed, back faces culled), an open mesh
// seen from its back, something beyond the far plane and something behind the camera.
Snapshot mixed_scene() {
  Snapshot s;
  s.meshes.push_back(box_mesh(Vec3(12.0, 12.0, 0.02)));                    // 0 floor
  s.meshes.push_back(box_mesh(Vec3(0.8, 1.2, 0.05)));                      // 1 table top
  s.meshes.push_back(sphere_mesh(0.12, 10, true));                         // 2
  s.meshes.push_back(cylinder_mesh(0.07, 0.4, 16, true));                  // 3
  s.meshes.push_back(stretch_capsule_mesh(0.09));                          // 4
  MeshData open;                                                           // 5 a lone quad
  open.vertices = {{0, -0.3f, -0.3f}, {0, 0.3f, -0.3f}, {0, 0.3f, 0.3f}, {0, -0.3f, 0.3f}};
  open.normals.assign(4, Eigen::Vector3f::UnitX());
  open.indices = {0, 2, 1, 0, 3, 2};  // clockwise seen from the camera: a back face
  s.meshes.push_back(open);
  auto add = [&](int mesh, const Vec3& p, const Mat3& R = Mat3::Identity()) {
    Instance i;
    i.mesh = mesh;
    i.X_WM = make_pose(p, R);
    i.object_id = static_cast<std::int32_t>(s.instances.size() + 1);
    s.instances.push_back(i);
    return s.instances.size() - 1;
  };
  add(0, Vec3(2.0, 0, -0.9));
  add(1, Vec3(2.2, 0.1, -0.1));
  add(2, Vec3(1.6, -0.35, 0.2));
  add(3, Vec3(1.9, 0.4, 0.1), rpy_to_matrix(0.4, 0.3, 0));
  const std::size_t c = add(4, Vec3(2.4, -0.1, 0.3), rpy_to_matrix(0.2, 1.1, 0.3));
  s.instances[c].stretch = 0.5f;
  add(5, Vec3(2.8, 0.5, 0.4));
  add(2, Vec3(14.0, 0, 0));   // beyond the far plane
  add(2, Vec3(-1.0, 0, 0));   // behind the camera
  return s;
}

TEST(DepthRasterizer, AgreesWithTheGlPixelForPixel) {
  TG_REQUIRE_GL(ctx);
  Renderer r(*ctx);
  const Snapshot s = mixed_scene();
  Intrinsics K;
  K.near_m = 0.3;
  K.far_m = 8.0;
  // Looking down at the table from above and behind, so the floor crosses the near plane.
  const Pose X_WC = camera_along_x() * make_pose(Vec3(0, -0.6, 0), rpy_to_matrix(-0.35, 0, 0));
  Frame gl, cpu;
  r.set_depth_backend(DepthBackend::Gl);
  r.render(s, K, X_WC, gl, Images::Depth);
  r.set_depth_backend(DepthBackend::Cpu);
  r.render(s, K, X_WC, cpu, Images::Depth);
  EXPECT_TRUE(cpu.rgb.empty() && cpu.ids.empty());
  ASSERT_EQ(gl.depth.size(), cpu.depth.size());
  int both = 0, only_one = 0;
  double worst = 0;
  for (std::size_t i = 0; i < gl.depth.size(); ++i) {
    const bool g = gl.depth[i] > 0, c = cpu.depth[i] > 0;
    if (g && c) {
      ++both;
      worst = std::max(worst, std::abs(static_cast<double>(gl.depth[i]) - cpu.depth[i]) / gl.depth[i]);
    } else if (g != c) {
      ++only_one;
    }
  }
  EXPECT_GT(both, static_cast<int>(gl.depth.size() / 2));  // the floor fills most of the view
  // Where both see a surface, the same one (a pixel on a silhouette may see the front object in
  // one and the one behind in the other); coverage differs at most on a few edge pixels.
  int differ = 0;
  for (std::size_t i = 0; i < gl.depth.size(); ++i)
    if (gl.depth[i] > 0 && cpu.depth[i] > 0 && std::abs(gl.depth[i] - cpu.depth[i]) > 1e-3f * gl.depth[i]) ++differ;
  EXPECT_LT(differ, static_cast<int>(gl.depth.size() / 500)) << "worst relative difference " << worst;
  EXPECT_LT(only_one, static_cast<int>(gl.depth.size() / 1000));
}

// The rasterizer's baseline and AVX2 builds (core/cpu.h) give the same bits: the mixed scene
// from several poses, fixed parts and moving ones.
TEST(DepthRasterizer, BaselineAndAvx2BuildsGiveTheSameImages) {
  TG_REQUIRE_GL(ctx);
  if (!cpu::set_avx2(true)) GTEST_SKIP() << "this CPU has no AVX2: only the baseline build runs";
  Snapshot s = mixed_scene();
  for (std::size_t i = 0; i < s.instances.size(); i += 2) s.instances[i].fixed = true;
  s.revision = 1;
  Intrinsics K;
  K.near_m = 0.3;
  K.far_m = 8.0;
  for (int view = 0; view < 4; ++view) {
    const Pose X_WC = camera_along_x() * make_pose(Vec3(0.1 * view, -0.6 + 0.2 * view, 0), rpy_to_matrix(-0.35 + 0.1 * view, 0.05 * view, 0));
    Frame images[2];
    for (int build = 0; build < 2; ++build) {
      cpu::set_avx2(build == 1);
      Renderer r(*ctx);
      r.set_depth_backend(DepthBackend::Cpu);
      r.render(s, K, X_WC, images[build], Images::Depth);
      r.render(s, K, X_WC, images[build], Images::Depth);  // the fixed parts' image reused
    }
    cpu::set_avx2(true);
    ASSERT_EQ(images[0].depth.size(), images[1].depth.size());
    for (std::size_t i = 0; i < images[0].depth.size(); ++i)
      ASSERT_EQ(std::memcmp(&images[0].depth[i], &images[1].depth[i], sizeof(float)), 0) << "view " << view << " pixel " << i;
  }
}

// The rasterizer alone, without a GL (so that it runs on any machine), pinned as Box2D pins its
// determinism: random triangles from a few pixels to most of the view, closed parts (culled)
// and open ones, fixed parts and moving ones, some across the near plane or beyond the far one,
// from three views. A change that moves a single bit of an image shows here (the value is the
// scalar code's, before the row loops were vectorized). If a change of the rasterizer is
// intended, say why in its commit and write the new hash here.
inline std::uint64_t raster_pin_hash() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<float> positions;
  std::vector<std::uint32_t> indices;
  std::vector<RasterBatch::Part> parts;
  for (int p = 0; p < 16; ++p) {
    RasterBatch::Part part;
    part.first_index = static_cast<std::uint32_t>(indices.size());
    part.first_vertex = static_cast<std::uint32_t>(positions.size() / 3);
    part.vertex_count = 24;
    part.closed = p % 2 == 1;
    part.fixed = p % 4 == 0;
    // Sizes from a few pixels to wider than the view; centres in front of the camera, some
    // across the near plane (0.3 m) or beyond the far one (5 m).
    const double size = p % 4 == 1 ? 0.03 : p % 4 == 2 ? 0.3 : p % 4 == 3 ? 0.8 : 1.5;
    const double cx = 0.8 * U(rng), cy = 0.6 * U(rng), cz = 2.6 + 2.4 * U(rng);
    for (std::uint32_t v = 0; v < part.vertex_count; ++v)
      for (double c : {cx + size * U(rng), cy + size * U(rng), cz + size * U(rng)}) positions.push_back(static_cast<float>(c));
    for (int t = 0; t < 30; ++t)
      for (int k = 0; k < 3; ++k) indices.push_back(part.first_vertex + static_cast<std::uint32_t>(rng() % part.vertex_count));
    part.index_count = static_cast<std::uint32_t>(indices.size()) - part.first_index;
    parts.push_back(part);
  }
  RasterBatch batch;
  batch.positions = positions.data();
  batch.indices = indices;
  batch.parts = parts;
  batch.fixed_revision = 1;
  Intrinsics K;
  K.width = 61;
  K.height = 47;
  K.fx = 52.0;
  K.fy = 50.0;
  K.cx = 30.2;
  K.cy = 23.7;
  K.near_m = 0.3;
  K.far_m = 5.0;
  const Pose views[3] = {Pose::Identity(), Pose::Identity(),
                         make_pose(Vec3(0.2, -0.1, 0.3), Eigen::AngleAxisd(0.3, Vec3(0.2, 1.0, 0.1).normalized()).toRotationMatrix())};
  DepthRasterizer raster;
  std::vector<float> depth(static_cast<std::size_t>(K.width * K.height));
  Hasher hash;
  for (const Pose& X_WC : views) {
    raster.render(batch, K, X_WC, depth.data());
    hash.add_bytes(depth.data(), depth.size() * sizeof(float));
  }
  return hash.value();
}

TEST(DepthRasterizer, PinnedImagesOnBothBuilds) {
  const bool have_avx2 = cpu::set_avx2(true);
  for (int build = 0; build < (have_avx2 ? 2 : 1); ++build) {
    cpu::set_avx2(build == 1);
    const std::uint64_t h = raster_pin_hash();
    EXPECT_EQ(h, 0xe0eaf02cabc6a5c7ull) << (build ? "AVX2" : "baseline") << " build: the images changed, their hash is now 0x"
                                        << std::hex << h;
  }
  cpu::set_avx2(true);
}

// A 0.4 m thick wall whose near face, at x = 1.5, fills the view of camera_along_x().
Snapshot wall_ahead() {
  Snapshot s;
  s.meshes.push_back(box_mesh(Vec3(0.4, 2.0, 2.0)));
  s.instances.push_back({0, make_pose(Vec3(1.7, 0.0, 0.0), Mat3::Identity()), {1, 1, 1}, 7});
  return s;
}

TEST(DepthRasterizer, AnalyticBoxAndSphere) {
  TG_REQUIRE_GL(ctx);
  Renderer r(*ctx);
  r.set_depth_backend(DepthBackend::Cpu);
  Snapshot s = wall_ahead();
  Intrinsics K;
  Frame f;
  r.render(s, K, camera_along_x(), f, Images::Depth);
  for (float z : f.depth) ASSERT_NEAR(z, 1.5f, 1e-4f);  // the face at x = 1.5 fills the view
  s.meshes[0] = sphere_mesh(0.2, 96);
  s.instances[0].X_WM = make_pose(Vec3(2.0, -0.3, 0.0), Mat3::Identity());
  r.upload_meshes(s);
  r.render(s, K, camera_along_x(), f, Images::Depth);
  const int u = static_cast<int>(std::lround(K.cx + K.fx * 0.3 / 2.0)), v = static_cast<int>(std::lround(K.cy));
  EXPECT_NEAR(f.depth[static_cast<std::size_t>(v) * 320 + static_cast<std::size_t>(u)], sphere_depth_at(u, K), 1.5e-3);
  EXPECT_EQ(f.depth[0], 0.0f);
}

TEST(DepthRasterizer, AFixedInstanceThatMovesIsDrawnWhereItIs) {
  TG_REQUIRE_GL(ctx);
  Renderer r(*ctx);
  r.set_depth_backend(DepthBackend::Cpu);
  Snapshot s = wall_ahead();
  s.instances[0].fixed = true;  // a wrong hint: it moves below
  Intrinsics K;
  Frame f;
  s.revision = 1;
  r.render(s, K, camera_along_x(), f, Images::Depth);
  EXPECT_NEAR(f.depth[120 * 320 + 160], 1.5f, 1e-4f);
  r.render(s, K, camera_along_x(), f, Images::Depth);  // the fixed image, reused
  EXPECT_NEAR(f.depth[120 * 320 + 160], 1.5f, 1e-4f);
  s.instances[0].X_WM = make_pose(Vec3(2.7, 0.0, 0.0), Mat3::Identity());
  s.revision = 2;
  r.render(s, K, camera_along_x(), f, Images::Depth);
  EXPECT_NEAR(f.depth[120 * 320 + 160], 2.5f, 1e-4f);
  // Other meshes in the same snapshot object: the image of the old ones is not reused.
  s.meshes[0] = box_mesh(Vec3(1.4, 2.0, 2.0));
  r.upload_meshes(s);
  r.render(s, K, camera_along_x(), f, Images::Depth);
  EXPECT_NEAR(f.depth[120 * 320 + 160], 2.0f, 1e-4f);
}

TEST(DepthRasterizer, SoftwareGlChoosesTheCpu) {
  EXPECT_EQ(default_depth_backend("llvmpipe (LLVM 15.0.6, 256 bits)"), DepthBackend::Cpu);
  EXPECT_EQ(default_depth_backend("NVIDIA H100 80GB HBM3/PCIe/SSE2"), DepthBackend::Gl);
}

}  // namespace
}  // namespace tg::render
