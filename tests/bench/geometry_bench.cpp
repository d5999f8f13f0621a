// Distance queries and Algorithm 1, side by side with FCL (libccd GJK) and Bullet's GJK on the
// same inputs. Run: build/tests/bench/geometry_bench --benchmark_repetitions=10
//   --benchmark_report_aggregates_only=true
// (benchmark 1.7's DoNotOptimize(T&) may clobber its argument under GCC: results are passed
// to it as const values.)
#include <benchmark/benchmark.h>

#include <BulletCollision/CollisionShapes/btCapsuleShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpa2.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/narrowphase/distance.h>

#include <random>

#include "geometry/distance.h"
#include "geometry/fit_volume.h"
#include "geometry/hull.h"
#include "test_support.h"
#include "world/proximity.h"
#include "world/state.h"

namespace {

using namespace tg;

// A 16-point volume: the hull of points on a 0.2 m blob, and a capsule near it.
struct Pair16 {
  std::vector<Vec3> pts;      // world frame
  Vec3 cap_a, cap_b;          // capsule segment, world frame
  double cap_r = 0.05;
  std::shared_ptr<fcl::Convexd> fcl_convex;
  std::shared_ptr<fcl::Capsuled> fcl_capsule;
  fcl::Transform3d fcl_capsule_pose;
  btConvexHullShape bt_hull;
  btCapsuleShapeZ bt_capsule{0.05, 0.3};
  btTransform bt_capsule_pose;

  explicit Pair16(double gap) {
    std::mt19937 rng(1);
    std::normal_distribution<double> n(0.0, 1.0);
    std::vector<Vec3> cloud;
    for (int i = 0; i < 2000; ++i) {
      Vec3 v(n(rng), n(rng), n(rng));
      cloud.push_back(0.1 * v.normalized());
    }
    // Keep 16 well-spread points: the hull of a sample.
    std::vector<Vec3> sample(cloud.begin(), cloud.begin() + 16);
    pts = sample;
    const geometry::Hull hull = geometry::convex_hull(pts);
    auto verts = std::make_shared<std::vector<fcl::Vector3d>>();
    for (const Vec3& p : pts) verts->push_back(p);
    auto faces = std::make_shared<std::vector<int>>();
    for (const auto& t : hull.triangles) faces->insert(faces->end(), {3, t[0], t[1], t[2]});
    fcl_convex = std::make_shared<fcl::Convexd>(verts, static_cast<int>(hull.triangles.size()), faces);
    // Capsule axis along z, its surface `gap` beyond the blob's extent in +x.
    double reach = 0.0;
    for (const Vec3& p : pts) reach = std::max(reach, p.x());
    const Vec3 c(reach + cap_r + gap, 0.0, 0.0);
    cap_a = c - Vec3(0, 0, 0.15);
    cap_b = c + Vec3(0, 0, 0.15);
    fcl_capsule = std::make_shared<fcl::Capsuled>(cap_r, 0.3);
    fcl_capsule_pose = fcl::Transform3d::Identity();
    fcl_capsule_pose.translation() = c;
    for (const Vec3& p : pts) bt_hull.addPoint(btVector3(p.x(), p.y(), p.z()), false);
    bt_hull.recalcLocalAabb();
    bt_hull.setMargin(0.0);
    bt_capsule_pose.setIdentity();
    bt_capsule_pose.setOrigin(btVector3(c.x(), c.y(), c.z()));
  }
};

void ours(benchmark::State& bs, double gap, bool warm) {
  Pair16 p(gap);
  const Vec3 seg[2] = {p.cap_a, p.cap_b};
  geometry::DistanceInput in;
  in.a = p.pts;
  in.b = seg;
  in.radius_b = p.cap_r;
  geometry::DistanceCache cache;
  double d = 0.0;
  for (auto _ : bs) {
    const double v = geometry::distance(in, warm ? &cache : nullptr).distance;
    benchmark::DoNotOptimize(v);
    d = v;
  }
  bs.SetLabel("distance " + std::to_string(d * 1e3) + " mm");
}

void fcl_peer(benchmark::State& bs, double gap) {
  Pair16 p(gap);
  fcl::CollisionObjectd a(p.fcl_convex, fcl::Transform3d::Identity()), b(p.fcl_capsule, p.fcl_capsule_pose);
  fcl::DistanceRequestd req;
  req.enable_nearest_points = true;
  req.gjk_solver_type = fcl::GST_LIBCCD;
  double d = 0.0;
  for (auto _ : bs) {
    fcl::DistanceResultd res;
    fcl::distance(&a, &b, req, res);
    const double v = res.min_distance;
    benchmark::DoNotOptimize(v);
    d = v;
  }
  bs.SetLabel("distance " + std::to_string(d * 1e3) + " mm");
}

void bullet_peer(benchmark::State& bs, double gap) {
  Pair16 p(gap);
  btTransform id;
  id.setIdentity();
  double d = 0.0;
  for (auto _ : bs) {
    btGjkEpaSolver2::sResults res;
    btGjkEpaSolver2::Distance(&p.bt_hull, id, &p.bt_capsule, p.bt_capsule_pose, btVector3(1, 0, 0), res);
    const double v = res.distance;
    benchmark::DoNotOptimize(v);
    d = v;
  }
  bs.SetLabel("distance " + std::to_string(d * 1e3) + " mm");
}

void BM_Query16VsCapsule_Ours_Separated(benchmark::State& bs) { ours(bs, 0.05, false); }
void BM_Query16VsCapsule_OursWarm_Separated(benchmark::State& bs) { ours(bs, 0.05, true); }
void BM_Query16VsCapsule_FCL_Separated(benchmark::State& bs) { fcl_peer(bs, 0.05); }
void BM_Query16VsCapsule_Bullet_Separated(benchmark::State& bs) { bullet_peer(bs, 0.05); }
void BM_Query16VsCapsule_Ours_NearContact(benchmark::State& bs) { ours(bs, 0.001, false); }
void BM_Query16VsCapsule_OursWarm_NearContact(benchmark::State& bs) { ours(bs, 0.001, true); }
void BM_Query16VsCapsule_FCL_NearContact(benchmark::State& bs) { fcl_peer(bs, 0.001); }
void BM_Query16VsCapsule_Bullet_NearContact(benchmark::State& bs) { bullet_peer(bs, 0.001); }
BENCHMARK(BM_Query16VsCapsule_Ours_Separated);
BENCHMARK(BM_Query16VsCapsule_OursWarm_Separated);
BENCHMARK(BM_Query16VsCapsule_FCL_Separated);
BENCHMARK(BM_Query16VsCapsule_Bullet_Separated);
BENCHMARK(BM_Query16VsCapsule_Ours_NearContact);
BENCHMARK(BM_Query16VsCapsule_OursWarm_NearContact);
BENCHMARK(BM_Query16VsCapsule_FCL_NearContact);
BENCHMARK(BM_Query16VsCapsule_Bullet_NearContact);

// All link volumes of both arms (16 capsules) against 5 obstacle boxes around the table.
struct Cell {
  std::shared_ptr<const world::Model> model = test::dual_arm_model(world::SimMode::Kinematic);
  world::State state{model};
  std::vector<geometry::Volume> obstacles;
  Cell() {
    state.set_q(test::home_q());
    const Vec3 centres[5] = {{0.8, 0.3, 1.1}, {0.9, -0.3, 1.0}, {0.7, 0.0, 1.4}, {1.1, 0.5, 0.9}, {0.6, -0.6, 1.2}};
    for (const Vec3& c : centres)
      obstacles.push_back(geometry::Volume::box(make_pose(c, rpy_to_matrix(0.3, 0.2, 0.1)), Vec3(0.15, 0.2, 0.4), 0.02));
  }
};

void BM_AllLinksVs5Obstacles_Ours(benchmark::State& bs) {
  Cell c;
  world::Proximity prox(c.model);
  std::vector<world::ObstacleDistance> out;
  for (auto _ : bs) {
    prox.update_links(c.state.kinematics());
    prox.nearest_obstacles(c.obstacles, std::numeric_limits<double>::infinity(), out);
    benchmark::DoNotOptimize(out.data());
  }
  bs.counters["pairs_queried_per_call"] =
      static_cast<double>(prox.stats().queries) / static_cast<double>(std::max<int64_t>(1, bs.iterations()));
}

void BM_AllLinksVs5Obstacles_OursEveryPair(benchmark::State& bs) {
  Cell c;
  world::Proximity prox(c.model);
  prox.update_links(c.state.kinematics());
  const auto& vols = prox.world_volumes();
  std::vector<geometry::DistanceCache> caches(vols.size() * c.obstacles.size());
  for (auto _ : bs) {
    prox.update_links(c.state.kinematics());
    double sum = 0.0;
    for (std::size_t v = 0; v < vols.size(); ++v)
      for (std::size_t o = 0; o < c.obstacles.size(); ++o) {
        geometry::DistanceInput in;
        in.a = vols[v].points;
        in.radius_a = vols[v].radius;
        in.b = c.obstacles[o].points;
        in.radius_b = c.obstacles[o].radius;
        sum += geometry::distance(in, &caches[v * c.obstacles.size() + o]).distance;
      }
    const double total = sum;
    benchmark::DoNotOptimize(total);
  }
}

void BM_AllLinksVs5Obstacles_FCL(benchmark::State& bs) {
  Cell c;
  world::Proximity prox(c.model);
  prox.update_links(c.state.kinematics());
  // The same pairs: link capsules and (core) boxes; FCL's box has no buffer radius.
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> links, obs;
  for (const auto& v : prox.world_volumes()) {
    const Vec3 a = v.points[0], b = v.points[1];
    const double len = (b - a).norm();
    Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), (b - a).normalized());
    fcl::Transform3d X = fcl::Transform3d::Identity();
    X.linear() = q.toRotationMatrix();
    X.translation() = 0.5 * (a + b);
    links.push_back(std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Capsuled>(v.radius, len), X));
  }
  for (const auto& o : c.obstacles) {
    fcl::Transform3d X = fcl::Transform3d::Identity();
    X.linear() = rpy_to_matrix(0.3, 0.2, 0.1);
    Vec3 centre = Vec3::Zero();
    for (const Vec3& p : o.points) centre += p / 8.0;
    X.translation() = centre;
    obs.push_back(std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(0.15, 0.2, 0.4), X));
  }
  fcl::DistanceRequestd req;
  req.enable_nearest_points = true;
  for (auto _ : bs) {
    double sum = 0.0;
    for (auto& l : links)
      for (auto& o : obs) {
        fcl::DistanceResultd res;
        fcl::distance(l.get(), o.get(), req, res);
        sum += res.min_distance;
      }
    const double total = sum;
    benchmark::DoNotOptimize(total);
  }
}

BENCHMARK(BM_AllLinksVs5Obstacles_Ours);
BENCHMARK(BM_AllLinksVs5Obstacles_OursEveryPair);
BENCHMARK(BM_AllLinksVs5Obstacles_FCL);

// Algorithm 1 (hull included) on a blob of N points; and on K objects of 1000 points.
std::vector<Vec3> blob(int n, std::uint32_t seed, const Vec3& centre) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i) pts.push_back(centre + Vec3(0.15 * g(rng), 0.1 * g(rng), 0.3 * g(rng)));
  return pts;
}

void BM_Algorithm1_Points(benchmark::State& bs) {
  const auto pts = blob(static_cast<int>(bs.range(0)), 7, Vec3(1, 0, 1));
  geometry::FitResult r;
  for (auto _ : bs) {
    r = geometry::fit_volume(pts);
    const double radius = r.volume.radius;
    benchmark::DoNotOptimize(radius);
  }
  bs.counters["hull_vertices"] = r.hull_vertices;
  bs.counters["support_points"] = static_cast<double>(r.volume.points.size());
  bs.counters["radius_mm"] = r.volume.radius * 1e3;
}
BENCHMARK(BM_Algorithm1_Points)->Arg(100)->Arg(250)->Arg(500)->Arg(1000)->Arg(2000)->Arg(5000);

void BM_HullOnly_Points(benchmark::State& bs) {
  const auto pts = blob(static_cast<int>(bs.range(0)), 7, Vec3(1, 0, 1));
  for (auto _ : bs) benchmark::DoNotOptimize(geometry::convex_hull(pts).facets);
}
BENCHMARK(BM_HullOnly_Points)->Arg(100)->Arg(1000)->Arg(5000);

void BM_HullQhull_Points(benchmark::State& bs) {
  const auto pts = blob(static_cast<int>(bs.range(0)), 7, Vec3(1, 0, 1));
  for (auto _ : bs) benchmark::DoNotOptimize(geometry::convex_hull(pts, geometry::HullMethod::Qhull).facets);
}
BENCHMARK(BM_HullQhull_Points)->Arg(100)->Arg(1000)->Arg(5000);

void BM_Algorithm1_Objects(benchmark::State& bs) {
  std::vector<std::vector<Vec3>> objects;
  for (int k = 0; k < bs.range(0); ++k) objects.push_back(blob(1000, 11 + static_cast<std::uint32_t>(k), Vec3(k, 0, 1)));
  for (auto _ : bs)
    for (const auto& o : objects) benchmark::DoNotOptimize(geometry::fit_volume(o).volume.radius);
}
BENCHMARK(BM_Algorithm1_Objects)->DenseRange(1, 8);

}  // namespace

BENCHMARK_MAIN();
