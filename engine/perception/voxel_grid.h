#pragma once
// Voxel downsampling's accumulator: points into cubic cells, per cell the sum of its points and
// their count, the cells numbered in the order of their first point. A cell is named by its
// three biased indices (floor(coordinate / edge) + 2^20, each in [0, 2^21)).
//
// Cells are found through blocks: a hash table of the blocks in use, and per block a dense
// array of its cells' voxel numbers. Points that follow one another along an image row lie in a
// few neighbouring cells, so their cells are found in a block already in the cache; only a new
// block costs a hash lookup (the last block is remembered). One hash table of every cell missed
// the cache on most cells at the cloud sizes of three cameras.
//
// Blocks are 8 x 8 x 8 cells where clouds fill them (the chain's 2 cm voxels on a worker: a
// few dozen voxels a block) and 2 x 2 x 2 where they do not (voxels far smaller than the
// points' spacing, a point or two a block, where 8 x 8 x 8 would cost 2 KiB of entries a point):
// clear() picks the size for the next cloud from the one before (the first cloud uses the small
// blocks; 8 x 8 x 8 from a cloud of more than 2 voxels per small block, back to 2 x 2 x 2 after
// one of fewer than 8 per large block). The size changes nothing but the speed and the memory:
// the voxels, their order and sums are the same.
//
// Buffers are kept between clouds: after the largest cloud of each block size, no allocation.
// Memory: 32 bytes per voxel, and per block in use its cells' entries (2 KiB or 32 bytes).
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.h"

namespace tg::perception {

class VoxelGrid {
 public:
  struct alignas(32) Voxel {  // one per half cache line
    double x = 0, y = 0, z = 0;  // sum of the cell's points, added in the order they came
    int count = 0;
  };
  static constexpr std::uint32_t kCells = 1u << 21;  // biased indices per axis

  // Empties the grid (only the cells and blocks the last cloud used are touched).
  void clear();

  // Points into their cells, in order: point i is (x[i], y[i], z[i]) in cell (X[i], Y[i],
  // Z[i]) (biased indices below kCells). A cell not seen since clear() gets the next voxel
  // number and the point as its sum, count 1; else the point is added to its voxel's sum.
  // Consecutive points in one cell (a run) are summed in registers and their voxel written when
  // the run ends: the same sums in the same order as point by point (a version with selects
  // instead of branches measured slower in BM_VoxelFullCloud_Ours).
  void add(const std::uint32_t* X, const std::uint32_t* Y, const std::uint32_t* Z, const double* x, const double* y,
           const double* z, std::size_t n);
  void add(std::uint32_t X, std::uint32_t Y, std::uint32_t Z, const Vec3& p) { add(&X, &Y, &Z, &p.x(), &p.y(), &p.z(), 1); }

  std::size_t size() const { return count_; }
  int block_edge() const { return 1 << shift_; }  // cells per side of a block, this cloud
  const Voxel& operator[](std::size_t k) const { return voxels_[k]; }
  std::span<const Voxel> voxels() const { return {voxels_.data(), count_}; }

 private:
  template <int kShift>
  void add_cells(const std::uint32_t* X, const std::uint32_t* Y, const std::uint32_t* Z, const double* x,
                 const double* y, const double* z, std::size_t n);
  void find_block(std::int64_t bkey);  // sets last_block_ (adding the block when new)
  struct BlockSlot {
    std::int64_t key = -1;  // -1: empty
    std::uint32_t block = 0;
  };
  std::vector<BlockSlot> table_;          // open addressing, at most half full
  std::vector<std::uint32_t> table_used_; // the slots in use (to empty them)
  std::uint32_t blocks_ = 0;              // blocks in use
  int shift_ = 1;                         // blocks of 2^shift_ cells a side: 1 or 3
  std::vector<std::uint32_t> cells_;      // 8^shift_ per block: voxel number + 1, 0 = none
  std::vector<std::uint32_t> cell_of_;    // per voxel its entry in cells_ (to empty them)
  std::vector<Voxel> voxels_;             // the first count_ are the voxels; the rest is room
  std::size_t count_ = 0;
  std::int64_t last_block_key_ = -1;
  std::uint32_t last_block_ = 0;
};

}  // namespace tg::perception
