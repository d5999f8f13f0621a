#include "geometry/distance.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "core/error.h"
#include "geometry/hull.h"
#include "geometry/volume.h"

namespace tg::geometry {
namespace {

struct Vertex {
  Vec3 w = Vec3::Zero();  // a - b
  int ia = 0, ib = 0;
};

// Support of the Minkowski difference a - b in direction d: argmax a.d, argmin b.d.
Vertex support(const DistanceInput& in, const Vec3& d) {
  int ia = 0, ib = 0;
  double best_a = in.a[0].dot(d), best_b = in.b[0].dot(d);
  for (std::size_t i = 1; i < in.a.size(); ++i) {
    const double v = in.a[i].dot(d);
    if (v > best_a) {
      best_a = v;
      ia = static_cast<int>(i);
    }
  }
  for (std::size_t i = 1; i < in.b.size(); ++i) {
    const double v = in.b[i].dot(d);
    if (v < best_b) {
      best_b = v;
      ib = static_cast<int>(i);
    }
  }
  return {in.a[static_cast<std::size_t>(ia)] - in.b[static_cast<std::size_t>(ib)], ia, ib};
}

// A simplex with barycentric weights of its closest point to the origin.
struct Simplex {
  Vertex v[4];
  double lambda[4] = {0.0, 0.0, 0.0, 0.0};
  int n = 0;

  Vec3 closest() const {
    Vec3 p = Vec3::Zero();
    for (int i = 0; i < n; ++i) p += lambda[i] * v[i].w;
    return p;
  }
  void keep(std::initializer_list<std::pair<int, double>> kept) {
    Vertex nv[4];
    double nl[4] = {0.0, 0.0, 0.0, 0.0};
    int k = 0;
    for (const auto& [i, l] : kept) {
      nv[k] = v[i];
      nl[k] = l;
      ++k;
    }
    for (int i = 0; i < k; ++i) {
      v[i] = nv[i];
      lambda[i] = nl[i];
    }
    n = k;
  }
};

// Closest point of segment (0, 1) to the origin; reduces the simplex.
void solve2(Simplex& s) {
  const Vec3& a = s.v[0].w;
  const Vec3 ab = s.v[1].w - a;
  const double den = ab.squaredNorm();
  const double t = den > 0.0 ? -a.dot(ab) / den : 0.0;
  if (t <= 0.0) s.keep({{0, 1.0}});
  else if (t >= 1.0) s.keep({{1, 1.0}});
  else s.keep({{0, 1.0 - t}, {1, t}});
}

// Closest point of triangle (0, 1, 2) to the origin (Ericson, Real-Time Collision Detection 5.1.5).
void solve3(Simplex& s) {
  const Vec3 a = s.v[0].w, b = s.v[1].w, c = s.v[2].w;
  const Vec3 ab = b - a, ac = c - a, ap = -a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return s.keep({{0, 1.0}});
  const Vec3 bp = -b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return s.keep({{1, 1.0}});
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double t = d1 / (d1 - d3);
    return s.keep({{0, 1.0 - t}, {1, t}});
  }
  const Vec3 cp = -c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return s.keep({{2, 1.0}});
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double t = d2 / (d2 - d6);
    return s.keep({{0, 1.0 - t}, {2, t}});
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return s.keep({{1, 1.0 - t}, {2, t}});
  }
  const double sum = va + vb + vc;
  if (!(sum > 0.0)) {
    // Collinear triangle: fall back to its longest edge.
    double lab = ab.squaredNorm(), lac = ac.squaredNorm(), lbc = (c - b).squaredNorm();
    if (lab >= lac && lab >= lbc) s.keep({{0, 0.5}, {1, 0.5}});
    else if (lac >= lbc) s.keep({{0, 0.5}, {2, 0.5}});
    else s.keep({{1, 0.5}, {2, 0.5}});
    return solve2(s);
  }
  const double denom = 1.0 / sum;
  s.keep({{0, va * denom}, {1, vb * denom}, {2, vc * denom}});
}

// Tetrahedron (0..3): the origin inside keeps all four; otherwise the nearest face's answer.
// Returns true when the origin is inside.
bool solve4(Simplex& s) {
  static constexpr int faces[4][4] = {{0, 1, 2, 3}, {0, 3, 1, 2}, {0, 2, 3, 1}, {1, 3, 2, 0}};
  const Vec3 centroid = 0.25 * (s.v[0].w + s.v[1].w + s.v[2].w + s.v[3].w);
  // A flat tetrahedron cannot contain the origin: take the best of its faces.
  const Vec3 e1 = s.v[1].w - s.v[0].w, e2 = s.v[2].w - s.v[0].w, e3 = s.v[3].w - s.v[0].w;
  const double vol = std::abs(e1.dot(e2.cross(e3)));
  const double len = std::max({e1.norm(), e2.norm(), e3.norm()});
  const bool flat = !(vol > 1e-12 * len * len * len);
  bool inside = !flat;
  double best = std::numeric_limits<double>::infinity();
  Simplex best_s;
  for (const auto& f : faces) {
    const Vec3& a = s.v[f[0]].w;
    Vec3 n = (s.v[f[1]].w - a).cross(s.v[f[2]].w - a);
    if (n.dot(centroid - a) > 0.0) n = -n;  // outward
    if (!flat && n.dot(-a) <= 0.0) continue;  // origin behind this face
    inside = false;
    Simplex t;
    t.n = 3;
    t.v[0] = s.v[f[0]];
    t.v[1] = s.v[f[1]];
    t.v[2] = s.v[f[2]];
    solve3(t);
    const double d = t.closest().squaredNorm();
    if (d < best) {
      best = d;
      best_s = t;
    }
  }
  if (inside) return true;
  s = best_s;
  return false;
}

void witnesses(const Simplex& s, const DistanceInput& in, Vec3& pa, Vec3& pb) {
  pa.setZero();
  pb.setZero();
  for (int i = 0; i < s.n; ++i) {
    pa += s.lambda[i] * in.a[static_cast<std::size_t>(s.v[i].ia)];
    pb += s.lambda[i] * in.b[static_cast<std::size_t>(s.v[i].ib)];
  }
}

Vec3 centroid_of(std::span<const Vec3> pts) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : pts) c += p;
  return c / static_cast<double>(pts.size());
}

Vec3 any_perpendicular(const Vec3& d) {
  const Vec3 other = std::abs(d.x()) < 0.6 ? Vec3::UnitX() : Vec3::UnitY();
  return d.cross(other).normalized();
}

// ---- EPA: penetration depth of the overlapping point hulls ----

struct Face {
  int i[3];
  Vec3 n;  // outward unit normal
  double d;  // distance of the plane from the origin
  bool alive;
};

struct Polytope {
  Vertex v[128];
  int nv = 0;
  Face f[256];
  int nf = 0;

  bool add_face(int a, int b, int c) {
    if (nf >= 256) return false;
    Face& face = f[nf];
    face.i[0] = a;
    face.i[1] = b;
    face.i[2] = c;
    const Vec3 n = (v[b].w - v[a].w).cross(v[c].w - v[a].w);
    const double len = n.norm();
    if (!(len > 1e-300)) return false;
    face.n = n / len;
    face.d = face.n.dot(v[a].w);
    face.alive = true;
    ++nf;
    return true;
  }
};

struct Penetration {
  bool ok = false;
  bool flat = false;
  double depth = 0.0;
  Vec3 normal = Vec3::UnitX();
  Vec3 pa = Vec3::Zero(), pb = Vec3::Zero();  // points on the two hulls
  int iterations = 0;
};

// Extends the GJK simplex to a tetrahedron around the origin. Returns false, with `flat`
// set and a plane normal, when the Minkowski difference has no volume.
bool initial_tetrahedron(const DistanceInput& in, Simplex& s, Penetration& out) {
  const double scale = 1e-9 * (1.0 + std::max(in.a[0].norm(), in.b[0].norm()));
  auto try_dir = [&](const Vec3& d) -> bool {
    for (const Vec3& dir : {d, Vec3(-d)}) {
      const Vertex w = support(in, dir);
      bool dup = false;
      for (int k = 0; k < s.n; ++k) dup = dup || (s.v[k].w - w.w).norm() <= scale;
      if (dup) continue;
      // Must leave the affine hull of the current simplex.
      if (s.n == 1 && (w.w - s.v[0].w).norm() <= scale) continue;
      if (s.n == 2 && (w.w - s.v[0].w).cross(s.v[1].w - s.v[0].w).norm() <= scale * (s.v[1].w - s.v[0].w).norm())
        continue;
      if (s.n == 3) {
        const Vec3 n = (s.v[1].w - s.v[0].w).cross(s.v[2].w - s.v[0].w);
        if (std::abs(n.normalized().dot(w.w - s.v[0].w)) <= scale) continue;
      }
      s.v[s.n] = w;
      s.lambda[s.n] = 0.0;
      ++s.n;
      return true;
    }
    return false;
  };
  if (s.n == 0) {
    s.v[0] = support(in, Vec3::UnitX());
    s.n = 1;
  }
  if (s.n == 1) {
    bool grown = false;
    for (const Vec3& d : {Vec3(Vec3::UnitX()), Vec3(Vec3::UnitY()), Vec3(Vec3::UnitZ())})
      if (try_dir(d)) {
        grown = true;
        break;
      }
    if (!grown) {  // a single point: the two hulls are the same point
      out.flat = true;
      out.normal = Vec3::UnitX();
      return false;
    }
  }
  if (s.n == 2) {
    const Vec3 e = (s.v[1].w - s.v[0].w).normalized();
    const Vec3 p1 = any_perpendicular(e), p2 = e.cross(p1);
    bool grown = false;
    for (const Vec3& d : {p1, p2, Vec3((p1 + p2).normalized()), Vec3((p1 - p2).normalized())})
      if (try_dir(d)) {
        grown = true;
        break;
      }
    if (!grown) {  // collinear Minkowski difference
      out.flat = true;
      out.normal = p1;
      return false;
    }
  }
  if (s.n == 3) {
    const Vec3 n = (s.v[1].w - s.v[0].w).cross(s.v[2].w - s.v[0].w).normalized();
    if (!try_dir(n)) {  // planar Minkowski difference
      out.flat = true;
      out.normal = n;
      return false;
    }
  }
  return true;
}

// The result from the face nearest the origin (vertices w[j] = a[ia[j]] - b[ib[j]], outward
// unit normal n at distance d): the witness points from the barycentric coordinates of the
// origin's projection n d on the face.
void face_result(const DistanceInput& in, const Vec3 (&w)[3], const int (&ia)[3], const int (&ib)[3], const Vec3& n,
                 double d, Penetration& out) {
  const Vec3 v0 = w[1] - w[0], v1 = w[2] - w[0], v2 = n * d - w[0];
  const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1), d20 = v2.dot(v0), d21 = v2.dot(v1);
  const double den = d00 * d11 - d01 * d01;
  const double l1 = den != 0.0 ? (d11 * d20 - d01 * d21) / den : 1.0 / 3.0;
  const double l2 = den != 0.0 ? (d00 * d21 - d01 * d20) / den : 1.0 / 3.0;
  const double l[3] = {1.0 - l1 - l2, l1, l2};
  out.pa = Vec3::Zero();
  out.pb = Vec3::Zero();
  for (int j = 0; j < 3; ++j) {
    out.pa += l[j] * in.a[static_cast<std::size_t>(ia[j])];
    out.pb += l[j] * in.b[static_cast<std::size_t>(ib[j])];
  }
  out.depth = std::max(0.0, d);
  out.normal = n;
  out.ok = true;
}

// The penetration depth from the convex hull of the Minkowski difference a - b (all pairs of
// points): the origin is inside it, and the depth is the distance to the nearest face plane.
// Exact, but O(|a| |b|) points and allocating: only for the inputs EPA cannot finish (above
// 65 536 pairs it keeps EPA's answer). False when the difference is flat (no solid hull).
bool exact_penetration(const DistanceInput& in, Penetration& out) {
  const std::size_t na = in.a.size(), nb = in.b.size();
  if (na * nb > 65536) return false;
  std::vector<Vec3> m;
  m.reserve(na * nb);
  for (const Vec3& pa : in.a)
    for (const Vec3& pb : in.b) m.push_back(pa - pb);
  Hull h;
  try {
    h = convex_hull(m);
  } catch (const Error&) {
    return false;
  }
  if (h.kind != HullKind::Solid) return false;
  int best = -1;
  double best_d = 0.0;
  Vec3 best_n = Vec3::UnitX();
  for (std::size_t k = 0; k < h.triangles.size(); ++k) {
    const auto& t = h.triangles[k];
    const Vec3 n = (m[static_cast<std::size_t>(t[1])] - m[static_cast<std::size_t>(t[0])])
                       .cross(m[static_cast<std::size_t>(t[2])] - m[static_cast<std::size_t>(t[0])]);
    const double len = n.norm();
    if (!(len > 1e-300)) continue;
    const Vec3 u = n / len;
    const double d = u.dot(m[static_cast<std::size_t>(t[0])]);
    if (best < 0 || d < best_d) {
      best = static_cast<int>(k);
      best_d = d;
      best_n = u;
    }
  }
  if (best < 0) return false;
  const auto& t = h.triangles[static_cast<std::size_t>(best)];
  Vec3 w[3];
  int ia[3], ib[3];
  for (int j = 0; j < 3; ++j) {
    const std::size_t k = static_cast<std::size_t>(t[static_cast<std::size_t>(j)]);
    w[j] = m[k];
    ia[j] = static_cast<int>(k / nb);
    ib[j] = static_cast<int>(k % nb);
  }
  face_result(in, w, ia, ib, best_n, best_d, out);
  return true;
}

Penetration epa(const DistanceInput& in, Simplex s) {
  Penetration out;
  if (!initial_tetrahedron(in, s, out)) return out;
  Polytope P;
  for (int k = 0; k < 4; ++k) P.v[k] = s.v[k];
  P.nv = 4;
  // Orient the four faces outward.
  const Vec3 c = 0.25 * (P.v[0].w + P.v[1].w + P.v[2].w + P.v[3].w);
  const int tri[4][3] = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
  for (const auto& t : tri) {
    int a = t[0], b = t[1], cc = t[2];
    const Vec3 n = (P.v[b].w - P.v[a].w).cross(P.v[cc].w - P.v[a].w);
    if (n.dot(c - P.v[a].w) > 0.0) std::swap(b, cc);
    if (!P.add_face(a, b, cc)) {
      out.flat = true;
      out.normal = n.normalized();
      return out;
    }
  }
  const double tol = 1e-10 * (1.0 + std::max(in.a[0].norm(), in.b[0].norm()));
  int best = -1;
  bool converged = false;
  for (int it = 0; it < 64; ++it) {
    out.iterations = it + 1;
    best = -1;
    for (int k = 0; k < P.nf; ++k)
      if (P.f[k].alive && (best < 0 || P.f[k].d < P.f[best].d)) best = k;
    if (best < 0) break;
    const Face& fb = P.f[best];
    const Vertex w = support(in, fb.n);
    const double gain = fb.n.dot(w.w) - fb.d;
    bool dup = false;
    for (int k = 0; k < P.nv; ++k) dup = dup || (P.v[k].ia == w.ia && P.v[k].ib == w.ib);
    if (gain <= tol) {
      converged = true;
      break;
    }
    if (dup || P.nv >= 128) break;
    // Remove the faces the new point sees; keep their boundary (the horizon).
    int edges[256][2];
    int ne = 0;
    for (int k = 0; k < P.nf; ++k) {
      Face& f = P.f[k];
      if (!f.alive || f.n.dot(w.w - P.v[f.i[0]].w) <= 0.0) continue;
      f.alive = false;
      for (int e = 0; e < 3; ++e) {
        const int a = f.i[e], b = f.i[(e + 1) % 3];
        bool found = false;
        for (int m = 0; m < ne; ++m)
          if (edges[m][0] == b && edges[m][1] == a) {  // shared with another visible face
            edges[m][0] = edges[ne - 1][0];
            edges[m][1] = edges[ne - 1][1];
            --ne;
            found = true;
            break;
          }
        if (!found && ne < 256) {
          edges[ne][0] = a;
          edges[ne][1] = b;
          ++ne;
        }
      }
    }
    P.v[P.nv] = w;
    const int nw = P.nv++;
    bool ok = true;
    for (int m = 0; m < ne && ok; ++m) ok = P.add_face(edges[m][0], edges[m][1], nw);
    if (!ok) break;
  }
  if (best < 0) return out;
  // Stopped before the nearest face was final (a degenerate new face on coplanar or coincident
  // support points, a support point already in the polytope, a capacity): the face found is
  // only a lower bound of the depth, so the depth is computed exactly instead.
  if (!converged && exact_penetration(in, out)) return out;
  const Face& f = P.f[best];
  Vec3 w[3];
  int ia[3], ib[3];
  for (int j = 0; j < 3; ++j) {
    w[j] = P.v[f.i[j]].w;
    ia[j] = P.v[f.i[j]].ia;
    ib[j] = P.v[f.i[j]].ib;
  }
  face_result(in, w, ia, ib, f.n, f.d, out);
  return out;
}

}  // namespace

const char* distance_status_name(DistanceStatus s) {
  switch (s) {
    case DistanceStatus::Separated: return "separated";
    case DistanceStatus::Penetrating: return "penetrating";
    case DistanceStatus::Degenerate: return "degenerate";
    case DistanceStatus::MaxIterations: return "max_iterations";
    case DistanceStatus::EmptyInput: return "empty_input";
  }
  return "?";
}

DistanceOutput distance(const DistanceInput& in, DistanceCache* cache) {
  DistanceOutput out;
  if (in.a.empty() || in.b.empty()) {
    out.distance = std::numeric_limits<double>::infinity();
    out.status = DistanceStatus::EmptyInput;
    return out;
  }
  Simplex s;
  if (cache && cache->count > 0) {
    for (int k = 0; k < cache->count; ++k) {
      const int ia = cache->index_a[static_cast<std::size_t>(k)], ib = cache->index_b[static_cast<std::size_t>(k)];
      if (ia >= static_cast<int>(in.a.size()) || ib >= static_cast<int>(in.b.size())) {
        s.n = 0;
        break;
      }
      s.v[s.n] = {in.a[static_cast<std::size_t>(ia)] - in.b[static_cast<std::size_t>(ib)], ia, ib};
      s.lambda[s.n] = 1.0 / cache->count;
      ++s.n;
    }
  }
  if (s.n == 0) {
    // Cold start: the extreme vertex towards b from a's first point, not an arbitrary pair.
    s.v[0] = support(in, in.b[0] - in.a[0]);
    s.lambda[0] = 1.0;
    s.n = 1;
  }
  const double scale = 1.0 + std::max(in.a[0].norm(), in.b[0].norm());
  const double touch = 1e-12 * scale;
  bool overlap = false;
  int it = 0;
  DistanceStatus status = DistanceStatus::MaxIterations;
  for (; it < in.max_iterations; ++it) {
    switch (s.n) {
      case 2: solve2(s); break;
      case 3: solve3(s); break;
      case 4: overlap = solve4(s); break;
      default: break;
    }
    if (overlap) {
      status = DistanceStatus::Penetrating;
      break;
    }
    const Vec3 v = s.closest();
    const double vv = v.squaredNorm();
    if (vv <= touch * touch) {
      overlap = true;
      status = DistanceStatus::Penetrating;
      break;
    }
    const Vertex w = support(in, -v);
    bool dup = false;
    for (int k = 0; k < s.n; ++k) dup = dup || (s.v[k].ia == w.ia && s.v[k].ib == w.ib);
    // No progress towards the origin: v is the closest point (relative tolerance).
    if (dup || vv - v.dot(w.w) <= 1e-13 * vv) {
      status = DistanceStatus::Separated;
      break;
    }
    s.v[s.n] = w;
    s.lambda[s.n] = 0.0;
    ++s.n;
  }
  out.iterations = it + 1;
  if (cache) {
    cache->count = static_cast<std::uint8_t>(s.n);
    for (int k = 0; k < s.n; ++k) {
      cache->index_a[static_cast<std::size_t>(k)] = static_cast<std::uint16_t>(s.v[k].ia);
      cache->index_b[static_cast<std::size_t>(k)] = static_cast<std::uint16_t>(s.v[k].ib);
    }
  }
  const double rsum = in.radius_a + in.radius_b;
  if (!overlap) {
    Vec3 pa, pb;
    witnesses(s, in, pa, pb);
    const Vec3 ab = pb - pa;
    const double d = ab.norm();
    out.normal = d > 0.0 ? Vec3(ab / d) : Vec3::UnitX();
    out.distance = d - rsum;
    out.point_a = pa + in.radius_a * out.normal;
    out.point_b = pb - in.radius_b * out.normal;
    out.status = status;
    return out;
  }
  const Penetration pen = epa(in, s);
  out.iterations += pen.iterations;
  if (pen.ok) {
    out.normal = pen.normal;
    out.distance = -pen.depth - rsum;
    out.point_a = pen.pa + in.radius_a * out.normal;
    out.point_b = pen.pb - in.radius_b * out.normal;
    out.status = DistanceStatus::Penetrating;
    return out;
  }
  // Flat or collinear overlap: the hulls separate with an infinitesimal move across the
  // plane (depth 0). Orient the normal from a's centroid towards b's.
  Vec3 n = pen.normal;
  const Vec3 dc = centroid_of(in.b) - centroid_of(in.a);
  if (n.dot(dc) < 0.0) n = -n;
  Vec3 pa, pb;
  witnesses(s, in, pa, pb);
  out.normal = n;
  out.distance = -rsum;
  out.point_a = pa + in.radius_a * n;
  out.point_b = pb - in.radius_b * n;
  out.status = DistanceStatus::Degenerate;
  return out;
}

namespace {

// Points by coordinate, for a point's support queries against a large set (the queries of
// Algorithm 1): the products in one loop the compiler vectorizes, then the least of them, then
// its first index, which is the index support() picks.
struct Columns {
  std::vector<double> x, y, z, dot;
  void assign(std::span<const Vec3> p) {
    const std::size_t n = p.size();
    x.resize(n);
    y.resize(n);
    z.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = p[i].x();
      y[i] = p[i].y();
      z[i] = p[i].z();
    }
  }
  void erase(std::size_t i) {
    x.erase(x.begin() + static_cast<std::ptrdiff_t>(i));
    y.erase(y.begin() + static_cast<std::ptrdiff_t>(i));
    z.erase(z.begin() + static_cast<std::ptrdiff_t>(i));
  }
  // argmin over the points but `skip` (none when out of range) of p.d: the products (in
  // `dot`), their least in four running minima, then its first index.
  int argmin(const Vec3& d, std::size_t skip = static_cast<std::size_t>(-1)) {
    const std::size_t n = x.size();
    dot.resize(n);
    const double dx = d.x(), dy = d.y(), dz = d.z();
    const double *px = x.data(), *py = y.data(), *pz = z.data();
    double* v = dot.data();
    for (std::size_t i = 0; i < n; ++i) v[i] = px[i] * dx + py[i] * dy + pz[i] * dz;  // Vec3::dot's order
    if (skip < n) v[skip] = std::numeric_limits<double>::infinity();
    double m[4] = {v[0], v[0], v[0], v[0]};
    std::size_t i = 0;
    for (; i + 4 <= n; i += 4)
      for (std::size_t k = 0; k < 4; ++k) m[k] = v[i + k] < m[k] ? v[i + k] : m[k];
    for (; i < n; ++i) m[0] = v[i] < m[0] ? v[i] : m[0];
    const double best = std::min({m[0], m[1], m[2], m[3]});
    std::size_t j = 0;
    while (j + 1 < n && !(v[j] == best)) ++j;
    return static_cast<int>(j);
  }
};

// GJK deciding whether the distance is at most `limit` (distance_at_most): 1 yes, 0 no (and
// *lower), -1 undecided within the iterations. `s` holds the start (one vertex cold, up to
// four warm) and ends as GJK's last simplex.
template <class Support>
int gjk_at_most(Simplex& s, Support&& support_of, double scale, double rsum, double limit, int max_iterations, double* lower) {
  const double touch = 1e-12 * scale;
  for (int it = 0; it < max_iterations; ++it) {
    bool overlap = false;
    switch (s.n) {
      case 2: solve2(s); break;
      case 3: solve3(s); break;
      case 4: overlap = solve4(s); break;
      default: break;
    }
    if (overlap) return 1;  // distance <= -rsum <= limit
    const Vec3 v = s.closest();
    const double vv = v.squaredNorm();
    if (vv <= touch * touch) return 1;
    const double norm = std::sqrt(vv);
    if (norm - rsum <= limit) return 1;  // the simplex's closest point: an upper bound
    const Vertex w = support_of(-v);
    bool dup = false;
    for (int k = 0; k < s.n; ++k) dup = dup || (s.v[k].ia == w.ia && s.v[k].ib == w.ib);
    if (dup || vv - v.dot(w.w) <= 1e-13 * vv) {
      // Converged: the distance is |v| - rsum > limit. Every point x of the Minkowski
      // difference has x.v >= w.v: a lower bound.
      if (lower) *lower = v.dot(w.w) / norm - rsum;
      return 0;
    }
    s.v[s.n] = w;
    s.lambda[s.n] = 0.0;
    ++s.n;
  }
  return -1;
}

}  // namespace

bool distance_at_most(const DistanceInput& in, double limit, double* lower) {
  auto exact = [&] {
    const double d = distance(in).distance;
    if (lower) *lower = d;
    return d <= limit;
  };
  if (in.a.empty() || in.b.empty() || !(limit >= -(in.radius_a + in.radius_b))) return exact();
  // A point against many: b's support from its columns.
  thread_local Columns columns;
  const bool point = in.a.size() == 1 && in.b.size() >= 16;
  if (point) columns.assign(in.b);
  auto support_of = [&](const Vec3& d) {
    if (!point) return support(in, d);
    const int ib = columns.argmin(d);
    return Vertex{in.a[0] - in.b[static_cast<std::size_t>(ib)], 0, ib};
  };
  Simplex s;
  s.v[0] = support_of(in.b[0] - in.a[0]);  // the cold start of distance()
  s.lambda[0] = 1.0;
  s.n = 1;
  const double scale = 1.0 + std::max(in.a[0].norm(), in.b[0].norm());
  const int r = gjk_at_most(s, support_of, scale, in.radius_a + in.radius_b, limit, in.max_iterations, lower);
  return r < 0 ? exact() : r == 1;
}

struct HullGapQueries::Impl {
  std::vector<Vec3> points;
  Columns columns;
  // Warm starts: per point (by its index in the first set) the other points of the last simplex
  // GJK ended with for it, by the same indices; where each of those indices is now (-1: gone).
  std::vector<int> id;      // per current point: its first index
  std::vector<int> where;   // per first index: the current index, -1 once erased
  std::vector<std::array<int, 4>> last;
  std::vector<std::uint8_t> last_count;
  std::vector<Vec3> others;  // for the rare question GJK leaves undecided
};

HullGapQueries::HullGapQueries() : impl_(std::make_unique<Impl>()) {}
HullGapQueries::~HullGapQueries() = default;
HullGapQueries::HullGapQueries(HullGapQueries&&) noexcept = default;
HullGapQueries& HullGapQueries::operator=(HullGapQueries&&) noexcept = default;

void HullGapQueries::assign(std::span<const Vec3> points) {
  Impl& I = *impl_;
  I.points.assign(points.begin(), points.end());
  I.columns.assign(points);
  const std::size_t n = points.size();
  I.id.resize(n);
  I.where.resize(n);
  for (std::size_t k = 0; k < n; ++k) I.id[k] = I.where[k] = static_cast<int>(k);
  I.last.assign(n, {0, 0, 0, 0});
  I.last_count.assign(n, 0);
}

void HullGapQueries::erase(std::size_t i) {
  Impl& I = *impl_;
  TG_ASSERT(i < I.points.size(), "HullGapQueries::erase: no such point");
  I.points.erase(I.points.begin() + static_cast<std::ptrdiff_t>(i));
  I.columns.erase(i);
  I.where[static_cast<std::size_t>(I.id[i])] = -1;
  I.id.erase(I.id.begin() + static_cast<std::ptrdiff_t>(i));
  for (std::size_t k = i; k < I.id.size(); ++k) I.where[static_cast<std::size_t>(I.id[k])] = static_cast<int>(k);
}

std::size_t HullGapQueries::size() const { return impl_->points.size(); }

bool HullGapQueries::covered(std::size_t i, double r, double* lower) {
  Impl& I = *impl_;
  const std::vector<Vec3>& P = I.points;
  TG_ASSERT(i < P.size() && P.size() >= 2, "HullGapQueries::covered: needs point i and at least one other");
  TG_ASSERT(r >= 0.0, "HullGapQueries::covered: needs r >= 0");
  const Vec3& p = P[i];
  // The others in their order: argmin over all points but i picks what support() over a copy
  // of the others would, with indices into all of them (the simplex only compares them).
  auto support_of = [&](const Vec3& d) {
    const int k = I.columns.argmin(d, i);
    return Vertex{p - P[static_cast<std::size_t>(k)], 0, k};
  };
  const Vec3& b0 = P[i == 0 ? 1 : 0];
  // A point asked again starts from its last simplex when all of its points are still there
  // (GJK then needs a few iterations instead of several); the answer is the same.
  Simplex s;
  const std::size_t me = static_cast<std::size_t>(I.id[i]);
  const int warm = I.last_count[me];
  for (int k = 0; k < warm; ++k) {
    const int at = I.where[static_cast<std::size_t>(I.last[me][static_cast<std::size_t>(k)])];
    if (at < 0) {
      s.n = 0;
      break;
    }
    s.v[s.n] = {p - P[static_cast<std::size_t>(at)], 0, at};
    s.lambda[s.n] = 1.0 / warm;
    ++s.n;
  }
  if (s.n == 0) {
    s.v[0] = support_of(b0 - p);
    s.lambda[0] = 1.0;
    s.n = 1;
  }
  const int answer = gjk_at_most(s, support_of, 1.0 + std::max(p.norm(), b0.norm()), 0.0, r, 64, lower);
  I.last_count[me] = static_cast<std::uint8_t>(s.n);
  for (int k = 0; k < s.n; ++k) I.last[me][static_cast<std::size_t>(k)] = I.id[static_cast<std::size_t>(s.v[k].ib)];
  if (answer >= 0) return answer == 1;
  I.others.clear();
  for (std::size_t k = 0; k < P.size(); ++k)
    if (k != i) I.others.push_back(P[k]);
  DistanceInput in;
  in.a = std::span<const Vec3>(&p, 1);
  in.b = I.others;
  const double d = distance(in).distance;
  if (lower) *lower = d;
  return d <= r;
}

DistanceOutput distance(const Volume& a, const Volume& b, DistanceCache* cache) {
  DistanceInput in;
  in.a = a.points;
  in.b = b.points;
  in.radius_a = a.radius;
  in.radius_b = b.radius;
  return distance(in, cache);
}

double point_distance(const Vec3& p, const Volume& v) {
  if (v.points.size() == 1) return (p - v.points[0]).norm() - v.radius;
  if (v.points.size() == 2) {
    const Vec3 ab = v.points[1] - v.points[0];
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - v.points[0]).dot(ab) / len2, 0.0, 1.0) : 0.0;
    return (p - (v.points[0] + t * ab)).norm() - v.radius;
  }
  DistanceInput in;
  in.a = std::span<const Vec3>(&p, 1);
  in.b = v.points;
  in.radius_b = v.radius;
  return distance(in).distance;
}

}  // namespace tg::geometry
