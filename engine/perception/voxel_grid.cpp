#include "perception/voxel_grid.h"

#include <algorithm>
#include <string>

#include "core/error.h"
#include "core/hash.h"

namespace tg::perception {

void VoxelGrid::clear() {
  for (std::size_t k = 0; k < count_; ++k) cells_[cell_of_[k]] = 0;
  // The next cloud's block size, from this one's voxels per block (see the header); every
  // entry of cells_ is 0 again, whichever size reads them next.
  if (shift_ == 1 && count_ > 2 * static_cast<std::size_t>(blocks_)) shift_ = 3;
  else if (shift_ == 3 && count_ < 8 * static_cast<std::size_t>(blocks_)) shift_ = 1;
  count_ = 0;
  for (const std::uint32_t s : table_used_) table_[s] = BlockSlot{};
  table_used_.clear();
  blocks_ = 0;
  last_block_key_ = -1;
}

void VoxelGrid::find_block(std::int64_t bkey) {
  // Every allocation comes before the state changes, so that an exception (no memory, or the
  // limit below) leaves the grid as it was: clear() then empties it as usual.
  // Grow the table (rarely: only a cloud with more blocks than any before) so that it stays at
  // most half full with one block more.
  if (2 * (static_cast<std::size_t>(blocks_) + 1) > table_.size()) {
    std::size_t cap = table_.empty() ? 256 : table_.size();
    while (2 * (static_cast<std::size_t>(blocks_) + 1) > cap) cap *= 2;
    std::vector<BlockSlot> grown(cap);
    const std::size_t mask = cap - 1;
    std::size_t used = 0;
    for (const BlockSlot& b : table_) {
      if (b.key == -1) continue;
      std::size_t s = grid_slot(b.key, mask);
      while (grown[s].key != -1) s = (s + 1) & mask;
      grown[s] = b;
      table_used_[used++] = static_cast<std::uint32_t>(s);  // as many entries as blocks
    }
    table_.swap(grown);
  }
  const std::size_t mask = table_.size() - 1;
  std::size_t s = grid_slot(bkey, mask);
  while (table_[s].key != -1 && table_[s].key != bkey) s = (s + 1) & mask;
  if (table_[s].key == -1) {
    // Cell entries are numbered in 32 bits: at most 2^32 of them.
    const std::size_t per_block = std::size_t{1} << (3 * shift_);
    if (static_cast<std::size_t>(blocks_) + 1 > (std::size_t{1} << 32) / per_block)
      throw Error("perception: the cloud spans more than " + std::to_string((std::size_t{1} << 32) / per_block) +
                  " voxel blocks of " + std::to_string(per_block) + " voxels");
    const std::size_t cells = (static_cast<std::size_t>(blocks_) + 1) * per_block;
    if (cells_.size() < cells) cells_.resize(cells, 0);
    table_used_.push_back(static_cast<std::uint32_t>(s));  // (a push_back that throws changes nothing)
    table_[s] = {bkey, blocks_++};
  }
  last_block_key_ = bkey;
  last_block_ = table_[s].block;
}

void VoxelGrid::add(const std::uint32_t* X, const std::uint32_t* Y, const std::uint32_t* Z, const double* x,
                    const double* y, const double* z, std::size_t n) {
  // Room for n new voxels (the slot at count_ is written for every point, kept for a new one).
  if (voxels_.size() < count_ + n + 1) {
    const std::size_t cap = std::max(2 * voxels_.size(), count_ + n + 1);
    cell_of_.resize(cap);  // first: the test above reads voxels_ (an exception leaves it short)
    voxels_.resize(cap);
  }
  if (shift_ == 3) add_cells<3>(X, Y, Z, x, y, z, n);
  else add_cells<1>(X, Y, Z, x, y, z, n);
}

template <int kShift>
void VoxelGrid::add_cells(const std::uint32_t* X, const std::uint32_t* Y, const std::uint32_t* Z, const double* x,
                          const double* y, const double* z, std::size_t n) {
  constexpr int kKeyBits = 21 - kShift;  // of a block's index per axis
  constexpr std::uint32_t kLow = (1u << kShift) - 1, kCellsPerBlock = 1u << (3 * kShift);
  Voxel* vox = voxels_.data();
  std::uint32_t* cells = cells_.data();
  std::uint32_t* cell_of = cell_of_.data();
  std::size_t count = count_;
  // Points that follow one another in one cell (a run: a few along an image row) are summed in
  // registers, in their order, and their voxel is written once when the run ends: the same
  // sums, without a load of the voxel that waits on the store of the point before.
  std::uint32_t run_cell = ~0u;  // the run's entry in cells_ (~0: no run yet)
  std::size_t run_voxel = 0;
  double ax = 0, ay = 0, az = 0;
  int an = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t bkey = (static_cast<std::int64_t>(X[i] >> kShift) << (2 * kKeyBits)) |
                              (static_cast<std::int64_t>(Y[i] >> kShift) << kKeyBits) |
                              static_cast<std::int64_t>(Z[i] >> kShift);
    if (bkey != last_block_key_) {
      count_ = count;  // the voxels so far, for clear() should find_block throw
      find_block(bkey);
      cells = cells_.data();  // find_block may have grown it
    }
    const std::uint32_t e =
        last_block_ * kCellsPerBlock + ((X[i] & kLow) | ((Y[i] & kLow) << kShift) | ((Z[i] & kLow) << (2 * kShift)));
    if (e == run_cell) {
      ax += x[i];
      ay += y[i];
      az += z[i];
      ++an;
      continue;
    }
    if (run_cell != ~0u) vox[run_voxel] = {ax, ay, az, an};
    const std::uint32_t old = cells[e];
    if (old == 0) {
      // The first point is the sum as it is (not 0 + p, which turns -0 into +0).
      run_voxel = count;
      cells[e] = static_cast<std::uint32_t>(count + 1);
      cell_of[count] = e;
      ++count;
      ax = x[i];
      ay = y[i];
      az = z[i];
      an = 1;
    } else {
      run_voxel = old - 1;
      const Voxel& v = vox[run_voxel];
      ax = v.x + x[i];
      ay = v.y + y[i];
      az = v.z + z[i];
      an = v.count + 1;
    }
    run_cell = e;
  }
  if (run_cell != ~0u) vox[run_voxel] = {ax, ay, az, an};
  count_ = count;
}

}  // namespace tg::perception
