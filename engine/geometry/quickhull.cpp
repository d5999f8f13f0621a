#include "geometry/quickhull.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace tg::geometry {
namespace {

// The faces by index: their vertices, and in arrays of their own what the scans over faces read
// (plane, liveness, outside set), so that a scan touches a few bytes per face. A face's outside
// set is a list through the points (head, tail and each point's next), kept in the order the
// points joined it: no allocation per face.
class Builder {
 public:
  // The caller's buffers are swapped in for the construction and back out after it, so that
  // the loops index members of the builder's own.
  Builder(std::span<const Vec3> p, double eps, QuickhullScratch& s) : p_(p), eps_(eps), caller_(s) {
    std::swap(b_, caller_);
    b_.next.assign(p.size(), -1);
    const std::size_t guess = std::min<std::size_t>(8 * p.size() + 16, 2048);  // faces made (they grow past it)
    auto fresh = [&](auto& v) {
      v.clear();
      v.reserve(guess);
    };
    fresh(b_.faces);
    fresh(b_.nx);
    fresh(b_.ny);
    fresh(b_.nz);
    fresh(b_.d);
    fresh(b_.alive);
    fresh(b_.head);
    fresh(b_.tail);
    fresh(b_.farthest);
    fresh(b_.far_dist);
  }
  ~Builder() { std::swap(b_, caller_); }
  Builder(const Builder&) = delete;
  Builder& operator=(const Builder&) = delete;

  bool add_face(int a, int b, int c, const Vec3& interior) {
    const Vec3 n = (p_[static_cast<std::size_t>(b)] - p_[static_cast<std::size_t>(a)])
                       .cross(p_[static_cast<std::size_t>(c)] - p_[static_cast<std::size_t>(a)]);
    const double len = n.norm();
    if (!(len > eps_ * eps_)) return false;
    const Vec3 u = n / len;
    const double d = u.dot(p_[static_cast<std::size_t>(a)]);
    if (u.dot(interior) - d > -eps_) return false;  // interior must be strictly inside
    b_.faces.push_back({a, b, c});
    b_.nx.push_back(u.x());
    b_.ny.push_back(u.y());
    b_.nz.push_back(u.z());
    b_.d.push_back(d);
    b_.alive.push_back(1);
    b_.head.push_back(-1);
    b_.tail.push_back(-1);
    b_.farthest.push_back(-1);
    b_.far_dist.push_back(0.0);
    return true;
  }

  // n.q - d in scalars, summed as Eigen's dot (x, then y, then z): the same bits without its
  // packet shuffles, in the loops that test every point against faces.
  double height(std::size_t k, const Vec3& q) const { return b_.nx[k] * q.x() + b_.ny[k] * q.y() + b_.nz[k] * q.z() - b_.d[k]; }

  // Puts point i in the outside set of the first face (from `first`) it is above.
  [[gnu::always_inline]] inline void assign(int i, std::size_t first) {
    const Vec3& q = p_[static_cast<std::size_t>(i)];
    for (std::size_t k = first; k < b_.faces.size(); ++k) {
      if (!b_.alive[k]) continue;
      const double h = height(k, q);
      if (h > eps_) {
        b_.next[static_cast<std::size_t>(i)] = -1;
        if (b_.tail[k] < 0) b_.head[k] = i;
        else b_.next[static_cast<std::size_t>(b_.tail[k])] = i;
        b_.tail[k] = i;
        if (h > b_.far_dist[k]) {
          b_.far_dist[k] = h;
          b_.farthest[k] = i;
        }
        return;
      }
    }
  }

  bool build(int i0, int i1, int i2, int i3, std::vector<int>& vertices, std::vector<std::array<int, 3>>& tris) {
    const Vec3 interior = 0.25 * (p_[static_cast<std::size_t>(i0)] + p_[static_cast<std::size_t>(i1)] +
                                  p_[static_cast<std::size_t>(i2)] + p_[static_cast<std::size_t>(i3)]);
    // Orient the tetrahedron so that (i0, i1, i2) faces away from i3.
    const Vec3 n = (p_[static_cast<std::size_t>(i1)] - p_[static_cast<std::size_t>(i0)])
                       .cross(p_[static_cast<std::size_t>(i2)] - p_[static_cast<std::size_t>(i0)]);
    if (n.dot(p_[static_cast<std::size_t>(i3)] - p_[static_cast<std::size_t>(i0)]) > 0.0) std::swap(i1, i2);
    if (!add_face(i0, i1, i2, interior) || !add_face(i0, i3, i1, interior) || !add_face(i1, i3, i2, interior) ||
        !add_face(i2, i3, i0, interior))
      return false;
    for (int i = 0; i < static_cast<int>(p_.size()); ++i)
      if (i != i0 && i != i1 && i != i2 && i != i3) assign(i, 0);

    std::vector<std::size_t>& visible = b_.visible;
    std::vector<std::array<int, 2>>& horizon = b_.horizon;
    std::vector<std::uint64_t>& edges = b_.edges;
    std::vector<int>& orphans = b_.orphans;
    // The live faces in index order, and the first face that may still have an outside set:
    // points only ever join the outside sets of faces made after it, so faces before it stay
    // dead or empty. Both give the scans over every face the same faces in the same order,
    // without walking the dead ones (which outnumber the live ones many times over).
    std::vector<std::size_t>& live = b_.live;
    live.clear();
    for (std::size_t k = 0; k < b_.faces.size(); ++k) live.push_back(k);
    std::size_t open = 0;
    const std::size_t max_steps = 4 * p_.size() + 16;
    for (std::size_t step = 0;; ++step) {
      if (step > max_steps) return false;
      while (open < b_.faces.size() && (!b_.alive[open] || b_.head[open] < 0)) ++open;
      const std::size_t fi = open;
      if (fi == b_.faces.size()) break;
      const int apex = b_.farthest[fi];
      const Vec3& q = p_[static_cast<std::size_t>(apex)];
      visible.clear();
      // The visible faces die in this step: the others move up in the live list as they are
      // passed (a step that fails returns at once, so the list is never needed whole again).
      std::size_t kept = 0;
      for (std::size_t j = 0; j < live.size(); ++j) {
        if (height(live[j], q) > eps_) {
          visible.push_back(live[j]);
          continue;
        }
        live[kept++] = live[j];
      }
      live.resize(kept);
      // Horizon: directed edges of visible faces whose reverse is not on another visible face.
      // The visible faces' edges sorted, each edge's reverse looked up among them.
      horizon.clear();
      const auto pack = [](int a, int b) { return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b); };
      edges.clear();
      for (std::size_t k : visible)
        for (int e = 0; e < 3; ++e) edges.push_back(pack(b_.faces[k][e], b_.faces[k][(e + 1) % 3]));
      std::sort(edges.begin(), edges.end());
      for (std::size_t k : visible)
        for (int e = 0; e < 3; ++e) {
          const int a = b_.faces[k][e], b = b_.faces[k][(e + 1) % 3];
          if (!std::binary_search(edges.begin(), edges.end(), pack(b, a))) horizon.push_back({a, b});
        }
      if (horizon.size() < 3) return false;
      orphans.clear();
      for (std::size_t k : visible) {
        b_.alive[k] = 0;
        for (int i = b_.head[k]; i >= 0; i = b_.next[static_cast<std::size_t>(i)])
          if (i != apex) orphans.push_back(i);
        b_.head[k] = b_.tail[k] = -1;
      }
      const std::size_t first_new = b_.faces.size();
      for (const auto& e : horizon)
        if (!add_face(e[0], e[1], apex, interior)) return false;
      for (std::size_t k = first_new; k < b_.faces.size(); ++k) live.push_back(k);
      for (int i : orphans) assign(i, first_new);
    }
    std::vector<char>& used = b_.used;
    used.assign(p_.size(), 0);
    for (std::size_t k = 0; k < b_.faces.size(); ++k) {
      if (!b_.alive[k]) continue;
      tris.push_back(b_.faces[k]);
      for (int v : b_.faces[k]) used[static_cast<std::size_t>(v)] = 1;
    }
    for (std::size_t i = 0; i < used.size(); ++i)
      if (used[i]) vertices.push_back(static_cast<int>(i));
    // Euler check for a closed triangulated sphere: F = 2V - 4.
    return tris.size() == 2 * vertices.size() - 4;
  }

 private:
  std::span<const Vec3> p_;
  double eps_;
  QuickhullScratch& caller_;
  QuickhullScratch b_;  // the caller's buffers while the builder runs
};

}  // namespace

bool quickhull(std::span<const Vec3> p, std::vector<int>& vertices, std::vector<std::array<int, 3>>& triangles) {
  QuickhullScratch scratch;
  return quickhull(p, vertices, triangles, scratch);
}

bool quickhull(std::span<const Vec3> p, std::vector<int>& vertices, std::vector<std::array<int, 3>>& triangles,
               QuickhullScratch& scratch) {
  vertices.clear();
  triangles.clear();
  if (p.size() < 4) return false;
  // Extreme points along the axes give the first edge; then the farthest from it and from
  // the plane through the three.
  int ext[6] = {0, 0, 0, 0, 0, 0};
  double lo[3] = {p[0].x(), p[0].y(), p[0].z()}, hi[3] = {lo[0], lo[1], lo[2]};
  double scale = 0.0;
  for (int i = 0; i < static_cast<int>(p.size()); ++i) {
    const Vec3& q = p[static_cast<std::size_t>(i)];
    for (int d = 0; d < 3; ++d) {
      if (q[d] < lo[d]) {
        lo[d] = q[d];
        ext[2 * d] = i;
      }
      if (q[d] > hi[d]) {
        hi[d] = q[d];
        ext[2 * d + 1] = i;
      }
    }
    scale = std::max(scale, q.cwiseAbs().maxCoeff());
  }
  const double eps = 1e-11 * (1.0 + scale);
  int i0 = ext[0], i1 = ext[1];
  double best = -1.0;
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b) {
      const double d = (p[static_cast<std::size_t>(ext[a])] - p[static_cast<std::size_t>(ext[b])]).squaredNorm();
      if (d > best) {
        best = d;
        i0 = ext[a];
        i1 = ext[b];
      }
    }
  const Vec3 a = p[static_cast<std::size_t>(i0)], u = (p[static_cast<std::size_t>(i1)] - a).normalized();
  int i2 = -1;
  best = 0.0;
  for (int i = 0; i < static_cast<int>(p.size()); ++i) {
    const Vec3 w = p[static_cast<std::size_t>(i)] - a;
    const double d = (w - u * u.dot(w)).squaredNorm();
    if (d > best) {
      best = d;
      i2 = i;
    }
  }
  if (i2 < 0) return false;
  const Vec3 n = u.cross(p[static_cast<std::size_t>(i2)] - a).normalized();
  int i3 = -1;
  best = 0.0;
  for (int i = 0; i < static_cast<int>(p.size()); ++i) {
    const double d = std::abs(n.dot(p[static_cast<std::size_t>(i)] - a));
    if (d > best) {
      best = d;
      i3 = i;
    }
  }
  if (i3 < 0 || best <= 1e3 * eps) return false;
  Builder b(p, eps, scratch);
  if (!b.build(i0, i1, i2, i3, vertices, triangles)) {
    vertices.clear();
    triangles.clear();
    return false;
  }
  return true;
}

}  // namespace tg::geometry
