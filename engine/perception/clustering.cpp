#include "perception/clustering.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/hash.h"

namespace tg::perception {
namespace {

constexpr std::int64_t kBias = 1 << 20;  // cell coordinates within +-2^20 tolerances

std::int64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) { return ((x + kBias) << 42) | ((y + kBias) << 21) | (z + kBias); }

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
  // Cells of edge tol / sqrt(3): any two points of one cell are within the tolerance, so a
  // cell is connected by itself and union-find runs over cells, not points.
  const double cell = params.tolerance / std::sqrt(3.0) * (1.0 - 1e-12);
  const double inv = 1.0 / cell, tol2 = params.tolerance * params.tolerance;
  keys_.resize(n);
  cell_of_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = points[i];
    if (!p.allFinite()) throw Error("clustering: point " + std::to_string(i) + " has a non-finite coordinate");
    // 21 bits per axis, neighbours included: beyond that a key would wrap onto another cell.
    constexpr double kCells = static_cast<double>(kBias - 2);
    if (!(std::abs(p.x() * inv) < kCells && std::abs(p.y() * inv) < kCells && std::abs(p.z() * inv) < kCells))
      throw Error("clustering: point " + std::to_string(i) + " at (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) +
                  ", " + std::to_string(p.z()) + ") m is beyond +-" + std::to_string(kCells * cell) +
                  " m from the origin, the range of the clustering grid at tolerance " + std::to_string(params.tolerance) + " m");
    keys_[i] = pack(floor_cell(p.x() * inv), floor_cell(p.y() * inv), floor_cell(p.z() * inv));
  }
  // Hash grid: cell index per distinct key (capacity a power of two, at least twice the points).
  std::size_t cap = 64;
  while (cap < 2 * n) cap <<= 1;
  table_keys_.assign(cap, -1);
  table_cells_.resize(cap);
  cell_key_.clear();
  const std::size_t mask = cap - 1;
  auto lookup = [&](std::int64_t key) -> int {
    for (std::size_t s = grid_slot(key, mask);; s = (s + 1) & mask) {
      if (table_keys_[s] == key) return table_cells_[s];
      if (table_keys_[s] == -1) return -1;
    }
  };
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t s = grid_slot(keys_[i], mask);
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
  // Neighbour cells that can hold a point within the tolerance: offsets up to 2 cells on each
  // axis, except (+-2, +-2, +-2) whose nearest points are exactly one tolerance apart; half of
  // them ("after" this cell), the other half sees this cell as theirs.
  static const std::vector<std::array<int, 3>> offsets = [] {
    std::vector<std::array<int, 3>> o;
    for (int dx = -2; dx <= 2; ++dx)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dz = -2; dz <= 2; ++dz) {
          if (std::abs(dx) == 2 && std::abs(dy) == 2 && std::abs(dz) == 2) continue;
          if (dx > 0 || (dx == 0 && (dy > 0 || (dy == 0 && dz > 0)))) o.push_back({dx, dy, dz});
        }
    return o;
  }();
  parent_.resize(cells);
  for (std::size_t c = 0; c < cells; ++c) parent_[c] = static_cast<int>(c);
  for (std::size_t c = 0; c < cells; ++c) {
    const int b0 = cell_start_[c], b1 = cell_start_[c + 1];
    const std::int64_t key = cell_key_[c];
    const std::int64_t cx = (key >> 42) - kBias, cy = ((key >> 21) & ((1 << 21) - 1)) - kBias, cz = (key & ((1 << 21) - 1)) - kBias;
    for (const auto& o : offsets) {
      const int other = lookup(pack(cx + o[0], cy + o[1], cz + o[2]));
      if (other < 0) continue;
      const int ra = find(static_cast<int>(c)), rb = find(other);
      if (ra == rb) continue;
      // Joined when any pair is within the tolerance (first found ends the search).
      const int c0 = cell_start_[static_cast<std::size_t>(other)], c1 = cell_start_[static_cast<std::size_t>(other) + 1];
      bool near = false;
      for (int i = b0; i < b1 && !near; ++i) {
        const Vec3& a = points[static_cast<std::size_t>(cell_points_[static_cast<std::size_t>(i)])];
        for (int j = c0; j < c1; ++j)
          if ((a - points[static_cast<std::size_t>(cell_points_[static_cast<std::size_t>(j)])]).squaredNorm() <= tol2) {
            near = true;
            break;
          }
      }
      if (near) parent_[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
    }
  }
  // Components -> clusters, ordered by their smallest point index.
  root_label_.assign(cells, -1);
  counts_.assign(cells, 0);
  std::vector<int>& first = table_cells_;  // reused: smallest point index per root
  first.assign(cells, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = static_cast<std::size_t>(find(cell_of_[i]));
    ++counts_[r];
    if (first[r] < 0) first[r] = static_cast<int>(i);
  }
  offsets_.assign(1, 0);
  labels_.assign(n, -1);
  dropped_ = {};
  int k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = static_cast<std::size_t>(find(cell_of_[i]));
    if (first[r] != static_cast<int>(i)) continue;  // not the component's first point
    if (counts_[r] < params.min_points) {
      ++dropped_.small_clusters;
      dropped_.small_points += counts_[r];
      continue;
    }
    if (counts_[r] > params.max_points) {
      ++dropped_.large_clusters;
      dropped_.large_points += counts_[r];
      continue;
    }
    root_label_[r] = k++;
    offsets_.push_back(offsets_.back() + counts_[r]);
  }
  indices_.resize(static_cast<std::size_t>(offsets_.back()));
  std::vector<int>& fill = counts_;
  fill.assign(static_cast<std::size_t>(k), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int l = root_label_[static_cast<std::size_t>(find(cell_of_[i]))];
    labels_[i] = l;
    if (l < 0) continue;
    indices_[static_cast<std::size_t>(offsets_[static_cast<std::size_t>(l)] + fill[static_cast<std::size_t>(l)]++)] = static_cast<int>(i);
  }
}

}  // namespace tg::perception
