// Our distances against FCL (libccd GJK and its closed forms) on thousands of random pairs of
// spheres, capsules and boxes: both must agree where the volumes are separated.
#include <gtest/gtest.h>

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/distance.h>

#include <random>

#include "geometry/distance.h"
#include "geometry/volume.h"

namespace tg::geometry {
namespace {

struct Shape {
  std::shared_ptr<fcl::CollisionGeometryd> fcl_geom;
  Volume volume;  // in world, for the pose below
  Pose X;
};

Shape random_shape(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), s(0.05, 0.4);
  const Pose X = make_pose(Vec3(u(rng), u(rng), u(rng)), rpy_to_matrix(3 * u(rng), 1.5 * u(rng), 3 * u(rng)));
  Shape out;
  out.X = X;
  switch (std::uniform_int_distribution<int>(0, 2)(rng)) {
    case 0: {
      const double r = s(rng);
      out.fcl_geom = std::make_shared<fcl::Sphered>(r);
      out.volume = Volume::sphere(X.translation(), r);
      break;
    }
    case 1: {
      const double r = s(rng), len = 2 * s(rng);
      out.fcl_geom = std::make_shared<fcl::Capsuled>(r, len);
      out.volume = Volume::capsule(X * Vec3(0, 0, -len / 2), X * Vec3(0, 0, len / 2), r);
      break;
    }
    default: {
      const Vec3 size(2 * s(rng), 2 * s(rng), 2 * s(rng));
      out.fcl_geom = std::make_shared<fcl::Boxd>(size);
      out.volume = Volume::box(X, size);
      break;
    }
  }
  return out;
}

TEST(FclOracle, RandomSeparatedPairsAgree) {
  std::mt19937 rng(2024);
  fcl::DistanceRequestd request;
  request.enable_nearest_points = true;
  request.gjk_solver_type = fcl::GST_LIBCCD;
  request.distance_tolerance = 1e-10;
  int compared = 0, worst_pair = -1;
  double worst = 0.0;
  for (int k = 0; k < 5000; ++k) {
    Shape a = random_shape(rng), b = random_shape(rng);
    fcl::CollisionObjectd oa(a.fcl_geom, fcl::Transform3d(a.X.matrix())), ob(b.fcl_geom, fcl::Transform3d(b.X.matrix()));
    fcl::DistanceResultd result;
    fcl::distance(&oa, &ob, request, result);
    DistanceInput in;
    in.a = a.volume.points;
    in.b = b.volume.points;
    in.radius_a = a.volume.radius;
    in.radius_b = b.volume.radius;
    const DistanceOutput ours = distance(in);
    ASSERT_TRUE(std::isfinite(ours.distance));
    if (result.min_distance <= 1e-4 || ours.distance <= 1e-4) continue;  // overlapping or touching
    ++compared;
    const double err = std::abs(ours.distance - result.min_distance);
    if (err > worst) {
      worst = err;
      worst_pair = k;
    }
  }
  EXPECT_GT(compared, 2500);
  EXPECT_LT(worst, 1e-6) << "worst pair " << worst_pair;
  RecordProperty("compared_pairs", compared);
}

}  // namespace
}  // namespace tg::geometry
