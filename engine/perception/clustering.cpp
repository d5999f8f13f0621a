#include "perception/clustering.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace tg::perception {
namespace {

constexpr std::int64_t kBias = 1 << 20;  // cell coordinates within +-2^20 tolerances

std::int64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) { return ((x + kBias) << 42) | ((y + kBias) << 21) | (z + kBias); }

std::size_t slot_of(std::int64_t key, std::size_t mask) {
  std::uint64_t h = static_cast<std::uint64_t>(key) * 0x9E3779B97F4A7C15ull;
  return static_cast<std::size_t>(h >> 20) & mask;
}

}  // namespace

void validate(const ClusterParams& p) {
  if (!(std::isfinite(p.tolerance) && p.tolerance > 1e-4 && p.tolerance < 10.0))
    throw Error("clustering: tolerance must be in (0.0001, 10) m, got " + std::to_string(p.tolerance));
  if (p.min_points < 1 || p.max_points < p.min_points)
    throw Error("clustering: needs 1 <= min_points <= max_points, got " + std::to_string(p.min_points) + " and " +
                std::to_string(p.max_points));
}

int EuclideanClustering::find(int i) {
  while (parent_[static_cast<std::size_t>(i)] != i) {
    parent_[static_cast<std::size_t>(i)] = parent_[static_cast<std::size_t>(parent_[static_cast<std::size_t>(i)])];
    i = parent_[static_cast<std::size_t>(i)];
  }
  return i;
}

void EuclideanClustering::run(std::span<const Vec3> points, const ClusterParams& params) {
  validate(params);
  const std::size_t n = points.size();
  const double inv = 1.0 / params.tolerance, tol2 = params.tolerance * params.tolerance;
  keys_.resize(n);
  cell_of_.resize(n);
  parent_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = points[i];
    if (!p.allFinite()) throw Error("clustering: point " + std::to_string(i) + " has a non-finite coordinate");
    keys_[i] = pack(static_cast<std::int64_t>(std::floor(p.x() * inv)), static_cast<std::int64_t>(std::floor(p.y() * inv)),
                    static_cast<std::int64_t>(std::floor(p.z() * inv)));
    parent_[i] = static_cast<int>(i);
  }
  // Hash grid: cell index per distinct key (capacity a power of two, at least twice the points).
  std::size_t cap = 64;
  while (cap < 2 * n) cap <<= 1;
  table_keys_.assign(cap, -1);
  table_cells_.resize(cap);
  cell_key_.clear();
  const std::size_t mask = cap - 1;
  auto lookup = [&](std::int64_t key) -> int {
    for (std::size_t s = slot_of(key, mask);; s = (s + 1) & mask) {
      if (table_keys_[s] == key) return table_cells_[s];
      if (table_keys_[s] == -1) return -1;
    }
  };
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t s = slot_of(keys_[i], mask);
    while (table_keys_[s] != -1 && table_keys_[s] != keys_[i]) s = (s + 1) & mask;
    if (table_keys_[s] == -1) {
      table_keys_[s] = keys_[i];
      table_cells_[s] = static_cast<int>(cell_key_.size());
      cell_key_.push_back(keys_[i]);
    }
    cell_of_[i] = table_cells_[s];
  }
  // Points of each cell, contiguous.
  const std::size_t cells = cell_key_.size();
  cell_start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++cell_start_[static_cast<std::size_t>(cell_of_[i]) + 1];
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_points_.resize(n);
  counts_.assign(cells, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t c = static_cast<std::size_t>(cell_of_[i]);
    cell_points_[static_cast<std::size_t>(cell_start_[c] + counts_[c]++)] = static_cast<int>(i);
  }
  // Join points closer than the tolerance: within a cell, and with the 13 cells "after" it (the
  // other 13 neighbours see this cell as theirs).
  static const int kOffsets[13][3] = {{1, 0, 0},  {0, 1, 0},  {0, 0, 1},  {1, 1, 0},  {1, -1, 0}, {1, 0, 1},  {1, 0, -1},
                                      {0, 1, 1},  {0, 1, -1}, {1, 1, 1},  {1, 1, -1}, {1, -1, 1}, {1, -1, -1}};
  auto join = [&](int a, int b) {
    const int ra = find(a), rb = find(b);
    if (ra == rb) return;
    if ((points[static_cast<std::size_t>(a)] - points[static_cast<std::size_t>(b)]).squaredNorm() > tol2) return;
    parent_[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
  };
  for (std::size_t c = 0; c < cells; ++c) {
    const int b0 = cell_start_[c], b1 = cell_start_[c + 1];
    for (int i = b0; i < b1; ++i)
      for (int j = i + 1; j < b1; ++j) join(cell_points_[static_cast<std::size_t>(i)], cell_points_[static_cast<std::size_t>(j)]);
    const std::int64_t key = cell_key_[c];
    const std::int64_t cx = (key >> 42) - kBias, cy = ((key >> 21) & ((1 << 21) - 1)) - kBias, cz = (key & ((1 << 21) - 1)) - kBias;
    for (const auto& o : kOffsets) {
      const int other = lookup(pack(cx + o[0], cy + o[1], cz + o[2]));
      if (other < 0) continue;
      const int c0 = cell_start_[static_cast<std::size_t>(other)], c1 = cell_start_[static_cast<std::size_t>(other) + 1];
      for (int i = b0; i < b1; ++i)
        for (int j = c0; j < c1; ++j) join(cell_points_[static_cast<std::size_t>(i)], cell_points_[static_cast<std::size_t>(j)]);
    }
  }
  // Components -> clusters in order of their smallest point (the root is always the smallest).
  root_label_.assign(n, -1);
  counts_.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) ++counts_[static_cast<std::size_t>(find(static_cast<int>(i)))];
  int k = 0;
  offsets_.assign(1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (parent_[i] != static_cast<int>(i)) continue;
    if (counts_[i] < params.min_points || counts_[i] > params.max_points) continue;
    root_label_[i] = k++;
    offsets_.push_back(offsets_.back() + counts_[i]);
  }
  labels_.resize(n);
  indices_.resize(static_cast<std::size_t>(offsets_.back()));
  std::vector<int>& fill = counts_;
  fill.assign(static_cast<std::size_t>(k), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int l = root_label_[static_cast<std::size_t>(find(static_cast<int>(i)))];
    labels_[i] = l;
    if (l < 0) continue;
    indices_[static_cast<std::size_t>(offsets_[static_cast<std::size_t>(l)] + fill[static_cast<std::size_t>(l)]++)] = static_cast<int>(i);
  }
}

}  // namespace tg::perception
