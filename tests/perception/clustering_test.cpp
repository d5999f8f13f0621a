// Our Euclidean clustering against PCL's EuclideanClusterExtraction (the reference): same
// partition on random blobs, on surfaces sampled like a depth camera, and on the bunny.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "perception/clustering.h"
#include "test_support.h"

namespace tg {
namespace {

std::vector<std::vector<int>> pcl_clusters(const std::vector<Vec3>& pts, const perception::ClusterParams& p) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (const Vec3& q : pts) cloud->push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())));
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(cloud);
  std::vector<pcl::PointIndices> out;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(p.tolerance);
  ec.setMinClusterSize(p.min_points);
  ec.setMaxClusterSize(p.max_points);
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  ec.extract(out);
  std::vector<std::vector<int>> r;
  for (const auto& c : out) r.emplace_back(c.indices.begin(), c.indices.end());
  return r;
}

// Fraction of points labelled alike, after matching each of our clusters to the PCL cluster
// holding most of its points.
double agreement(const perception::EuclideanClustering& ours, const std::vector<std::vector<int>>& ref, std::size_t n) {
  std::vector<int> ref_label(n, -1);
  for (std::size_t k = 0; k < ref.size(); ++k)
    for (int i : ref[k]) ref_label[static_cast<std::size_t>(i)] = static_cast<int>(k);
  std::size_t alike = 0;
  for (int k = 0; k < ours.cluster_count(); ++k) {
    std::map<int, int> votes;
    for (int i : ours.cluster(k)) ++votes[ref_label[static_cast<std::size_t>(i)]];
    int best = -2, count = 0;
    for (auto [l, c] : votes)
      if (c > count) best = l, count = c;
    if (best >= 0) alike += static_cast<std::size_t>(count);
  }
  for (std::size_t i = 0; i < n; ++i) alike += ours.labels()[i] < 0 && ref_label[i] < 0;
  return static_cast<double>(alike) / static_cast<double>(n);
}

std::vector<Vec3> blobs(int count, int per_blob, double spread, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> centre(-1.5, 1.5);
  std::normal_distribution<double> g(0.0, spread);
  std::vector<Vec3> pts;
  for (int b = 0; b < count; ++b) {
    const Vec3 c(centre(rng), centre(rng), centre(rng));
    for (int i = 0; i < per_blob; ++i) pts.emplace_back(c + Vec3(g(rng), g(rng), g(rng)));
  }
  // Scattered noise points that stay alone.
  std::uniform_real_distribution<double> any(-2.0, 2.0);
  for (int i = 0; i < 50; ++i) pts.emplace_back(any(rng), any(rng), any(rng));
  std::shuffle(pts.begin(), pts.end(), rng);
  return pts;
}

TEST(Clustering, SamePartitionAsPcl) {
  perception::EuclideanClustering ours;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    const std::vector<Vec3> pts = blobs(6, 400, 0.06, seed);
    perception::ClusterParams p;
    p.tolerance = 0.05;
    p.min_points = 10;
    ours.run(pts, p);
    const auto ref = pcl_clusters(pts, p);
    EXPECT_EQ(ours.cluster_count(), static_cast<int>(ref.size())) << "seed " << seed;
    EXPECT_GE(agreement(ours, ref, pts.size()), 0.99) << "seed " << seed;
  }
}

TEST(Clustering, SurfacesLikeADepthCamera) {
  // Two parallel plates 4 cm apart and a rod: with a 3 cm tolerance, three clusters; with 5 cm,
  // the plates join.
  std::vector<Vec3> pts;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      pts.emplace_back(0.01 * i, 0.01 * j, 0.0);
      pts.emplace_back(0.01 * i, 0.01 * j, 0.04);
    }
  for (int k = 0; k < 100; ++k) pts.emplace_back(1.0, 1.0, 0.01 * k);
  perception::EuclideanClustering ours;
  perception::ClusterParams p{0.03, 5, 100000};
  ours.run(pts, p);
  EXPECT_EQ(ours.cluster_count(), 3);
  EXPECT_EQ(static_cast<int>(pcl_clusters(pts, p).size()), 3);
  p.tolerance = 0.05;
  ours.run(pts, p);
  EXPECT_EQ(ours.cluster_count(), 2);
  EXPECT_GE(agreement(ours, pcl_clusters(pts, p), pts.size()), 0.999);
  // Size limits drop clusters as PCL does.
  p.max_points = 5000;
  ours.run(pts, p);
  ASSERT_EQ(ours.cluster_count(), 1);
  EXPECT_EQ(ours.cluster(0).size(), 100u);
  EXPECT_EQ(ours.labels()[0], -1);
}

TEST(Clustering, TheBunnyIsOneCluster) {
  TG_REQUIRE_SHARED(path, "pcl-bun0/bun0.pcd");
  std::ifstream in(path);
  std::string line;
  std::vector<Vec3> pts;
  bool data = false;
  while (std::getline(in, line)) {
    if (data) {
      std::istringstream ss(line);
      Vec3 p;
      if (ss >> p.x() >> p.y() >> p.z()) pts.push_back(p);
    } else if (line.rfind("DATA ascii", 0) == 0) {
      data = true;
    }
  }
  ASSERT_GT(pts.size(), 300u);
  perception::EuclideanClustering ours;
  perception::ClusterParams p{0.01, 5, 100000};
  ours.run(pts, p);
  const auto ref = pcl_clusters(pts, p);
  EXPECT_EQ(ours.cluster_count(), static_cast<int>(ref.size()));
  EXPECT_GE(agreement(ours, ref, pts.size()), 0.99);
}

// Components outside [min_points, max_points] are left out and counted: the small ones as
// noise, the large ones (a whole object without a volume) apart.
TEST(Clustering, ComponentsLeftOutAreCounted) {
  std::vector<Vec3> pts;
  for (int i = 0; i < 30; ++i) pts.emplace_back(0.01 * i, 0, 0);        // 30 points
  for (int i = 0; i < 5; ++i) pts.emplace_back(5 + 0.01 * i, 0, 0);     // 5
  for (int i = 0; i < 300; ++i) pts.emplace_back(10 + 0.01 * i, 0, 0);  // 300
  perception::EuclideanClustering ours;
  ours.run(pts, {0.05, 10, 100});
  EXPECT_EQ(ours.cluster_count(), 1);
  EXPECT_EQ(ours.dropped().small_clusters, 1);
  EXPECT_EQ(ours.dropped().small_points, 5);
  EXPECT_EQ(ours.dropped().large_clusters, 1);
  EXPECT_EQ(ours.dropped().large_points, 300);
  ours.run(pts, {0.05, 1, 1000});
  EXPECT_EQ(ours.cluster_count(), 3);
  EXPECT_EQ(ours.dropped().small_clusters + ours.dropped().large_clusters, 0);
}

TEST(Clustering, BadInputIsAnError) {
  perception::EuclideanClustering ours;
  std::vector<Vec3> pts = {Vec3(0, 0, 0), Vec3(std::nan(""), 0, 0)};
  EXPECT_EQ(test::error_of([&] { ours.run(pts, {}); }), "clustering: point 1 has a non-finite coordinate");
  EXPECT_NE(test::error_of([&] { ours.run({}, {0.0, 1, 10}); }).find("tolerance must be in"), std::string::npos);
  EXPECT_NE(test::error_of([&] { ours.run({}, {0.05, 10, 5}); }).find("min_points <= max_points"), std::string::npos);
  ours.run({}, {});
  EXPECT_EQ(ours.cluster_count(), 0);
  // Keys hold 21 bits per axis (+-30 km at a 5 cm tolerance): beyond that a key would wrap onto
  // another cell, so it is an error; points within it still cluster apart.
  const std::vector<Vec3> far = {Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(100000.0, 0, 0), Vec3(100000.01, 0, 0)};
  const std::string e = test::error_of([&] { ours.run(far, {0.05, 1, 100}); });
  EXPECT_NE(e.find("clustering: point 2 at (100000"), std::string::npos) << e;
  EXPECT_NE(e.find("the range of the clustering grid at tolerance 0.05"), std::string::npos) << e;
  const std::vector<Vec3> near = {Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(1000.0, 0, 0), Vec3(1000.01, 0, 0)};
  ours.run(near, {0.05, 1, 100});
  EXPECT_EQ(ours.cluster_count(), 2);
}

}  // namespace
}  // namespace tg
