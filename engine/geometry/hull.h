#pragma once
// Convex hull of a point cluster through Qhull's reentrant C API (qhull_r; never libqhullcpp,
// see DESIGN.md), with our own answers for input Qhull cannot take: flat, collinear, a single
// point, duplicates. Qhull never prints: its messages become the text of a tg::Error.
#include <array>
#include <span>
#include <vector>

#include "core/types.h"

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

}  // namespace tg::geometry
