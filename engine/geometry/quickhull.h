#pragma once
// Our own 3-D quickhull for point clusters: several times faster than Qhull on the cluster
// sizes of the perception chain (Qhull's set-up costs tens of microseconds per call). It
// reports failure instead of guessing on numerically hard input; the caller then uses Qhull.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.h"

namespace tg::geometry {

// The construction's buffers: a caller that builds hull after hull keeps one, and the
// construction allocates nothing once they have grown to its clusters' sizes.
struct QuickhullScratch {
  std::vector<std::array<int, 3>> faces;  // per face: its vertices (counter-clockwise seen from outside)
  std::vector<double> nx, ny, nz, d;      // per face: its unit normal and offset
  std::vector<char> alive;
  std::vector<int> head, tail;            // per face: its outside set's first and last point (-1: empty)
  std::vector<int> farthest;              // per face: its outside point farthest above it (-1: none yet)
  std::vector<double> far_dist;
  std::vector<int> next;                  // per point: the next point of its outside set (-1: the last)
  std::vector<std::size_t> visible, live;
  std::vector<std::array<int, 2>> horizon;
  std::vector<std::uint64_t> edges;
  std::vector<int> orphans;
  std::vector<char> used;                 // per point: a vertex of the hull
};

// Hull vertices (ascending input indices) and outward triangles of a full-dimensional point
// set. Returns false when the input is flat or the construction hits a degenerate face.
bool quickhull(std::span<const Vec3> points, std::vector<int>& vertices, std::vector<std::array<int, 3>>& triangles);
// The same with the caller's buffers.
bool quickhull(std::span<const Vec3> points, std::vector<int>& vertices, std::vector<std::array<int, 3>>& triangles,
               QuickhullScratch& scratch);

}  // namespace tg::geometry
