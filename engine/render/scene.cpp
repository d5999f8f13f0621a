#include "render/scene.h"

#include <cmath>

#include "core/error.h"

namespace tg::render {
namespace {

void add_quad(MeshData& m, const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
              const Eigen::Vector3f& d, const Eigen::Vector3f& n) {
  const auto base = static_cast<std::uint32_t>(m.vertices.size());
  for (const auto& v : {a, b, c, d}) {
    m.vertices.push_back(v);
    m.normals.push_back(n);
  }
  m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

}  // namespace

void validate(const Intrinsics& K) {
  if (K.width < 1 || K.height < 1 || K.width > 8192 || K.height > 8192)
    throw Error("camera: width and height must be 1..8192, got " + std::to_string(K.width) + " x " + std::to_string(K.height));
  if (!(K.fx > 0 && K.fy > 0 && K.near_m > 0 && K.far_m > K.near_m))
    throw Error("camera: needs fx, fy > 0 and 0 < near < far");
}

MeshData box_mesh(const Vec3& size) {
  MeshData m;
  const Eigen::Vector3f h = (0.5 * size).cast<float>();
  for (int axis = 0; axis < 3; ++axis)
    for (float s : {-1.0f, 1.0f}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = s;
      auto corner = [&](float a, float b) {
        Eigen::Vector3f p;
        p[axis] = s * h[axis];
        p[u] = a * h[u];
        p[v] = b * h[v];
        return p;
      };
      // Counter-clockwise seen from outside.
      if (s > 0) add_quad(m, corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1), n);
      else add_quad(m, corner(-1, -1), corner(-1, 1), corner(1, 1), corner(1, -1), n);
    }
  m.closed = true;
  return m;
}

MeshData sphere_mesh(double radius, int segments, bool enclose) {
  MeshData m;
  const int rings = segments / 2;
  if (enclose) radius /= std::cos(M_PI / segments) * std::cos(M_PI / (2 * rings));
  for (int i = 0; i <= rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j <= segments; ++j) {
      const double ph = 2 * M_PI * j / segments;
      const Eigen::Vector3f n(static_cast<float>(std::sin(th) * std::cos(ph)), static_cast<float>(std::sin(th) * std::sin(ph)),
                              static_cast<float>(std::cos(th)));
      m.vertices.push_back(static_cast<float>(radius) * n);
      m.normals.push_back(n);
    }
  }
  const auto row = static_cast<std::uint32_t>(segments + 1);
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const auto a = static_cast<std::uint32_t>(i) * row + static_cast<std::uint32_t>(j);
      m.indices.insert(m.indices.end(), {a, a + row, a + 1, a + 1, a + row, a + row + 1});
    }
  m.closed = true;
  return m;
}

MeshData cylinder_mesh(double radius, double length, int segments, bool enclose) {
  MeshData m;
  if (enclose) radius /= std::cos(M_PI / segments);
  const float r = static_cast<float>(radius), h = static_cast<float>(0.5 * length);
  for (int j = 0; j <= segments; ++j) {
    const double ph = 2 * M_PI * j / segments;
    const Eigen::Vector3f n(static_cast<float>(std::cos(ph)), static_cast<float>(std::sin(ph)), 0.0f);
    m.vertices.push_back(Eigen::Vector3f(r * n.x(), r * n.y(), -h));
    m.normals.push_back(n);
    m.vertices.push_back(Eigen::Vector3f(r * n.x(), r * n.y(), h));
    m.normals.push_back(n);
  }
  for (int j = 0; j < segments; ++j) {
    const auto a = static_cast<std::uint32_t>(2 * j);
    m.indices.insert(m.indices.end(), {a, a + 2, a + 1, a + 1, a + 2, a + 3});
  }
  for (float s : {-1.0f, 1.0f}) {
    const auto centre = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.push_back(Eigen::Vector3f(0, 0, s * h));
    m.normals.push_back(Eigen::Vector3f(0, 0, s));
    for (int j = 0; j <= segments; ++j) {
      const double ph = 2 * M_PI * j / segments;
      m.vertices.push_back(Eigen::Vector3f(r * static_cast<float>(std::cos(ph)), r * static_cast<float>(std::sin(ph)), s * h));
      m.normals.push_back(Eigen::Vector3f(0, 0, s));
    }
    for (int j = 0; j < segments; ++j) {
      const auto a = centre + 1 + static_cast<std::uint32_t>(j);
      if (s > 0) m.indices.insert(m.indices.end(), {centre, a, a + 1});
      else m.indices.insert(m.indices.end(), {centre, a + 1, a});
    }
  }
  m.closed = true;
  return m;
}

MeshData stretch_capsule_mesh(double radius, int segments, int rings) {
  if (segments < 3 || rings < 2 || rings % 2) throw Error("stretch_capsule_mesh: needs segments >= 3 and an even rings >= 2");
  MeshData m;
  const double r = radius / (std::cos(M_PI / segments) * std::cos(M_PI / (2 * rings)));
  const auto row = static_cast<std::uint32_t>(segments + 1);
  // Rows 0..rings/2 are the upper half (the equator last), then the equator again and the
  // lower half: rings + 2 rows of segments + 1 vertices.
  for (int i = 0; i <= rings + 1; ++i) {
    const int ring = i <= rings / 2 ? i : i - 1;
    const double th = M_PI * ring / rings;
    for (int j = 0; j <= segments; ++j) {
      const double ph = 2 * M_PI * j / segments;
      const Eigen::Vector3f n(static_cast<float>(std::sin(th) * std::cos(ph)), static_cast<float>(std::sin(th) * std::sin(ph)),
                              static_cast<float>(std::cos(th)));
      m.vertices.push_back(static_cast<float>(r) * n);
      m.normals.push_back(n);
      m.stretch_side.push_back(i <= rings / 2 ? 1.0f : -1.0f);
    }
  }
  for (int i = 0; i <= rings; ++i)  // row rings/2 to rings/2 + 1 is the wall
    for (int j = 0; j < segments; ++j) {
      const auto a = static_cast<std::uint32_t>(i) * row + static_cast<std::uint32_t>(j);
      m.indices.insert(m.indices.end(), {a, a + row, a + 1, a + 1, a + row, a + row + 1});
    }
  m.closed = true;
  return m;
}

MeshData capsule_mesh(double radius, double length, int segments) {
  // A sphere split at its equator, the halves moved apart by the length.
  MeshData m = sphere_mesh(radius, segments);
  const float h = static_cast<float>(0.5 * length);
  for (auto& v : m.vertices) v.z() += v.z() >= 0.0f ? h : -h;
  // Side wall joining the equators.
  MeshData side = cylinder_mesh(radius, length, segments);
  const auto base = static_cast<std::uint32_t>(m.vertices.size());
  const std::size_t wall_vertices = 2 * static_cast<std::size_t>(segments + 1);
  for (std::size_t i = 0; i < wall_vertices; ++i) {
    m.vertices.push_back(side.vertices[i]);
    m.normals.push_back(side.normals[i]);
  }
  for (std::size_t k = 0; k < 6 * static_cast<std::size_t>(segments); ++k) m.indices.push_back(base + side.indices[k]);
  return m;
}

}  // namespace tg::render
