#pragma once
// What the renderer draws: a snapshot of meshes at poses with colours and object ids, seen by a
// pinhole camera. Nothing here knows about the physics engine.
#include <array>
#include <cstdint>
#include <vector>

#include "core/types.h"

namespace tg::render {

struct MeshData {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> normals;  // per vertex
  std::vector<std::uint32_t> indices;    // triangles
  // A closed surface with every triangle counter-clockwise seen from outside: the renderer may
  // skip its back faces (half the triangles, which is what a frame costs on llvmpipe). Meshes
  // from files are not assumed to be either.
  bool closed = false;
  // Per vertex -1 or +1 for a mesh that an instance's `stretch` lengthens along z (a capsule's
  // two halves); empty for the others.
  std::vector<float> stretch_side;
};

// Unit-size primitives in their own frame: a box of the given full size, a cylinder and a capsule
// along z centred at the origin, a sphere. `enclose` pushes the vertices out so that the
// tessellated surface contains the true one (faces tangent instead of chords): coarse meshes
// then render conservatively large instead of small.
MeshData box_mesh(const Vec3& size);
MeshData cylinder_mesh(double radius, double length, int segments = 32, bool enclose = false);
MeshData sphere_mesh(double radius, int segments = 24, bool enclose = false);
MeshData capsule_mesh(double radius, double length, int segments = 24);
// A capsule of length 0 (a sphere split at its equator, `segments` around and `rings` bands from
// pole to pole, rings even) whose halves an instance's `stretch` moves apart along z, joined by
// a wall: one mesh for a capsule of any length. Enclosing (see above).
MeshData stretch_capsule_mesh(double radius, int segments = 10, int rings = 6);

struct Instance {
  int mesh = -1;  // index into Snapshot::meshes
  Pose X_WM = Pose::Identity();
  Eigen::Vector3f color{0.7f, 0.7f, 0.7f};
  std::int32_t object_id = 0;  // written to the id image (0 = background)
  // Scale of the mesh along its own axes before X_WM (a unit-length cylinder becomes any
  // capsule's core; keep it uniform for meshes with slanted normals).
  Eigen::Vector3f scale{1.0f, 1.0f, 1.0f};
  // For a mesh with stretch_side: the length added between its halves (m, along its own z).
  float stretch = 0.0f;
  // A hint that this instance does not move (the floor, static props): the CPU depth path
  // rasterizes such instances once per camera view and reuses the image. The renderer checks
  // the poses, so a wrong hint costs time, never a wrong image.
  bool fixed = false;
};

struct Snapshot {
  std::vector<MeshData> meshes;
  std::vector<Instance> instances;
  // Changes whenever an instance pose changes; the renderer re-uploads poses only then.
  // 0 = unknown: uploaded on every render.
  std::uint64_t revision = 0;
};

// Pinhole intrinsics (OpenCV convention: x right, y down, z along the optical axis).
struct Intrinsics {
  int width = 320, height = 240;
  double fx = 290.0, fy = 290.0, cx = 159.5, cy = 119.5;
  double near_m = 0.1, far_m = 10.0;
};
// tg::Error unless 1 <= width, height <= 8192, fx, fy > 0 and 0 < near < far.
void validate(const Intrinsics& K);

// Which images a render produces. Perception needs only depth; colour and ids cost a second
// and a third output per pixel and their readback.
enum class Images { Depth, All };

// Images of one view: row-major, row 0 at the top. Depth is metric (m) along the optical axis,
// 0 where nothing was hit. rgb and ids are empty when only depth was rendered.
struct Frame {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  std::vector<float> depth;
  std::vector<std::int32_t> ids;
};

}  // namespace tg::render
