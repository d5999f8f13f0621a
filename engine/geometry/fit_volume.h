#pragma once
// Point cluster -> KCCD volume: Qhull hull, then the paper's Algorithm 1 (section 3.2): start
// with r = r_init, drop every support point that the volume without it still covers, and while
// more than n_max points remain grow r by r_step and repeat. A final check grows r if needed so
// that every input point is covered (dropping points one by one can uncover earlier ones).
#include <span>

#include "geometry/distance.h"
#include "geometry/hull.h"
#include "geometry/volume.h"

namespace tg::geometry {

struct FitParams {
  double r_init = 1e-3;   // m
  double r_step = 5e-3;   // m
  int n_max = 16;         // support points at most
  int max_passes = 10000; // guard against a step too small for the cluster
};

// tg::Error naming the parameter when one is out of range.
void validate(const FitParams& p);

// What a fit found besides its volume.
struct FitStats {
  HullKind hull_kind = HullKind::Solid;
  int hull_vertices = 0;
  int hull_facets = 0;
  int passes = 0;            // removal passes of Algorithm 1
  double coverage_growth = 0.0;  // radius added by the final coverage check
};

struct FitResult : FitStats {
  Volume volume;
};

// Algorithm 1 on a given start volume, covering `cover` (the points the result must contain).
FitResult simplify_volume(std::vector<Vec3> support, std::span<const Vec3> cover, const FitParams& p);

// Hull + Algorithm 1. tg::Error for an empty cluster or non-finite coordinates.
FitResult fit_volume(std::span<const Vec3> cluster, const FitParams& p = {});

// The buffers of fit after fit (the tracker's, frame after frame): with them, and a volume whose
// storage is reused, the two calls below allocate nothing once the buffers have grown (convex_hull
// with HullScratch says where Qhull still does).
struct FitScratch {
  HullScratch hull_scratch;
  Hull hull;
  std::vector<Vec3> support, cover;
  std::vector<double> gap;
  HullGapQueries queries;
};
// The same results, the volume written into `out` (which `support` and `cover` must not be).
FitStats simplify_volume(std::span<const Vec3> support, std::span<const Vec3> cover, const FitParams& p, FitScratch& s,
                         Volume& out);
FitStats fit_volume(std::span<const Vec3> cluster, const FitParams& p, FitScratch& s, Volume& out);

}  // namespace tg::geometry
