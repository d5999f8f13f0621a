#include "geometry/fit_volume.h"

#include <cmath>
#include <string>

#include "core/error.h"
#include "geometry/distance.h"

namespace tg::geometry {
namespace {

// Signed distance from p to the hull of `points` grown by r (<= 0: covered).
double point_distance(const Vec3& p, std::span<const Vec3> points, double r) {
  DistanceInput in;
  in.a = std::span<const Vec3>(&p, 1);
  in.b = points;
  in.radius_b = r;
  return distance(in).distance;
}

}  // namespace

void validate(const FitParams& p) {
  if (!(std::isfinite(p.r_init) && p.r_init >= 0.0))
    throw Error("volume fit: r_init must be a finite number >= 0, got " + std::to_string(p.r_init));
  if (!(std::isfinite(p.r_step) && p.r_step > 0.0))
    throw Error("volume fit: r_step must be a finite number > 0, got " + std::to_string(p.r_step));
  if (p.n_max < 1) throw Error("volume fit: n_max must be at least 1, got " + std::to_string(p.n_max));
  if (p.max_passes < 1) throw Error("volume fit: max_passes must be at least 1");
}

FitStats simplify_volume(std::span<const Vec3> support, std::span<const Vec3> cover, const FitParams& p, FitScratch& s,
                         Volume& volume) {
  validate(p);
  FitStats out;
  std::vector<Vec3>& pts = volume.points;
  pts.assign(support.begin(), support.end());
  double r = p.r_init;
  double used = p.r_init;  // the radius of the last removal pass
  // gap[i]: a lower bound of the distance from point i to the hull of the others. Removing
  // points only shrinks the hull, so a stored bound stays one: a point whose stored gap exceeds
  // r cannot be covered and needs no query. The decisions are exactly the paper's, in order.
  HullGapQueries& queries = s.queries;  // point i within r of the hull of the others? (GJK stops as soon as it knows)
  queries.assign(pts);
  std::vector<double>& gap = s.gap;
  gap.assign(pts.size(), -1.0);  // -1: not computed yet (always a candidate)
  while (static_cast<int>(pts.size()) > p.n_max) {
    if (out.passes >= p.max_passes)
      throw Error("volume fit: still " + std::to_string(pts.size()) + " points after " + std::to_string(p.max_passes) +
                  " passes (r_step " + std::to_string(p.r_step) + " m is too small for this cluster)");
    ++out.passes;
    used = r;
    for (std::size_t i = 0; i < pts.size() && pts.size() > 1;) {
      if (gap[i] > r) {
        ++i;
        continue;
      }
      if (queries.covered(i, r, &gap[i])) {
        pts.erase(pts.begin() + static_cast<std::ptrdiff_t>(i));
        gap.erase(gap.begin() + static_cast<std::ptrdiff_t>(i));
        queries.erase(i);
      } else {
        ++i;
      }
    }
    r += p.r_step;
  }
  // Every point to cover must be inside: grow the radius by the largest shortfall.
  // Only a positive shortfall counts: the points within (most of them, inside) are decided by
  // GJK's first bound, without the exact distance or EPA.
  double shortfall = 0.0;
  for (const Vec3& q : cover) {
    DistanceInput in;
    in.a = std::span<const Vec3>(&q, 1);
    in.b = pts;
    in.radius_b = used;
    if (!distance_at_most(in, 0.0)) shortfall = std::max(shortfall, point_distance(q, pts, used));
  }
  out.coverage_growth = shortfall > 0.0 ? shortfall + 1e-12 : 0.0;
  volume.radius = used + out.coverage_growth;
  return out;
}

FitResult simplify_volume(std::vector<Vec3> support, std::span<const Vec3> cover, const FitParams& p) {
  FitScratch s;
  FitResult out;
  static_cast<FitStats&>(out) = simplify_volume(support, cover, p, s, out.volume);
  return out;
}

FitStats fit_volume(std::span<const Vec3> cluster, const FitParams& p, FitScratch& s, Volume& volume) {
  validate(p);
  if (cluster.empty()) throw Error("volume fit: the cluster has no points");
  Hull& hull = s.hull;
  try {
    convex_hull(cluster, hull, s.hull_scratch);
  } catch (const Error& e) {
    throw Error(std::string("volume fit: ") + e.what());
  }
  std::vector<Vec3>& support = s.support;
  support.clear();
  for (int i : hull.vertices) support.push_back(cluster[static_cast<std::size_t>(i)]);
  // The hull's vertices span the cluster: covering them covers every point (the start volume
  // is copied, so they stay as they are to be covered).
  FitStats out = simplify_volume(support, support, p, s, volume);
  out.hull_kind = hull.kind;
  out.hull_vertices = static_cast<int>(hull.vertices.size());
  out.hull_facets = hull.facets;
  return out;
}

FitResult fit_volume(std::span<const Vec3> cluster, const FitParams& p) {
  FitScratch s;
  FitResult out;
  static_cast<FitStats&>(out) = fit_volume(cluster, p, s, out.volume);
  return out;
}

}  // namespace tg::geometry
