// The voxel grid against the plainest accumulator (a std::map from cell to sum, count and
// first index): the same voxels, numbered in the order of their first point, with bit-identical
// sums (each added in the order the points came), on clouds that cross block faces, the grid's
// bias and many blocks (the table's growth), after clear() as before it, point by point as in
// one batch; and the sign of a zero kept.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "perception/voxel_grid.h"

namespace tg {
namespace {

using perception::VoxelGrid;

struct Cell {
  std::uint32_t X, Y, Z;
};

struct Reference {
  struct Entry {
    std::size_t index;
    double x, y, z;
    int count;
  };
  std::map<std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>, Entry> cells;
  std::vector<std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>> order;
  void add(const Cell& c, const Vec3& p) {
    const auto key = std::make_tuple(c.X, c.Y, c.Z);
    auto it = cells.find(key);
    if (it == cells.end()) {
      cells[key] = {order.size(), p.x(), p.y(), p.z(), 1};
      order.push_back(key);
      return;
    }
    it->second.x += p.x();
    it->second.y += p.y();
    it->second.z += p.z();
    ++it->second.count;
  }
};

void expect_same(const VoxelGrid& g, const Reference& r) {
  ASSERT_EQ(g.size(), r.order.size());
  for (std::size_t k = 0; k < r.order.size(); ++k) {
    const Reference::Entry& e = r.cells.at(r.order[k]);
    const VoxelGrid::Voxel& v = g[k];
    ASSERT_EQ(std::bit_cast<std::uint64_t>(v.x), std::bit_cast<std::uint64_t>(e.x)) << "voxel " << k;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(v.y), std::bit_cast<std::uint64_t>(e.y)) << "voxel " << k;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(v.z), std::bit_cast<std::uint64_t>(e.z)) << "voxel " << k;
    ASSERT_EQ(v.count, e.count) << "voxel " << k;
  }
}

// Points along "rows" (as a camera gives them: runs in one cell, then the next) over patches of
// surface around a centre, each patch somewhere else; each point's cell is the floor of its
// coordinates / edge. kEdge: the voxel edge (2 cm: a few points a voxel and a few voxels a small
// block; 0.5 mm: a voxel a point, and a block or two).
void cloud(std::mt19937& rng, double centre, double spread, std::size_t n, double kEdge, std::vector<Cell>& cells,
           std::vector<Vec3>& pts) {
  std::uniform_real_distribution<double> u(-spread, spread), step(0.0, 0.006);
  Vec3 start = Vec3::Zero(), p = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 6000 == 0) start = Vec3(centre + u(rng), centre + u(rng), centre + u(rng));  // a new patch
    if (i % 200 == 0) p = start + Vec3(0.0, 0.004 * static_cast<double>(i % 6000 / 200), 0.0);  // its next row
    p += Vec3(step(rng), 0.3 * (step(rng) - 0.003), 0.5 * (step(rng) - 0.003));
    const auto c = [&](double v) { return static_cast<std::uint32_t>(std::floor(v / kEdge) + (1 << 20)); };
    cells.push_back({c(p.x()), c(p.y()), c(p.z())});
    pts.push_back(p);
  }
}

TEST(VoxelGrid, SameVoxelsOrderAndBitsAsAMapInBatchesAndPointByPoint) {
  std::mt19937 rng(7);
  VoxelGrid batch, single;
  std::vector<int> edges;  // the block size of each frame
  for (int frame = 0; frame < 9; ++frame) {
    // Frames of growing spread, so that later ones need more blocks than any before; one
    // around the origin, where the cells cross the grid's bias (negative coordinates).
    const double centre = frame == 2 ? 0.0 : 1.3 * frame - 2.0;
    std::vector<Cell> cells;
    std::vector<Vec3> pts;
    // Voxels far smaller than the points' spacing in frames 4 and 5 (small blocks after them).
    const double edge = frame == 4 || frame == 5 ? 0.0005 : 0.02;
    cloud(rng, centre, 0.2 + 0.4 * (frame % 6), 4000 + 3000 * static_cast<std::size_t>(frame % 6), edge, cells, pts);
    Reference ref;
    for (std::size_t i = 0; i < pts.size(); ++i) ref.add(cells[i], pts[i]);
    batch.clear();
    single.clear();
    // In batches of varying length (an image row's foreground), and point by point.
    std::vector<std::uint32_t> X, Y, Z;
    std::vector<double> x, y, z;
    for (const Cell& c : cells) X.push_back(c.X), Y.push_back(c.Y), Z.push_back(c.Z);
    for (const Vec3& p : pts) x.push_back(p.x()), y.push_back(p.y()), z.push_back(p.z());
    std::uniform_int_distribution<std::size_t> len(0, 300);
    for (std::size_t i = 0; i < pts.size();) {
      const std::size_t n = std::min(len(rng), pts.size() - i);
      batch.add(X.data() + i, Y.data() + i, Z.data() + i, x.data() + i, y.data() + i, z.data() + i, n);
      i += n;
    }
    for (std::size_t i = 0; i < pts.size(); ++i) single.add(cells[i].X, cells[i].Y, cells[i].Z, pts[i]);
    SCOPED_TRACE("frame " + std::to_string(frame) + ", blocks of " + std::to_string(batch.block_edge()));
    EXPECT_EQ(batch.block_edge(), single.block_edge());
    edges.push_back(batch.block_edge());
    expect_same(batch, ref);
    expect_same(single, ref);
    EXPECT_GT(ref.order.size(), 100u);
  }
  // The first cloud in small blocks, the next ones in large blocks; after a sparse one small
  // blocks again, and large ones after the next dense one.
  EXPECT_EQ(edges, (std::vector<int>{2, 8, 8, 8, 8, 2, 2, 8, 8}));
}

TEST(VoxelGrid, AFirstPointIsTheSumAsItIsNegativeZeroIncluded) {
  VoxelGrid g;
  const std::uint32_t c = 1u << 20;
  g.add(c, c, c, Vec3(-0.0, 0.001, -0.0));
  ASSERT_EQ(g.size(), 1u);
  EXPECT_TRUE(std::signbit(g[0].x));
  EXPECT_TRUE(std::signbit(g[0].z));
  EXPECT_EQ(g[0].count, 1);
  // The cell's next point is added to it; another cell's first point starts its own voxel.
  g.add(c, c, c, Vec3(0.25, 0.5, 0.125));
  g.add(c + 8, c, c - 1, Vec3(-0.0, -0.0, -0.0));
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].x, 0.25);
  EXPECT_EQ(g[0].count, 2);
  EXPECT_TRUE(std::signbit(g[1].y));
  // After clear() the cells are empty again and numbering starts at 0.
  g.clear();
  EXPECT_EQ(g.size(), 0u);
  g.add(c + 8, c, c - 1, Vec3(1, 2, 3));
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].count, 1);
  EXPECT_EQ(g[0].x, 1.0);
}

TEST(VoxelGrid, TheCornersOfTheIndexRangeAreCellsOfTheirOwn) {
  VoxelGrid g;
  const std::uint32_t top = VoxelGrid::kCells - 1;
  const Cell corners[] = {{0, 0, 0}, {top, 0, 0}, {0, top, 0}, {0, 0, top}, {top, top, top},
                          {1, 1, 1}, {2, 2, 2}, {7, 7, 7}, {8, 8, 8}};
  for (const int edge : {2, 8}) {
    ASSERT_EQ(g.block_edge(), edge);
    for (int pass = 0; pass < 2; ++pass)
      for (const Cell& c : corners) g.add(c.X, c.Y, c.Z, Vec3(1, 1, 1));
    ASSERT_EQ(g.size(), 9u);
    for (std::size_t k = 0; k < g.size(); ++k) EXPECT_EQ(g[k].count, 2) << "voxel " << k << ", blocks of " << edge;
    // A full cube of cells (dense: large blocks for the next cloud).
    g.clear();
    for (std::uint32_t c = 0; c < 512; ++c) g.add(100 + c % 8, 100 + c / 8 % 8, 100 + c / 64, Vec3(0, 0, 0));
    g.clear();
  }
}

}  // namespace
}  // namespace tg
