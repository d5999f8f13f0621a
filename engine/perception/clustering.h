#pragma once
// Euclidean clustering (the partition PCL's EuclideanClusterExtraction computes: connected
// components of the graph joining points closer than a tolerance), fast: points are binned into
// cells of edge tolerance / sqrt(3) in a hash grid (all points of a cell are connected), and
// union-find over cells compares two neighbouring cells only while they are still apart, stopping
// at the first pair within the tolerance. Buffers are kept between calls (no allocation once they
// have grown).
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.h"

namespace tg::perception {

struct ClusterParams {
  double tolerance = 0.05;  // m: points closer than this are in one cluster
  int min_points = 20;      // smaller clusters are dropped (noise)
  int max_points = 1000000; // larger ones too (PCL's convention)
};

void validate(const ClusterParams& p);

class EuclideanClustering {
 public:
  // Clusters `points`; afterwards cluster k holds the point indices indices()[begin(k), end(k)).
  // Clusters are ordered by their smallest point index; dropped points are in none.
  void run(std::span<const Vec3> points, const ClusterParams& params);

  int cluster_count() const { return static_cast<int>(offsets_.size()) - 1; }
  std::span<const int> cluster(int k) const {
    return {indices_.data() + offsets_[static_cast<std::size_t>(k)],
            static_cast<std::size_t>(offsets_[static_cast<std::size_t>(k) + 1] - offsets_[static_cast<std::size_t>(k)])};
  }
  // Per point: its cluster, or -1 when dropped.
  const std::vector<int>& labels() const { return labels_; }
  // The components the last run dropped: below min_points (noise) and above max_points (a
  // whole object, which the volumes then do not see), and their points.
  struct Dropped {
    int small_clusters = 0, large_clusters = 0;
    long long small_points = 0, large_points = 0;
  };
  const Dropped& dropped() const { return dropped_; }

 private:
  int find(int i);
  std::vector<int> parent_;
  std::vector<std::int64_t> keys_;      // cell key per point
  std::vector<int> cell_of_;            // cell index per point
  std::vector<std::int64_t> table_keys_;  // open-addressing hash: key -> cell
  std::vector<int> table_cells_;
  std::vector<int> cell_start_, cell_points_;  // points of each cell, cell-major
  std::vector<std::int64_t> cell_key_;
  std::vector<int> labels_, indices_, offsets_, root_label_, counts_;
  Dropped dropped_;
};

}  // namespace tg::perception
