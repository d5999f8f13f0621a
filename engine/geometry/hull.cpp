#include "geometry/hull.h"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cstdio>
#include <string>

#include "core/error.h"
#include "geometry/quickhull.h"

namespace tg::geometry {
namespace {

// Relative thickness below which a cluster counts as flat (or thin, or a point).
constexpr double kFlat = 1e-9;

// Extreme points of a 2-D point set, by Andrew's monotone chain, into h (input indices).
void hull_2d(const std::vector<Eigen::Vector2d>& p, std::vector<int>& idx, std::vector<int>& h) {
  idx.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) idx[i] = static_cast<int>(i);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return p[static_cast<std::size_t>(a)].x() < p[static_cast<std::size_t>(b)].x() ||
           (p[static_cast<std::size_t>(a)].x() == p[static_cast<std::size_t>(b)].x() &&
            p[static_cast<std::size_t>(a)].y() < p[static_cast<std::size_t>(b)].y());
  });
  auto cross = [&](int o, int a, int b) {
    const Eigen::Vector2d oa = p[static_cast<std::size_t>(a)] - p[static_cast<std::size_t>(o)];
    const Eigen::Vector2d ob = p[static_cast<std::size_t>(b)] - p[static_cast<std::size_t>(o)];
    return oa.x() * ob.y() - oa.y() * ob.x();
  };
  h.resize(2 * idx.size());
  std::size_t k = 0;
  for (int i : idx) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], i) <= 0.0) --k;
    h[k++] = i;
  }
  for (std::size_t j = idx.size() - 1, t = k + 1; j-- > 0;) {
    const int i = idx[j];
    while (k >= t && cross(h[k - 2], h[k - 1], i) <= 0.0) --k;
    h[k++] = i;
  }
  h.resize(k > 1 ? k - 1 : k);
}

Hull qhull_solid(std::span<const Vec3> points) {
  std::vector<coordT> coords(points.size() * 3);
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int d = 0; d < 3; ++d) coords[3 * i + static_cast<std::size_t>(d)] = points[i][d];
  char* err_text = nullptr;
  std::size_t err_size = 0;
  FILE* err = open_memstream(&err_text, &err_size);
  qhT qh_storage;
  qhT* qh = &qh_storage;
  QHULL_LIB_CHECK
  qh_zero(qh, err);
  char options[] = "qhull Qt";
  const int code = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False, options, nullptr, err);
  Hull h;
  if (code == 0) {
    vertexT* vertex;
    FORALLvertices h.vertices.push_back(qh_pointid(qh, vertex->point));
    facetT* facet;
    FORALLfacets {
      ++h.facets;
      std::array<int, 3> tri{};
      int k = 0;
      vertexT** vertexp;
      FOREACHvertex_(facet->vertices) if (k < 3) tri[static_cast<std::size_t>(k++)] = qh_pointid(qh, vertex->point);
      if (k == 3) h.triangles.push_back(tri);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  std::fclose(err);
  std::string message = err_text ? std::string(err_text, err_size) : std::string();
  std::free(err_text);
  if (code != 0) {
    // First line only: the rest is Qhull's option dump.
    message = message.substr(0, message.find('\n'));
    throw Error("convex hull failed (Qhull code " + std::to_string(code) + "): " + message);
  }
  std::sort(h.vertices.begin(), h.vertices.end());
  // Wind every triangle outward: its normal points away from an interior point.
  Vec3 inside = Vec3::Zero();
  for (int i : h.vertices) inside += points[static_cast<std::size_t>(i)];
  inside /= static_cast<double>(h.vertices.size());
  for (auto& t : h.triangles) {
    const Vec3& a = points[static_cast<std::size_t>(t[0])];
    const Vec3 n = (points[static_cast<std::size_t>(t[1])] - a).cross(points[static_cast<std::size_t>(t[2])] - a);
    if (n.dot(inside - a) > 0.0) std::swap(t[1], t[2]);
  }
  return h;
}

}  // namespace

const char* hull_kind_name(HullKind k) {
  switch (k) {
    case HullKind::Solid: return "solid";
    case HullKind::Planar: return "planar";
    case HullKind::Linear: return "linear";
    case HullKind::Point: return "point";
  }
  return "?";
}

Hull convex_hull(std::span<const Vec3> points, HullMethod method) {
  HullScratch scratch;
  Hull h;
  convex_hull(points, h, scratch, method);
  return h;
}

void convex_hull(std::span<const Vec3> points, Hull& h, HullScratch& scratch, HullMethod method) {
  if (points.empty()) throw Error("convex hull of an empty point set");
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite())
      throw Error("point " + std::to_string(i + 1) + " of " + std::to_string(points.size()) +
                  " has a non-finite coordinate");
  // Principal axes decide the dimension before Qhull sees the points.
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  // The covariance's six entries in scalars (each the same sum of the same products as the
  // outer products it replaces), mirrored.
  double sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  for (const Vec3& p : points) {
    const double dx = p.x() - mean.x(), dy = p.y() - mean.y(), dz = p.z() - mean.z();
    sxx += dx * dx;
    sxy += dx * dy;
    sxz += dx * dz;
    syy += dy * dy;
    syz += dy * dz;
    szz += dz * dz;
  }
  Mat3 cov;
  cov << sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz;
  Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
  const Mat3 axes = eig.eigenvectors();  // ascending eigenvalues: column 2 is the longest axis
  // The points along the axes (axes^T (p - mean), each a dot summed x, y, z as Eigen's).
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::numeric_limits<double>::infinity();
    hi[k] = -lo[k];
  }
  for (const Vec3& p : points) {
    const double dx = p.x() - mean.x(), dy = p.y() - mean.y(), dz = p.z() - mean.z();
    for (int k = 0; k < 3; ++k) {
      const double c = axes(0, k) * dx + axes(1, k) * dy + axes(2, k) * dz;
      lo[k] = std::min(lo[k], c);
      hi[k] = std::max(hi[k], c);
    }
  }
  const Vec3 extent(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  const double size = std::max(extent[2], 1e-300);
  h.facets = 0;
  h.triangles.clear();
  if (extent[2] <= 1e-12 * (1.0 + mean.norm())) {
    h.kind = HullKind::Point;
    h.vertices.assign(1, 0);
    return;
  }
  if (extent[1] <= kFlat * size) {
    h.kind = HullKind::Linear;
    int a = 0, b = 0;
    double amin = std::numeric_limits<double>::infinity(), bmax = -amin;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double t = axes.col(2).dot(points[i] - mean);
      if (t < amin) amin = t, a = static_cast<int>(i);
      if (t > bmax) bmax = t, b = static_cast<int>(i);
    }
    h.vertices.assign({std::min(a, b), std::max(a, b)});
    return;
  }
  if (extent[0] > kFlat * size && points.size() >= 4) {
    if (method == HullMethod::Fast && quickhull(points, h.vertices, h.triangles, scratch.quick)) {
      h.kind = HullKind::Solid;
      h.facets = static_cast<int>(h.triangles.size());
      return;
    }
    try {
      h = qhull_solid(points);
      return;
    } catch (const Error&) {
      // Nearly flat input that Qhull rejects: treat it as planar below.
    }
  }
  h.kind = HullKind::Planar;
  h.facets = 0;
  h.triangles.clear();
  std::vector<Eigen::Vector2d>& p2 = scratch.planar;
  p2.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    p2[i] = Eigen::Vector2d(axes.col(2).dot(points[i] - mean), axes.col(1).dot(points[i] - mean));
  hull_2d(p2, scratch.order, scratch.chain);
  h.vertices.assign(scratch.chain.begin(), scratch.chain.end());
  std::sort(h.vertices.begin(), h.vertices.end());
}

}  // namespace tg::geometry
