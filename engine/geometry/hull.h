#pragma once
// Convex hull of a point cluster through Qhull's reentrant C API (qhull_r; never libqhullcpp,
// see DESIGN.md), with our own answers for input Qhull cannot take: flat, collinear, a single
// point, duplicates. Qhull never prints: its messages become the text of a tg::Error.
#include <array>
#include <span>
#include <vector>

#include "core/types.h"
#include "geometry/quickhull.h"

namespace tg::geometry {

enum class HullKind { Solid, Planar, Linear, Point };
const char* hull_kind_name(HullKind k);

struct Hull {
  HullKind kind = HullKind::Solid;
  std::vector<int> vertices;  // indices into the input, ascending
  int facets = 0;             // triangles of the hull (0 unless solid)
  std::vector<std::array<int, 3>> triangles;  // input indices, outward winding (solid only)
};

// Fast: our quickhull (quickhull.h) with Qhull as the fallback; Qhull: always Qhull.
enum class HullMethod { Fast, Qhull };

// tg::Error for empty input or a non-finite coordinate (naming the point).
Hull convex_hull(std::span<const Vec3> points, HullMethod method = HullMethod::Fast);

// Buffers for hull after hull (the volumes stage's clusters): with them and a Hull that is
// reused, convex_hull allocates nothing once they have grown, except where Qhull builds the
// hull (the fallback for input our quickhull refuses, and HullMethod::Qhull).
struct HullScratch {
  QuickhullScratch quick;
  std::vector<Eigen::Vector2d> planar;  // a flat cluster in its plane
  std::vector<int> order, chain;        // the monotone chain's sorted points and its hull
};
void convex_hull(std::span<const Vec3> points, Hull& out, HullScratch& scratch, HullMethod method = HullMethod::Fast);

}  // namespace tg::geometry
