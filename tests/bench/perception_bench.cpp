// The perception chain on the demo scene's cell (both arms, a worker reaching over the table),
// the paper's three 320 x 240 cameras with noise: one frame set through background
// subtraction, cloud (voxel 2 cm), self-filter, clustering and tracked volumes; and our
// clustering against PCL's EuclideanClusterExtraction on the same clouds in the same run: the
// chain's voxel cloud, and the full-resolution foreground cloud (voxel off); our convex hull
// against Qhull's on that cloud; and our voxel grid against PCL's VoxelGrid filter (2 cm) on the
// full-resolution cloud.
// Run: build/tests/bench/perception_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/hash.h"
#include "core/heap.h"
#include "geometry/hull.h"
#include "perception/clustering.h"
#include "perception/voxel_grid.h"
#include "script/runtime.h"

namespace {

const char* kScene = R"(
local dual = require("dual_arm")
dual.build{ mode = "kinematic" }
tg.add_human{ name = "worker", xyz = { 1.55, -0.45, 0 }, heading_deg = 180 }
SIM = tg.compile():new_state()
SIM:set_q(dual.home, "left")
SIM:set_q(dual.home, "right")
SIM:human("worker"):reach("right", { 1.0, -0.25, 0.95 }, 1.0)
PERC = tg.perception(SIM, require("cameras").three(), { voxel = VOXEL })
SIM:run(1.2)
function DUMP(path)
  local f = assert(io.open(path, "w"))
  for _, p in ipairs(PERC:cloud()) do f:write(string.format("%.9g %.9g %.9g\n", p[1], p[2], p[3])) end
  f:close()
end
)";

struct Scene {
  std::unique_ptr<tg::script::Runtime> rt;
  explicit Scene(double voxel) {
    tg::configure_heap();
    tg::script::RunOptions o;
    o.root = TWINGUARD_ROOT_DIR;
    rt = std::make_unique<tg::script::Runtime>(o);
    rt->run_string("VOXEL = " + std::to_string(voxel) + "\n" + kScene, "=bench");
  }
};

// The chain's cloud after the self-filter, through a file.
std::vector<tg::Vec3> cloud(double voxel) {
  Scene s(voxel);
  const std::string path = "/tmp/tg_perception_bench_cloud.txt";
  s.rt->run_string("DUMP('" + path + "')", "=dump");
  std::ifstream in(path);
  std::vector<tg::Vec3> pts;
  tg::Vec3 p;
  while (in >> p.x() >> p.y() >> p.z()) pts.push_back(p);
  std::remove(path.c_str());
  return pts;
}

void BM_FrameSetToVolumes(benchmark::State& bs) {
  Scene s(0.02);
  for (auto _ : bs) s.rt->run_string("PERC:update()", "=update");
  // Per-stage means over the run, in ms (the rows of Table 1).
  s.rt->run_string(R"(
local t = PERC:timings()
STAGES = string.format("%.3f %.3f %.3f %.3f %.3f", t.background.mean_ms, t.cloud.mean_ms, t.self_filter.mean_ms,
                       t.clustering.mean_ms, t.volumes.mean_ms)
local st = PERC:stats()
print(string.format("stages (ms): background cloud self_filter clustering volumes = %s; points %d -> %d, clusters %d",
                    STAGES, st.points, st.filtered_points, st.clusters))
)",
                   "=stages");
}

void cluster_ours(benchmark::State& bs, double voxel) {
  const std::vector<tg::Vec3> pts = cloud(voxel);
  tg::perception::EuclideanClustering c;
  const tg::perception::ClusterParams p{voxel > 0 ? 0.15 : 0.05, 20, 1000000};
  for (auto _ : bs) {
    c.run(pts, p);
    benchmark::DoNotOptimize(c.cluster_count());
  }
  bs.counters["points"] = static_cast<double>(pts.size());
  bs.counters["clusters"] = c.cluster_count();
}

void cluster_pcl(benchmark::State& bs, double voxel) {
  const std::vector<tg::Vec3> pts = cloud(voxel);
  pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& q : pts) pc->push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())));
  std::size_t n = 0;
  for (auto _ : bs) {
    // The k-d tree is built per frame, as a new cloud arrives every frame.
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(pc);
    std::vector<pcl::PointIndices> out;
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(voxel > 0 ? 0.15 : 0.05);
    ec.setMinClusterSize(20);
    ec.setMaxClusterSize(1000000);
    ec.setSearchMethod(tree);
    ec.setInputCloud(pc);
    ec.extract(out);
    n = out.size();
    benchmark::DoNotOptimize(n);
  }
  bs.counters["points"] = static_cast<double>(pts.size());
  bs.counters["clusters"] = static_cast<double>(n);
}

// The convex hull of the chain's cloud (the worker, voxel 2 cm, after the self-filter), as a
// track's refit takes it every frame set: the cluster's hull, then the hull of its vertices (with
// the last support points). Voxel centroids of quantized depths: many points near the surface,
// and the second hull has every point on it. Ours against Qhull's.
void hull(benchmark::State& bs, bool of_vertices, tg::geometry::HullMethod method) {
  std::vector<tg::Vec3> pts = cloud(0.02);
  if (of_vertices) {
    const tg::geometry::Hull h = tg::geometry::convex_hull(pts);
    std::vector<tg::Vec3> v;
    for (int i : h.vertices) v.push_back(pts[static_cast<std::size_t>(i)]);
    pts = v;
  }
  std::size_t vertices = 0;
  for (auto _ : bs) {
    const tg::geometry::Hull h = tg::geometry::convex_hull(pts, method);
    vertices = h.vertices.size();
    benchmark::DoNotOptimize(vertices);
  }
  bs.counters["points"] = static_cast<double>(pts.size());
  bs.counters["vertices"] = static_cast<double>(vertices);
}
void BM_HullOfCloud_Ours(benchmark::State& bs) { hull(bs, false, tg::geometry::HullMethod::Fast); }
void BM_HullOfCloud_Qhull(benchmark::State& bs) { hull(bs, false, tg::geometry::HullMethod::Qhull); }
void BM_HullOfItsVertices_Ours(benchmark::State& bs) { hull(bs, true, tg::geometry::HullMethod::Fast); }
void BM_HullOfItsVertices_Qhull(benchmark::State& bs) { hull(bs, true, tg::geometry::HullMethod::Qhull); }

// Voxel downsampling of the full-resolution cloud (the worker after the self-filter, in pixel
// order) at 2 cm: ours (the cells' floors as the chain takes them, then the grid: centroids in
// double, in the order of their first point) against pcl::VoxelGrid (centroids in float, by leaf
// index), each from its own cloud type, the copy into it left out.
void BM_VoxelFullCloud_Ours(benchmark::State& bs) {
  const std::vector<tg::Vec3> pts = cloud(0.0);
  const double inv = 1.0 / 0.02;
  std::vector<std::uint32_t> X(pts.size()), Y(pts.size()), Z(pts.size());
  std::vector<double> x(pts.size()), y(pts.size()), z(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) x[i] = pts[i].x(), y[i] = pts[i].y(), z[i] = pts[i].z();
  tg::perception::VoxelGrid g;
  std::vector<tg::Vec3> out;
  for (auto _ : bs) {
    const auto cell = [inv](double c) { return static_cast<std::uint32_t>(tg::floor_cell(c * inv) + (1 << 20)); };
    for (std::size_t i = 0; i < pts.size(); ++i) X[i] = cell(x[i]), Y[i] = cell(y[i]), Z[i] = cell(z[i]);
    g.clear();
    g.add(X.data(), Y.data(), Z.data(), x.data(), y.data(), z.data(), pts.size());
    out.resize(g.size());
    for (std::size_t k = 0; k < g.size(); ++k) out[k] = tg::Vec3(g[k].x, g[k].y, g[k].z) / g[k].count;
    benchmark::DoNotOptimize(out.data());
  }
  bs.counters["points"] = static_cast<double>(pts.size());
  bs.counters["voxels"] = static_cast<double>(g.size());
}

void BM_VoxelFullCloud_Pcl(benchmark::State& bs) {
  const std::vector<tg::Vec3> pts = cloud(0.0);
  pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& q : pts) pc->push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())));
  pcl::PointCloud<pcl::PointXYZ> out;
  for (auto _ : bs) {
    pcl::VoxelGrid<pcl::PointXYZ> vg;
    vg.setLeafSize(0.02f, 0.02f, 0.02f);
    vg.setInputCloud(pc);
    vg.filter(out);
    benchmark::DoNotOptimize(out.data());
  }
  bs.counters["points"] = static_cast<double>(pts.size());
  bs.counters["voxels"] = static_cast<double>(out.size());
}

void BM_ClusterVoxelCloud_Ours(benchmark::State& bs) { cluster_ours(bs, 0.02); }
void BM_ClusterVoxelCloud_Pcl(benchmark::State& bs) { cluster_pcl(bs, 0.02); }
void BM_ClusterFullCloud_Ours(benchmark::State& bs) { cluster_ours(bs, 0.0); }
void BM_ClusterFullCloud_Pcl(benchmark::State& bs) { cluster_pcl(bs, 0.0); }

}  // namespace

BENCHMARK(BM_FrameSetToVolumes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ClusterVoxelCloud_Ours)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ClusterVoxelCloud_Pcl)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ClusterFullCloud_Ours)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ClusterFullCloud_Pcl)->Unit(benchmark::kMillisecond);

BENCHMARK(BM_VoxelFullCloud_Ours)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_VoxelFullCloud_Pcl)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_HullOfCloud_Ours)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_HullOfCloud_Qhull)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_HullOfItsVertices_Ours)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_HullOfItsVertices_Qhull)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
