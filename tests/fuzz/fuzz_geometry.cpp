// Algorithm 1 (fit_volume: hull and KCCD volume) and GJK on point sets made from the bytes:
// each 3 x 16-bit triple is a point in a 2 m cube (some coincident, collinear or coplanar, as
// fuzzing finds them); a fitted volume must cover its points and be finite.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "fuzz_support.h"
#include "geometry/distance.h"
#include "geometry/fit_volume.h"
#include "geometry/hull.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<tg::Vec3> pts;
  for (std::size_t i = 0; i + 6 <= size && pts.size() < 512; i += 6) {
    auto c = [&](std::size_t k) { return (static_cast<int>(data[i + k]) | (static_cast<int>(data[i + k + 1]) << 8)) / 32768.0 - 1.0; };
    pts.emplace_back(c(0), c(2), c(4));
  }
  return tg::fuzz::expect_clear_errors([&] {
    const tg::geometry::FitResult r = tg::geometry::fit_volume(pts);
    const tg::geometry::Volume& v = r.volume;
    if (!std::isfinite(v.radius) || v.radius < 0.0) std::abort();
    for (const tg::Vec3& p : v.points)
      if (!p.allFinite()) std::abort();
    if (v.points.empty()) return;
    // Every cluster point lies inside its volume (GJK distance <= a rounding tolerance).
    for (const tg::Vec3& p : pts) {
      tg::geometry::DistanceInput in;
      in.a = v.points;
      in.radius_a = v.radius;
      in.b = std::span<const tg::Vec3>(&p, 1);
      const double d = tg::geometry::distance(in).distance;
      if (!(d <= 1e-6)) std::abort();
    }
    // Two halves of the set against each other: a finite, symmetric distance.
    const std::size_t h = pts.size() / 2;
    if (h == 0) return;
    tg::geometry::DistanceInput ab;
    ab.a = std::span<const tg::Vec3>(pts.data(), h);
    ab.b = std::span<const tg::Vec3>(pts.data() + h, pts.size() - h);
    tg::geometry::DistanceInput ba;
    ba.a = ab.b;
    ba.b = ab.a;
    const double d1 = tg::geometry::distance(ab).distance, d2 = tg::geometry::distance(ba).distance;
    if (!std::isfinite(d1) || !std::isfinite(d2)) std::abort();
    // Separated: GJK's distance is exact. In contact: EPA's depth, or the Minkowski hull's
    // where EPA cannot finish (two findings of this target, now in its corpus). Both orders
    // agree, and a penetration depth equals the Minkowski hull's computed here with Qhull.
    if (std::abs(d1 - d2) > 1e-6) std::abort();
    if (d1 < -1e-9 && ab.a.size() * ab.b.size() <= 4096) {
      std::vector<tg::Vec3> m;
      for (const tg::Vec3& p : ab.a)
        for (const tg::Vec3& q : ab.b) m.push_back(p - q);
      const tg::geometry::Hull h = tg::geometry::convex_hull(m, tg::geometry::HullMethod::Qhull);
      if (h.kind == tg::geometry::HullKind::Solid) {
        double exact = HUGE_VAL;
        for (const auto& t : h.triangles) {
          const tg::Vec3 n = (m[static_cast<std::size_t>(t[1])] - m[static_cast<std::size_t>(t[0])])
                                 .cross(m[static_cast<std::size_t>(t[2])] - m[static_cast<std::size_t>(t[0])]);
          if (n.norm() > 1e-300) exact = std::min(exact, n.normalized().dot(m[static_cast<std::size_t>(t[0])]));
        }
        if (std::abs(d1 + exact) > 1e-6) std::abort();
      }
    }
  });
}
