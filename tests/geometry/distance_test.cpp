// Distances against closed forms: spheres, capsules, boxes; touching, penetrating, degenerate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "geometry/distance.h"
#include "geometry/hull.h"
#include "geometry/volume.h"

namespace tg::geometry {
namespace {

DistanceOutput dist(const Volume& a, const Volume& b, DistanceCache* cache = nullptr) { return distance(a, b, cache); }

// Closest distance between segments p1-q1 and p2-q2 (Ericson 5.1.9), as an independent oracle.
double segment_distance(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2) {
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.dot(d1), e = d2.dot(d2), f = d2.dot(r);
  double s, t;
  const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
  s = denom > 1e-15 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  t = (b * s + f) / e;
  if (t < 0.0) {
    t = 0.0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1.0) {
    t = 1.0;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return ((p1 + d1 * s) - (p2 + d2 * t)).norm();
}

TEST(Distance, SphereSphere) {
  const auto o = dist(Volume::sphere({0, 0, 0}, 0.5), Volume::sphere({2, 0, 0}, 0.25));
  EXPECT_EQ(o.status, DistanceStatus::Separated);
  EXPECT_NEAR(o.distance, 1.25, 1e-12);
  EXPECT_TRUE(o.point_a.isApprox(Vec3(0.5, 0, 0), 1e-12));
  EXPECT_TRUE(o.point_b.isApprox(Vec3(1.75, 0, 0), 1e-12));
  EXPECT_TRUE(o.normal.isApprox(Vec3(1, 0, 0), 1e-12));
}

TEST(Distance, SphereSpherePenetrating) {
  const auto o = dist(Volume::sphere({0, 0, 0}, 0.5), Volume::sphere({0, 0.6, 0}, 0.5));
  EXPECT_NEAR(o.distance, -0.4, 1e-12);
  EXPECT_TRUE(o.normal.isApprox(Vec3(0, 1, 0), 1e-12));
}

TEST(Distance, ConcentricSpheresHaveADefinedDirection) {
  const auto o = dist(Volume::sphere({1, 1, 1}, 0.5), Volume::sphere({1, 1, 1}, 0.25));
  EXPECT_NEAR(o.distance, -0.75, 1e-12);
  EXPECT_NEAR(o.normal.norm(), 1.0, 1e-12);
  EXPECT_TRUE(o.point_a.allFinite() && o.point_b.allFinite());
}

TEST(Distance, SphereCapsule) {
  const Volume cap = Volume::capsule({-1, 0, 0}, {1, 0, 0}, 0.1);
  // Beside the segment.
  auto o = dist(Volume::sphere({0.3, 1, 0}, 0.2), cap);
  EXPECT_NEAR(o.distance, 0.7, 1e-12);
  EXPECT_TRUE(o.point_b.isApprox(Vec3(0.3, 0.1, 0), 1e-12));
  // Beyond an end: distance to the end point.
  o = dist(Volume::sphere({2, 1, 0}, 0.2), cap);
  EXPECT_NEAR(o.distance, std::sqrt(2.0) - 0.3, 1e-12);
}

TEST(Distance, CapsuleCapsuleParallelCrossingCollinear) {
  // Parallel, offset by 0.5 in y.
  auto o = dist(Volume::capsule({0, 0, 0}, {1, 0, 0}, 0.1), Volume::capsule({0.5, 0.5, 0}, {1.5, 0.5, 0}, 0.1));
  EXPECT_NEAR(o.distance, 0.3, 1e-12);
  // Crossing at right angles, 0.4 apart in z.
  o = dist(Volume::capsule({-1, 0, 0}, {1, 0, 0}, 0.05), Volume::capsule({0, -1, 0.4}, {0, 1, 0.4}, 0.05));
  EXPECT_NEAR(o.distance, 0.3, 1e-12);
  EXPECT_TRUE(o.point_a.isApprox(Vec3(0, 0, 0.05), 1e-12));
  EXPECT_TRUE(o.point_b.isApprox(Vec3(0, 0, 0.35), 1e-12));
  // Collinear with a gap of 0.5.
  o = dist(Volume::capsule({0, 0, 0}, {1, 0, 0}, 0.1), Volume::capsule({1.5, 0, 0}, {3, 0, 0}, 0.1));
  EXPECT_NEAR(o.distance, 0.3, 1e-12);
  // Axes that cross: penetration depth is the sum of the radii, direction across both axes.
  o = dist(Volume::capsule({-1, 0, 0}, {1, 0, 0}, 0.1), Volume::capsule({0, -1, 0}, {0, 1, 0}, 0.2));
  EXPECT_NEAR(o.distance, -0.3, 1e-12);
  EXPECT_NEAR(std::abs(o.normal.z()), 1.0, 1e-9);
  // Collinear and overlapping.
  o = dist(Volume::capsule({0, 0, 0}, {1, 0, 0}, 0.1), Volume::capsule({0.5, 0, 0}, {3, 0, 0}, 0.1));
  EXPECT_NEAR(o.distance, -0.2, 1e-12);
  EXPECT_NEAR(o.normal.x(), 0.0, 1e-9);
}

TEST(Distance, CapsulesAgainstSegmentOracle) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  DistanceCache cache;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 p1(u(rng), u(rng), u(rng)), q1(u(rng), u(rng), u(rng));
    const Vec3 p2(u(rng) + 1.5, u(rng), u(rng)), q2(u(rng) + 1.5, u(rng), u(rng));
    const double expected = segment_distance(p1, q1, p2, q2) - 0.03;
    const auto o = dist(Volume::capsule(p1, q1, 0.01), Volume::capsule(p2, q2, 0.02), k % 2 ? &cache : nullptr);
    if (expected > 1e-9) {
      ASSERT_NEAR(o.distance, expected, 1e-9) << "pair " << k;
      // Witness points are on the surfaces and their gap is the distance.
      EXPECT_NEAR((o.point_b - o.point_a).norm(), o.distance, 1e-9);
    }
  }
}

TEST(Distance, BoxBoxFaceEdgeVertex) {
  const Volume a = Volume::box(Pose::Identity(), Vec3(1, 1, 1));
  // Face to face.
  auto o = dist(a, Volume::box(make_pose(Vec3(2, 0.2, 0.1), Mat3::Identity()), Vec3(1, 1, 1)));
  EXPECT_NEAR(o.distance, 1.0, 1e-12);
  EXPECT_NEAR(o.point_a.x(), 0.5, 1e-12);
  // Edge to face: b rotated 45 deg about z, its vertical edge towards a.
  const double h = std::sqrt(0.5);
  o = dist(a, Volume::box(make_pose(Vec3(1.5 + h, 0, 0), rpy_to_matrix(0, 0, M_PI / 4)), Vec3(1, 1, 1)));
  EXPECT_NEAR(o.distance, 1.0, 1e-12);
  // Vertex to vertex along the diagonal.
  const Vec3 c(2, 2, 2);
  o = dist(a, Volume::box(make_pose(c, Mat3::Identity()), Vec3(1, 1, 1)));
  EXPECT_NEAR(o.distance, std::sqrt(3.0), 1e-12);
  EXPECT_TRUE(o.point_a.isApprox(Vec3(0.5, 0.5, 0.5), 1e-12));
  EXPECT_TRUE(o.point_b.isApprox(Vec3(1.5, 1.5, 1.5), 1e-12));
}

TEST(Distance, BoxBoxPenetrating) {
  const Volume a = Volume::box(Pose::Identity(), Vec3(1, 1, 1));
  const auto o = dist(a, Volume::box(make_pose(Vec3(0.9, 0.05, -0.02), Mat3::Identity()), Vec3(1, 1, 1)));
  EXPECT_EQ(o.status, DistanceStatus::Penetrating);
  EXPECT_NEAR(o.distance, -0.1, 1e-9);
  EXPECT_TRUE(o.normal.isApprox(Vec3(1, 0, 0), 1e-9));
}

TEST(Distance, TouchingIsZero) {
  auto o = dist(Volume::sphere({0, 0, 0}, 0.5), Volume::sphere({1, 0, 0}, 0.5));
  EXPECT_NEAR(o.distance, 0.0, 1e-9);
  const Volume a = Volume::box(Pose::Identity(), Vec3(1, 1, 1));
  o = dist(a, Volume::box(make_pose(Vec3(1, 0.3, 0), Mat3::Identity()), Vec3(1, 1, 1)));
  EXPECT_NEAR(o.distance, 0.0, 1e-9);
}

TEST(Distance, DegenerateInputHasDefinedResults) {
  // Coincident points, collinear and coplanar sets, a single point inside.
  const Volume dup{{Vec3(1, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 0)}, 0.1};
  auto o = dist(dup, Volume::sphere({3, 0, 0}, 0.1));
  EXPECT_NEAR(o.distance, 1.8, 1e-12);
  const Volume line{{Vec3(0, 0, 0), Vec3(0.5, 0, 0), Vec3(1, 0, 0)}, 0.0};
  o = dist(line, Volume::sphere({0.5, 1, 0}, 0.0));
  EXPECT_NEAR(o.distance, 1.0, 1e-12);
  const Volume plane{{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)}, 0.0};
  o = dist(plane, Volume::sphere({0.5, 0.5, 0.3}, 0.0));
  EXPECT_NEAR(o.distance, 0.3, 1e-12);
  o = dist(plane, Volume::sphere({0.5, 0.5, 0.0}, 0.1));  // point in the plane
  EXPECT_NEAR(o.distance, -0.1, 1e-12);
  EXPECT_NEAR(std::abs(o.normal.z()), 1.0, 1e-9);
  // Empty volume.
  o = dist(Volume{}, plane);
  EXPECT_EQ(o.status, DistanceStatus::EmptyInput);
  EXPECT_TRUE(std::isinf(o.distance));
}

TEST(Distance, SignedDistanceIsContinuousThroughAnOverlap) {
  const Volume a = Volume::box(Pose::Identity(), Vec3(0.4, 0.3, 0.2), 0.02);
  Volume b = Volume::box(Pose::Identity(), Vec3(0.2, 0.2, 0.2), 0.03);
  const std::vector<Vec3> base = b.points;
  double last = 0.0;
  for (int k = 0; k <= 400; ++k) {
    const Vec3 shift(-1.0 + 0.005 * k, 0.03, 0.01);
    for (std::size_t i = 0; i < base.size(); ++i) b.points[i] = base[i] + shift;
    const double d = dist(a, b).distance;
    ASSERT_TRUE(std::isfinite(d));
    if (k > 0) {
      EXPECT_LT(std::abs(d - last), 0.0051) << "jump at step " << k;
    }
    last = d;
  }
}

TEST(Distance, WarmStartGivesTheSameAnswerInFewerIterations) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  Volume a, b;
  for (int i = 0; i < 16; ++i) a.points.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 16; ++i) b.points.emplace_back(u(rng) + 1.0, u(rng), u(rng));
  DistanceCache cache;
  int cold = 0, warm = 0;
  for (int k = 0; k < 50; ++k) {
    for (auto& p : b.points) p.y() += 0.001;
    const auto c = dist(a, b);
    const auto w = dist(a, b, &cache);
    EXPECT_NEAR(c.distance, w.distance, 1e-12);
    cold += c.iterations;
    if (k > 0) warm += w.iterations;
  }
  EXPECT_LT(warm, cold);
}

// The penetration depth of two point hulls, independently: Qhull's hull of every difference
// a_i - b_j and the distance from the origin to its nearest face plane.
double minkowski_depth(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  std::vector<Vec3> m;
  for (const Vec3& p : a)
    for (const Vec3& q : b) m.push_back(p - q);
  const Hull h = convex_hull(m, HullMethod::Qhull);
  EXPECT_EQ(h.kind, HullKind::Solid);
  double best = HUGE_VAL;
  for (const auto& t : h.triangles) {
    const Vec3 n = (m[t[1]] - m[t[0]]).cross(m[t[2]] - m[t[0]]).normalized();
    best = std::min(best, n.dot(m[t[0]]));
  }
  return best;
}

// Two fuzzing findings (tests/fuzz/corpus/geometry/epa_*.bin): point sets on a grid that share
// vertices, where EPA's polytope cannot grow (a new face through collinear support points).
// EPA stopped there with its nearest face, a lower bound: depth 0 one way and 0.276 m the
// other, 1.83 mm against 1.95 mm in the second. The depth is now exact in both orders.
TEST(Distance, PenetrationDepthIsExactAndSymmetricOnSharedVertices) {
  auto g = [](int x, int y, int z) { return Vec3(x / 32768.0 - 1.0, y / 32768.0 - 1.0, z / 32768.0 - 1.0); };
  struct Case {
    std::vector<Vec3> a, b;
    double depth;
  };
  const std::vector<Case> cases = {
      {{g(39321, 39321, 39321), g(39321, 39215, 39321), g(39321, 39321, 65535), g(65535, 65535, 65535),
        g(39423, 39321, 39321), g(39321, 39385, 39321)},
       {g(39321, 39321, 39321), g(39321, 39321, 55705), g(39385, 39321, 39321), g(39321, 39216, 39321)},
       0.0019531},
      {{g(39321, 39321, 39321), g(39321, 32769, 12953), g(39321, 23449, 0), g(0, 0, 39168), g(55705, 39321, 39321)},
       {g(39321, 39321, 39321), g(39321, 153, 0), g(39168, 39321, 39321), g(39321, 23449, 0), g(0, 0, 39168)},
       0.275902},
  };
  for (const Case& c : cases) {
    const double exact = minkowski_depth(c.a, c.b);
    EXPECT_NEAR(exact, c.depth, 1e-6);
    DistanceInput ab;
    ab.a = c.a;
    ab.b = c.b;
    DistanceInput ba;
    ba.a = c.b;
    ba.b = c.a;
    const DistanceOutput r1 = distance(ab), r2 = distance(ba);
    EXPECT_EQ(r1.status, DistanceStatus::Penetrating);
    EXPECT_EQ(r2.status, DistanceStatus::Penetrating);
    EXPECT_NEAR(r1.distance, -exact, 1e-9);
    EXPECT_NEAR(r2.distance, -exact, 1e-9);
    // The witness points span the depth along the normal.
    EXPECT_NEAR((r1.point_a - r1.point_b).dot(r1.normal), exact, 1e-6);
  }
}

// Random overlapping clusters (integer grid coordinates, so shared and coplanar points occur):
// GJK+EPA's depth equals the Minkowski hull's in both orders.
TEST(Distance, PenetrationDepthMatchesTheMinkowskiHullOnGridClusters) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> coord(0, 4);
  int compared = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<Vec3> a, b;
    for (int k = 0; k < 6; ++k) a.emplace_back(0.1 * coord(rng), 0.1 * coord(rng), 0.1 * coord(rng));
    for (int k = 0; k < 6; ++k) b.emplace_back(0.1 * coord(rng), 0.1 * coord(rng), 0.1 * coord(rng));
    DistanceInput ab;
    ab.a = a;
    ab.b = b;
    const DistanceOutput r = distance(ab);
    if (r.status != DistanceStatus::Penetrating) continue;
    std::vector<Vec3> m;
    for (const Vec3& p : a)
      for (const Vec3& q : b) m.push_back(p - q);
    if (convex_hull(m, HullMethod::Qhull).kind != HullKind::Solid) continue;
    const double exact = minkowski_depth(a, b);
    DistanceInput ba;
    ba.a = b;
    ba.b = a;
    EXPECT_NEAR(r.distance, -exact, 1e-9) << "trial " << trial;
    EXPECT_NEAR(distance(ba).distance, -exact, 1e-9) << "trial " << trial;
    ++compared;
  }
  EXPECT_GT(compared, 100);
}

// The penetration depth of two boxes by the separating-axis test: the overlap along the 15
// axes (3 face normals each, 9 edge-edge cross products), smallest first; negative when apart.
// Exact for boxes: the minimum translation is along a face normal of their Minkowski sum.
double sat_depth(const Pose& Xa, const Vec3& ha, const Pose& Xb, const Vec3& hb) {
  std::vector<Vec3> axes;
  for (int i = 0; i < 3; ++i) axes.push_back(Xa.linear().col(i));
  for (int i = 0; i < 3; ++i) axes.push_back(Xb.linear().col(i));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const Vec3 c = Xa.linear().col(i).cross(Xb.linear().col(j));
      if (c.norm() > 1e-9) axes.push_back(c.normalized());
    }
  const Vec3 d = Xb.translation() - Xa.translation();
  double depth = HUGE_VAL;
  for (const Vec3& L : axes) {
    double ra = 0.0, rb = 0.0;
    for (int k = 0; k < 3; ++k) {
      ra += ha[k] * std::abs(Xa.linear().col(k).dot(L));
      rb += hb[k] * std::abs(Xb.linear().col(k).dot(L));
    }
    depth = std::min(depth, ra + rb - std::abs(d.dot(L)));
  }
  return depth;
}

// Box against box, thousands of poses in three families: b in a random orientation, b with an
// edge pointing down (45 degrees about a horizontal axis, any yaw), b with a corner pointing
// down; each cut 1 mm to 0.25 m into a's top face and shifted sideways. The depth in both orders
// equals the separating-axis depth; "penetrating" never comes with depth 0.
TEST(Distance, BoxBoxPenetrationMatchesTheSeparatingAxisDepth) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 size_a(1.0, 1.0, 1.0), size_b(0.6, 0.4, 0.5);
  int compared = 0;
  for (int family = 0; family < 3; ++family)
    for (int trial = 0; trial < 1500; ++trial) {
      Pose Xa = Pose::Identity();
      Xa.translation() = Vec3(u(rng), u(rng), u(rng));
      Eigen::Matrix3d R;
      const double yaw = M_PI * u(rng);
      if (family == 0) R = Eigen::AngleAxisd(M_PI * u(rng), Vec3(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
      else if (family == 1) R = Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(M_PI / 4, Vec3::UnitX());
      else R = Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(std::atan(std::sqrt(0.5)), Vec3::UnitY()) *
               Eigen::AngleAxisd(M_PI / 4, Vec3::UnitX());
      Pose Xb = Pose::Identity();
      Xb.linear() = R;
      const Vec3 hb = 0.5 * size_b;
      double low = 0.0;  // the lowest corner of b below its centre
      for (int k = 0; k < 8; ++k) {
        const Vec3 c((k & 1 ? 1 : -1) * hb.x(), (k & 2 ? 1 : -1) * hb.y(), (k & 4 ? 1 : -1) * hb.z());
        low = std::min(low, (R * c).z());
      }
      const double cut = 0.001 + 0.249 * (0.5 + 0.5 * u(rng));
      Xb.translation() = Xa.translation() + Vec3(0.3 * u(rng), 0.3 * u(rng), 0.5 - low - cut);
      const double exact = sat_depth(Xa, 0.5 * size_a, Xb, hb);
      ASSERT_GT(exact, 0.0);
      const Volume a = Volume::box(Xa, size_a), b = Volume::box(Xb, size_b);
      const DistanceOutput ab = dist(a, b), ba = dist(b, a);
      EXPECT_EQ(ab.status, DistanceStatus::Penetrating) << family << "/" << trial;
      EXPECT_NEAR(ab.distance, -exact, 1e-9) << family << "/" << trial;
      EXPECT_NEAR(ba.distance, -exact, 1e-9) << family << "/" << trial;
      ++compared;
    }
  EXPECT_EQ(compared, 4500);
}

// distance_at_most answers as distance() <= limit does, and its lower bound is one: a point
// against clouds of 3 to 200 points (the columns path from 16), sets against sets, radii,
// limits below, at and above the distance, overlaps, and limits below minus the radii (EPA).
TEST(Distance, AtMostAgreesWithTheDistanceAndBoundsItFromBelow) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int yes = 0, no = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int na = trial % 3 == 0 ? 1 + trial % 5 : 1;
    const int nb = 3 + trial % 198;
    std::vector<Vec3> a, b;
    const Vec3 offset(0.6 * u(rng), 0.6 * u(rng), 0.6 * u(rng));
    for (int k = 0; k < na; ++k) a.push_back(offset + 0.1 * Vec3(u(rng), u(rng), u(rng)));
    for (int k = 0; k < nb; ++k) b.push_back(0.3 * Vec3(u(rng), u(rng), u(rng)));
    DistanceInput in;
    in.a = a;
    in.b = b;
    in.radius_a = trial % 4 == 0 ? 0.02 : 0.0;
    in.radius_b = trial % 7 == 0 ? 0.05 : 0.0;
    const double d = distance(in).distance;
    for (const double limit : {d - 0.05, d - 1e-6, d + 1e-6, d + 0.05, -0.2, 0.0, 0.1}) {
      double lower = std::nan("");
      const bool at_most = distance_at_most(in, limit, &lower);
      ASSERT_EQ(at_most, d <= limit) << "trial " << trial << " limit " << limit << " distance " << d;
      if (at_most) {
        ++yes;
      } else {
        ++no;
        EXPECT_LE(lower, d + 1e-12) << "trial " << trial;
        EXPECT_GT(d, limit);
      }
    }
  }
  EXPECT_GT(yes, 5000);
  EXPECT_GT(no, 5000);
  // No points: +inf is at most nothing.
  DistanceInput empty;
  double lower = 0.0;
  EXPECT_FALSE(distance_at_most(empty, 1e300, &lower));
  EXPECT_EQ(lower, std::numeric_limits<double>::infinity());
}

// HullGapQueries answers as distance() from point i to a copy of the others does, as points
// are erased; and its lower bound is one.
TEST(Distance, HullGapQueriesAgreeWithTheDistanceToTheOthersAsPointsGo) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<Vec3> pts;
    const int n = 8 + 5 * trial;
    for (int k = 0; k < n; ++k) pts.push_back(Vec3(0.3 * u(rng), 0.2 * u(rng), 0.5 * u(rng)));
    HullGapQueries q;
    q.assign(pts);
    while (pts.size() > 2) {
      for (std::size_t i = 0; i < pts.size(); ++i) {
        std::vector<Vec3> others;
        for (std::size_t k = 0; k < pts.size(); ++k)
          if (k != i) others.push_back(pts[k]);
        DistanceInput in;
        in.a = std::span<const Vec3>(&pts[i], 1);
        in.b = others;
        const double d = distance(in).distance;
        for (const double r : {0.0, 0.02, std::max(0.0, d - 1e-6), std::max(0.0, d + 1e-6)}) {
          double lower = std::nan("");
          const bool yes = q.covered(i, r, &lower);
          ASSERT_EQ(yes, d <= r) << "trial " << trial << " point " << i << " r " << r << " distance " << d;
          if (!yes) {
            EXPECT_LE(lower, d + 1e-12);
          }
          ++checked;
        }
      }
      const std::size_t gone = static_cast<std::size_t>(rng() % pts.size());
      pts.erase(pts.begin() + static_cast<std::ptrdiff_t>(gone));
      q.erase(gone);
      ASSERT_EQ(q.size(), pts.size());
    }
  }
  EXPECT_GT(checked, 10000);
}

}  // namespace
}  // namespace tg::geometry
