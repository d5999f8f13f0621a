#pragma once
// Our own 3-D quickhull for point clusters: several times faster than Qhull on the cluster
// sizes of the perception chain (Qhull's set-up costs tens of microseconds per call). It
// reports failure instead of guessing on numerically hard input; the caller then uses Qhull.
#include <array>
#include <span>
#include <vector>

#include "core/types.h"

namespace tg::geometry {

// Hull vertices (ascending input indices) and outward triangles of a full-dimensional point
// set. Returns false when the input is flat or the construction hits a degenerate face.
bool quickhull(std::span<const Vec3> points, std::vector<int>& vertices, std::vector<std::array<int, 3>>& triangles);

}  // namespace tg::geometry
