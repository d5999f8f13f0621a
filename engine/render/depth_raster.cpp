#include "render/depth_raster.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "core/cpu.h"
#include "core/error.h"

namespace tg::render {
namespace {

// Which side of the view frustum's planes a camera-frame point lies outside of: the four side
// planes pass through the camera centre (so the tests hold for points behind it too), then
// the near and the far plane.
enum : unsigned { kLeft = 1, kRight = 2, kTop = 4, kBottom = 8, kNear = 16, kFar = 32 };

struct Frustum {
  double fx, fy, l, r, t, b, near, far;
  explicit Frustum(const Intrinsics& K)
      : fx(K.fx), fy(K.fy), l(K.cx + 0.5), r(K.cx - (K.width - 0.5)), t(K.cy + 0.5), b(K.cy - (K.height - 0.5)),
        near(K.near_m), far(K.far_m) {}
  unsigned outcode(double x, double y, double z) const {
    unsigned c = 0;
    if (fx * x + l * z < 0) c |= kLeft;
    if (fx * x + r * z > 0) c |= kRight;
    if (fy * y + t * z < 0) c |= kTop;
    if (fy * y + b * z > 0) c |= kBottom;
    if (z <= near) c |= kNear;
    if (z > far) c |= kFar;
    return c;
  }
};

// floor and ceil for image coordinates without a libm call (x86-64's baseline has no SSE4.1
// rounding instruction); clamped far outside any image first.
int floor_int(double x) {
  x = std::clamp(x, -1e8, 1e8);
  const int i = static_cast<int>(x);
  return i - (x < i);
}
int ceil_int(double x) {
  x = std::clamp(x, -1e8, 1e8);
  const int i = static_cast<int>(x);
  return i + (x > i);
}

// 1/z (0: nothing) to depth (0: nothing) in place, without a branch, so that it vectorizes:
// x >= 0 here, and where x = 0 the divisor is 1 and the quotient is multiplied by 0; elsewhere
// both are exact (x + 0, a product with 1). Built twice (core/cpu.h).
TG_ALWAYS_INLINE void depth_from_inverse(float* depth, std::size_t npx) {
  for (std::size_t i = 0; i < npx; ++i) {
    const float x = depth[i];
    const float none = static_cast<float>(x == 0.0f);
    depth[i] = (1.0f / (x + none)) * (1.0f - none);
  }
}
TG_FLATTEN
void depth_from_inverse_baseline(float* depth, std::size_t npx) { depth_from_inverse(depth, npx); }
#if TG_HAVE_AVX2_BUILD
TG_FLATTEN
TG_AVX2_TARGET void depth_from_inverse_avx2(float* depth, std::size_t npx) { depth_from_inverse(depth, npx); }
#endif

// One row's span [u0, u1] of a triangle into a buffer of 1/z (row: the row's first pixel; room:
// the pixels from there to the buffer's end): 1/z = base + step (u - u0), clamped to [lo, hi],
// where it is nearer than what the pixel holds and not beyond the far plane. Eight pixels at a
// time (the spans are a few pixels long, so a loop pixel by pixel cost a mispredicted branch
// per row): each lane is the scalar expression's IEEE arithmetic, and the lanes outside the span
// store back the values they loaded (one thread owns the buffer). Near the buffer's end, pixel
// by pixel.
TG_ALWAYS_INLINE void span(float* row, int u0, int u1, std::ptrdiff_t room, float base, float step, float lo, float hi,
                           float inv_far) {
  typedef float F8 __attribute__((vector_size(32)));
  typedef std::int32_t I8 __attribute__((vector_size(32)));
  const F8 lane = {0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f};
  const I8 lane_index = {0, 1, 2, 3, 4, 5, 6, 7};
  int u = u0;
  for (; u <= u1 && u + 8 <= room; u += 8) {
    F8 cur;
    std::memcpy(&cur, row + u, sizeof cur);
    const F8 k = lane + static_cast<float>(u - u0);  // (u + j) - u0, exact: small integers
    F8 iz = base + step * k;
    iz = iz < lo ? lo - F8{} : (hi < iz ? hi - F8{} : iz);  // std::clamp(iz, lo, hi); x - 0 is x, -0 too
    const I8 inside = lane_index < (u1 - u + 1);
    const I8 take = (iz > cur) & (iz >= inv_far) & inside;
    const F8 out = take ? iz : cur;
    std::memcpy(row + u, &out, sizeof out);
  }
  for (; u <= u1; ++u) {
    const float iz = std::clamp(base + step * static_cast<float>(u - u0), lo, hi);
    // Nearer is a larger 1/z; nothing beyond the far plane.
    row[u] = iz > row[u] && iz >= inv_far ? iz : row[u];
  }
}

}  // namespace

TG_ALWAYS_INLINE void DepthRasterizer::triangle(const Vertex& a0, const Vertex& b0, const Vertex& c0, const Intrinsics& K,
                                                float inv_far, float* inv_depth) {
  const Vertex* a = &a0;
  const Vertex* b = &b0;
  const Vertex* c = &c0;
  double area = (static_cast<double>(b->sx) - a->sx) * (static_cast<double>(c->sy) - a->sy) -
                (static_cast<double>(b->sy) - a->sy) * (static_cast<double>(c->sx) - a->sx);
  if (!(std::fabs(area) > 0.0) || !std::isfinite(area)) return;
  if (area < 0) {
    std::swap(b, c);
    area = -area;
  }
  const double miny = std::min({a->sy, b->sy, c->sy}), maxy = std::max({a->sy, b->sy, c->sy});
  const double minx = std::min({a->sx, b->sx, c->sx}), maxx = std::max({a->sx, b->sx, c->sx});
  const int v0 = std::max(0, ceil_int(miny)), v1 = std::min(K.height - 1, floor_int(maxy));
  const int ub0 = std::max(0, ceil_int(minx)), ub1 = std::min(K.width - 1, floor_int(maxx));
  if (v0 > v1 || ub0 > ub1) return;
  ++triangles_;
  // Edge functions: w_a(p) = (c - b) x (p - b), w_b = (a - c) x (p - c), w_c = (b - a) x (p - a),
  // all >= 0 inside; w / area are the barycentric weights, and 1/z = sum of w_k / (area z_k)
  // is affine in (u, v).
  struct Edge {
    double A, B, C;  // w = A u + B v + C
    double invA;     // 1 / A (0 when A is)
    double tol;      // 1e-6 px of the edge's normal distance, in units of w
  };
  // The triangle's nine divisions side by side, so that they vectorize (each lane is the same
  // IEEE quotient as the scalar division): per edge (q - p) x (x - p) of (b, c), (c, a), (a, b)
  // the -1 / dy of its span bound, and 1 / z and 1 / (area z) per vertex.
  const Vertex* from[3] = {b, c, a};
  const Vertex* to[3] = {c, a, b};
  double dx[3], dy[3];
  for (int k = 0; k < 3; ++k) {
    dx[k] = static_cast<double>(to[k]->sx) - from[k]->sx;
    dy[k] = static_cast<double>(to[k]->sy) - from[k]->sy;
  }
  const double za_d = a->z, zb_d = b->z, zc_d = c->z;
  const double num[12] = {-1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
  const double den[12] = {dy[0], dy[1], dy[2], 1.0, za_d, zb_d, zc_d, area * za_d, area * zb_d, area * zc_d, 1.0, 1.0};
  double quot[12];
  for (int k = 0; k < 12; ++k) quot[k] = num[k] / den[k];
  Edge e[3];
  for (int k = 0; k < 3; ++k) {
    Edge& g = e[k];
    g = {-dy[k], dx[k], dy[k] * from[k]->sx - dx[k] * from[k]->sy, dy[k] != 0.0 ? quot[k] : 0.0, 0.0};
    g.tol = 1e-6 * std::sqrt(g.A * g.A + g.B * g.B);
  }
  const double za = quot[4], zb = quot[5], zc = quot[6];
  const double ia = quot[7], ib = quot[8], ic = quot[9];
  const double Pu = e[0].A * ia + e[1].A * ib + e[2].A * ic, Pv = e[0].B * ia + e[1].B * ib + e[2].B * ic,
               P0 = e[0].C * ia + e[1].C * ib + e[2].C * ic;
  // 1/z between the vertices' values whatever the rounding (a sliver's weights are ill-conditioned).
  const float iz_lo = static_cast<float>(std::min({za, zb, zc})), iz_hi = static_cast<float>(std::max({za, zb, zc}));
  // The edges by the side of a row's span they bound (A > 0: from the left, A < 0: from the
  // right), and those along a row (A = 0), which leave a row empty or not. A triangle has at
  // most two of each side and one along a row (the A sum to 0, and two edges along a row make
  // it flat); the slots left over hold neutral edges, whose bounds are -inf, +inf and "not
  // empty", so that every row costs the same few operations, without loops over the edges.
  struct Bound {
    double B, C, tol, invA;
  };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  Bound lb[2] = {{0.0, kInf, 0.0, 1.0}, {0.0, kInf, 0.0, 1.0}};   // -(0 v + inf + 0) 1 = -inf
  Bound rb[2] = {{0.0, -kInf, 0.0, 1.0}, {0.0, -kInf, 0.0, 1.0}};  // -(0 v - inf + 0) 1 = +inf
  Bound fb = {0.0, kInf, 0.0, 1.0};                                 // 0 v + inf + 0 >= 0
  int nl = 0, nr = 0, nf = 0;
  for (const Edge& g : e) {
    const Bound b = {g.B, g.C, g.tol, g.invA};
    if (g.A > 0) {
      if (nl < 2) lb[nl] = b;
      ++nl;
    } else if (g.A < 0) {
      if (nr < 2) rb[nr] = b;
      ++nr;
    } else {
      if (nf < 1) fb = b;
      ++nf;
    }
  }
  if (nl > 2 || nr > 2 || nf > 1) return;  // not a triangle with an area (see above)
  const int W = K.width;
  const std::ptrdiff_t npx = static_cast<std::ptrdiff_t>(W) * K.height;
  const float step = static_cast<float>(Pu);
  // Four rows at a time: their spans' bounds side by side (each lane the scalar expression's
  // IEEE arithmetic), then each row's pixels.
  typedef double D4 __attribute__((vector_size(32)));
  typedef std::int64_t L4 __attribute__((vector_size(32)));
  typedef std::int32_t I4 __attribute__((vector_size(16)));
  const D4 row_offset = {0.0, 1.0, 2.0, 3.0};
  for (int v = v0; v <= v1; v += 4) {
    // The rows' covered spans: each edge bounds u from one side. A pixel centre within 1e-6 px
    // of an edge counts as inside, so that the two triangles of a shared edge, which round it
    // differently, never both leave a centre on it uncovered (covering it twice is harmless).
    // w + tol = A u + r >= 0: u >= -r / A (A > 0) or u <= -r / A (A < 0).
    // The bounds are combined before rounding: ceil and floor are monotone, so the ceiling of
    // the largest left bound is the largest of their ceilings (one rounding per side and row).
    // std::max and std::min in the slots' order, from -inf and +inf (a neutral slot leaves the
    // other's bound as it is); then ceil_int and floor_int.
    const D4 vd = row_offset + static_cast<double>(v);  // exact: small integers
    const D4 l0 = -(lb[0].B * vd + lb[0].C + lb[0].tol) * lb[0].invA, l1 = -(lb[1].B * vd + lb[1].C + lb[1].tol) * lb[1].invA;
    const D4 r0 = -(rb[0].B * vd + rb[0].C + rb[0].tol) * rb[0].invA, r1 = -(rb[1].B * vd + rb[1].C + rb[1].tol) * rb[1].invA;
    D4 lo = -kInf < l0 ? l0 : D4{} - kInf;
    lo = lo < l1 ? l1 : lo;
    D4 hi = r0 < kInf ? r0 : D4{} + kInf;
    hi = r1 < hi ? r1 : hi;
    lo = lo < -1e8 ? D4{} - 1e8 : (1e8 < lo ? D4{} + 1e8 : lo);  // std::clamp(x, -1e8, 1e8)
    hi = hi < -1e8 ? D4{} - 1e8 : (1e8 < hi ? D4{} + 1e8 : hi);
    const I4 lo_i = __builtin_convertvector(lo, I4), hi_i = __builtin_convertvector(hi, I4);  // toward 0
    const I4 lo_up = __builtin_convertvector(L4(lo > __builtin_convertvector(lo_i, D4)), I4);  // -1 where x > i
    const I4 hi_down = __builtin_convertvector(L4(hi < __builtin_convertvector(hi_i, D4)), I4);
    const I4 ceil_lo = lo_i - lo_up, floor_hi = hi_i + hi_down;
    const I4 empty = __builtin_convertvector(L4(fb.B * vd + fb.C + fb.tol < 0), I4);
    for (int k = 0; k < 4 && v + k <= v1; ++k) {
      const int u0 = std::max(ub0, static_cast<int>(ceil_lo[k])), u1 = std::min(ub1, static_cast<int>(floor_hi[k]));
      if (empty[k] || u0 > u1) continue;
      const int y = v + k;
      float* row = inv_depth + static_cast<std::size_t>(y) * static_cast<std::size_t>(W);
      const float base = static_cast<float>(Pv * y + P0 + Pu * u0);
      span(row, u0, u1, npx - static_cast<std::ptrdiff_t>(y) * W, base, step, iz_lo, iz_hi, inv_far);
    }
  }
}

void DepthRasterizer::render(const RasterBatch& batch, const Intrinsics& K, const Pose& X_WC, float* depth) {
  validate(K);
  View view;
  {
    const Pose X_CW = X_WC.inverse();
    const Eigen::Matrix3d R = X_CW.linear();
    const Eigen::Vector3d t = X_CW.translation();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) view.R[i][j] = R(i, j);
      view.t[i] = t[i];
    }
  }
  const std::size_t npx = static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height);
  triangles_ = skipped_ = 0;
  bool any_fixed = false;
  for (const RasterBatch::Part& p : batch.parts) any_fixed = any_fixed || p.fixed;
  reused_ = false;
  if (any_fixed) {
    const Eigen::Matrix4d X = X_WC.matrix();
    auto same = [&](const FixedImage& f) {
      return f.revision == batch.fixed_revision && f.K.width == K.width && f.K.height == K.height && f.K.fx == K.fx &&
             f.K.fy == K.fy && f.K.cx == K.cx && f.K.cy == K.cy && f.K.near_m == K.near_m && f.K.far_m == K.far_m && f.X_WC == X;
    };
    FixedImage* hit = nullptr;
    for (FixedImage& f : fixed_)
      if (same(f)) hit = &f;
    if (!hit) {
      constexpr std::size_t kViews = 8;
      if (fixed_.size() < kViews) fixed_.emplace_back();
      hit = &fixed_.front();
      for (FixedImage& f : fixed_)
        if (f.used < hit->used) hit = &f;  // least recently used; a new entry (used 0) first
      hit->K = K;
      hit->X_WC = X;
      hit->revision = batch.fixed_revision;
      hit->depth.assign(npx, 0.0f);
      draw(batch, K, view, hit->depth.data(), true);
    } else {
      reused_ = true;
    }
    hit->used = ++clock_;
    std::copy(hit->depth.begin(), hit->depth.end(), depth);
  } else {
    std::fill(depth, depth + npx, 0.0f);
  }
  // The buffer holds 1/z (0: nothing) until here.
  draw(batch, K, view, depth, false);
#if TG_HAVE_AVX2_BUILD
  if (cpu::avx2()) return depth_from_inverse_avx2(depth, npx);
#endif
  depth_from_inverse_baseline(depth, npx);
}

void DepthRasterizer::draw(const RasterBatch& batch, const Intrinsics& K, const View& view, float* inv_depth, bool fixed) {
#if TG_HAVE_AVX2_BUILD
  if (cpu::avx2()) return draw_avx2(batch, K, view, inv_depth, fixed);
#endif
  draw_baseline(batch, K, view, inv_depth, fixed);
}

TG_FLATTEN
void DepthRasterizer::draw_baseline(const RasterBatch& batch, const Intrinsics& K, const View& view, float* inv_depth,
                                    bool fixed) {
  draw_body(batch, K, view, inv_depth, fixed);
}

#if TG_HAVE_AVX2_BUILD
TG_FLATTEN
TG_AVX2_TARGET void DepthRasterizer::draw_avx2(const RasterBatch& batch, const Intrinsics& K, const View& view,
                                               float* inv_depth, bool fixed) {
  draw_body(batch, K, view, inv_depth, fixed);
}
#endif

TG_ALWAYS_INLINE void DepthRasterizer::draw_body(const RasterBatch& batch, const Intrinsics& K, const View& view,
                                                 float* depth, bool fixed) {
  const Frustum F(K);
  const float inv_far = static_cast<float>(1.0 / K.far_m);  // nothing beyond the far plane
  const double (&R)[3][3] = view.R;
  const double (&t)[3] = view.t;
  std::size_t vertices = 0;
  for (const RasterBatch::Part& p : batch.parts) vertices = std::max<std::size_t>(vertices, p.first_vertex + p.vertex_count);
  if (cam_.size() < vertices) cam_.resize(vertices);
  if (codes_.size() < vertices) codes_.resize(vertices);
  unsigned* codes = codes_.data();
  const double near = K.near_m;
  for (const RasterBatch::Part& part : batch.parts) {
    if (part.fixed != fixed) continue;
    // The part's vertices in the camera frame; the part is skipped when they all lie outside
    // one plane of the frustum.
    unsigned all = ~0u;
    for (std::uint32_t k = part.first_vertex; k < part.first_vertex + part.vertex_count; ++k) {
      const float* w = batch.positions + static_cast<std::size_t>(k) * batch.stride;
      // R w + t in scalars, summed as Eigen's product does (column by column).
      const double wx = w[0], wy = w[1], wz = w[2];
      const double px = R[0][0] * wx + R[0][1] * wy + R[0][2] * wz + t[0];
      const double py = R[1][0] * wx + R[1][1] * wy + R[1][2] * wz + t[1];
      const double pz = R[2][0] * wx + R[2][1] * wy + R[2][2] * wz + t[2];
      Vertex& c = cam_[k];
      c.x = static_cast<float>(px);
      c.y = static_cast<float>(py);
      c.z = static_cast<float>(pz);
      if (pz > near) {
        c.sx = static_cast<float>(K.fx * px / pz + K.cx);
        c.sy = static_cast<float>(K.fy * py / pz + K.cy);
      }
      codes[k] = F.outcode(px, py, pz);
      all &= codes[k];
    }
    if (all) {
      ++skipped_;
      continue;
    }
    const std::uint32_t end = part.first_index + part.index_count;
    for (std::uint32_t i = part.first_index; i + 2 < end; i += 3) {
      const std::uint32_t ka = batch.indices[i], kb = batch.indices[i + 1], kc = batch.indices[i + 2];
      if (codes[ka] & codes[kb] & codes[kc]) continue;  // outside one plane
      const Vertex &a = cam_[ka], &b = cam_[kb], &c = cam_[kc];
      if (part.closed) {
        // A back face: its normal (counter-clockwise seen from outside) points away from the camera.
        // (e1 x e2) . a in scalars, in the order of the Eigen expression it replaced.
        const float e1x = b.x - a.x, e1y = b.y - a.y, e1z = b.z - a.z, e2x = c.x - a.x, e2y = c.y - a.y, e2z = c.z - a.z;
        const float nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
        if (nx * a.x + ny * a.y + nz * a.z >= 0.0f) continue;
      }
      const unsigned nearside = (codes[ka] | codes[kb] | codes[kc]) & kNear;
      if (!nearside) {
        triangle(a, b, c, K, inv_far, depth);
        continue;
      }
      // Clipped at the near plane: the part in front is a triangle or a quadrilateral.
      Vertex poly[4];
      int n = 0;
      const Vertex* v[3] = {&a, &b, &c};
      // In front: as the outcodes say (the same test that gave the vertex its image position).
      const bool front[3] = {!(codes[ka] & kNear), !(codes[kb] & kNear), !(codes[kc] & kNear)};
      for (int e = 0; e < 3; ++e) {
        const Vertex& p = *v[e];
        const Vertex& q = *v[(e + 1) % 3];
        const bool pin = front[e], qin = front[(e + 1) % 3];
        if (pin) poly[n++] = p;
        if (pin != qin) {
          const double s = (near - p.z) / (static_cast<double>(q.z) - p.z);
          Vertex x;
          x.x = static_cast<float>(p.x + s * (q.x - p.x));
          x.y = static_cast<float>(p.y + s * (q.y - p.y));
          x.z = static_cast<float>(near);
          x.sx = static_cast<float>(K.fx * x.x / near + K.cx);
          x.sy = static_cast<float>(K.fy * x.y / near + K.cy);
          poly[n++] = x;
        }
      }
      for (int k = 1; k + 1 < n; ++k) triangle(poly[0], poly[k], poly[k + 1], K, inv_far, depth);
    }
  }
}

}  // namespace tg::render
