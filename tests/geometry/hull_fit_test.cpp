// Qhull hulls and Algorithm 1: the bunny, degenerate clusters, and the coverage guarantee.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "core/error.h"
#include "geometry/distance.h"
#include "geometry/fit_volume.h"
#include "test_support.h"

namespace tg::geometry {
namespace {

// x y z of an ASCII PCD file (the bunny's format).
std::vector<Vec3> read_ascii_pcd(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line) && line.rfind("DATA", 0) != 0) {
  }
  std::vector<Vec3> pts;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    Vec3 p;
    if (s >> p.x() >> p.y() >> p.z()) pts.push_back(p);
  }
  return pts;
}

double covered(const Vec3& p, const Volume& v) {
  DistanceInput in;
  in.a = std::span<const Vec3>(&p, 1);
  in.b = v.points;
  in.radius_b = v.radius;
  return distance(in).distance;
}

using test::error_of;

TEST(Hull, StanfordBunny) {
  TG_REQUIRE_SHARED(path, "pcl-bun0/bun0.pcd");
  const auto pts = read_ascii_pcd(path);
  ASSERT_EQ(pts.size(), 397u);
  for (HullMethod m : {HullMethod::Qhull, HullMethod::Fast}) {
    const Hull h = convex_hull(pts, m);
    EXPECT_EQ(h.kind, HullKind::Solid);
    EXPECT_EQ(h.facets, 206);
    EXPECT_EQ(h.vertices.size(), 105u);
  }
  EXPECT_EQ(convex_hull(pts, HullMethod::Fast).vertices, convex_hull(pts, HullMethod::Qhull).vertices);
}

TEST(Hull, OurQuickhullMatchesQhullOnRandomClouds) {
  std::mt19937 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Vec3> pts;
    const int n = 4 + trial * 10;
    for (int i = 0; i < n; ++i) {
      if (trial % 3 == 0) pts.emplace_back(u(rng), u(rng), u(rng));  // box-like
      else pts.emplace_back(0.2 * g(rng), 0.1 * g(rng), 0.4 * g(rng) + 1.0);  // blob
    }
    const Hull fast = convex_hull(pts, HullMethod::Fast), ref = convex_hull(pts, HullMethod::Qhull);
    ASSERT_EQ(fast.vertices, ref.vertices) << "trial " << trial;
    EXPECT_EQ(fast.facets, ref.facets) << "trial " << trial;
  }
}

TEST(Hull, CubeWithInnerPoints) {
  std::vector<Vec3> pts;
  for (int i = 0; i < 8; ++i) pts.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  pts.emplace_back(0.5, 0.5, 0.5);
  pts.emplace_back(0.2, 0.3, 0.4);
  const Hull h = convex_hull(pts, HullMethod::Qhull);
  EXPECT_EQ(h.vertices, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(h.facets, 12);
  ASSERT_EQ(h.triangles.size(), 12u);
  const Vec3 centre(0.5, 0.5, 0.5);
  for (const auto& t : h.triangles) {
    const Vec3& a = pts[static_cast<std::size_t>(t[0])];
    const Vec3 n = (pts[static_cast<std::size_t>(t[1])] - a).cross(pts[static_cast<std::size_t>(t[2])] - a);
    EXPECT_LT(n.dot(centre - a), 0.0) << "inward triangle";
  }
}

TEST(Hull, DegenerateClustersNeedNoQhull) {
  // Flat: a board seen by one camera.
  std::vector<Vec3> flat;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) flat.emplace_back(0.1 * i, 0.05 * j, 1.0);
  Hull h = convex_hull(flat);
  EXPECT_EQ(h.kind, HullKind::Planar);
  EXPECT_EQ(h.vertices.size(), 4u);
  // Collinear.
  std::vector<Vec3> line = {{0, 0, 0}, {1, 1, 1}, {0.5, 0.5, 0.5}, {2, 2, 2}};
  h = convex_hull(line);
  EXPECT_EQ(h.kind, HullKind::Linear);
  EXPECT_EQ(h.vertices, (std::vector<int>{0, 3}));
  // Duplicates of one point, and fewer than four points.
  h = convex_hull(std::vector<Vec3>(5, Vec3(1, 2, 3)));
  EXPECT_EQ(h.kind, HullKind::Point);
  h = convex_hull(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  EXPECT_EQ(h.kind, HullKind::Planar);
  EXPECT_EQ(h.vertices.size(), 3u);
}

TEST(Hull, NonFiniteAndEmptyInputAreErrors) {
  std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, std::nan(""), 0}, {0, 0, 1}};
  EXPECT_EQ(error_of([&] { convex_hull(pts); }), "point 3 of 4 has a non-finite coordinate");
  EXPECT_EQ(error_of([&] { convex_hull(std::vector<Vec3>{}); }), "convex hull of an empty point set");
  pts[2] = Vec3(0, 1, INFINITY);
  EXPECT_EQ(error_of([&] { fit_volume(pts); }), "volume fit: point 3 of 4 has a non-finite coordinate");
}

TEST(FitVolume, BunnyIsCoveredWithAtMostNmaxPoints) {
  TG_REQUIRE_SHARED(path, "pcl-bun0/bun0.pcd");
  const auto pts = read_ascii_pcd(path);
  FitParams p;
  p.n_max = 16;
  const FitResult r = fit_volume(pts, p);
  EXPECT_LE(r.volume.points.size(), 16u);
  EXPECT_EQ(r.hull_vertices, 105);
  for (const Vec3& q : pts) ASSERT_LE(covered(q, r.volume), 1e-12);
  EXPECT_GT(r.passes, 0);
}

TEST(FitVolume, PropertyEveryPointCoveredAtMostNmax) {
  std::mt19937 rng(21);
  for (int trial = 0; trial < 60; ++trial) {
    std::uniform_int_distribution<int> count(1, 600);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int n = count(rng);
    std::vector<Vec3> pts;
    // Ellipsoid-ish blobs, flat boards and rods.
    const Vec3 scale(0.3 + 0.2 * u(rng), trial % 5 == 0 ? 0.0 : 0.2 + 0.1 * u(rng), trial % 7 == 0 ? 0.0 : 0.5);
    for (int i = 0; i < n; ++i) pts.push_back(Vec3(u(rng), u(rng), u(rng)).cwiseProduct(scale) + Vec3(1, 0, 1));
    FitParams p;
    p.n_max = 4 + trial % 13;
    p.r_step = 0.002 + 0.001 * (trial % 5);
    const FitResult r = fit_volume(pts, p);
    ASSERT_LE(static_cast<int>(r.volume.points.size()), p.n_max) << "trial " << trial;
    for (const Vec3& q : pts) ASSERT_LE(covered(q, r.volume), 1e-9) << "trial " << trial;
  }
}

TEST(FitVolume, FewPointsNeedNoPass) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const FitResult r = fit_volume(pts);
  EXPECT_EQ(r.passes, 0);
  EXPECT_EQ(r.volume.points.size(), 4u);
  EXPECT_DOUBLE_EQ(r.volume.radius, 1e-3);
}

TEST(FitVolume, BadParameters) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}};
  FitParams p;
  p.r_step = 0.0;
  EXPECT_EQ(error_of([&] { fit_volume(pts, p); }), "volume fit: r_step must be a finite number > 0, got 0.000000");
  p = {};
  p.n_max = 0;
  EXPECT_EQ(error_of([&] { fit_volume(pts, p); }), "volume fit: n_max must be at least 1, got 0");
  p = {};
  p.r_init = -1;
  EXPECT_NE(error_of([&] { fit_volume(pts, p); }).find("r_init must be"), std::string::npos);
  EXPECT_EQ(error_of([&] { fit_volume(std::vector<Vec3>{}); }), "volume fit: the cluster has no points");
}

}  // namespace
}  // namespace tg::geometry
