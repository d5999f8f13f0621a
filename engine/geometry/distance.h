#pragma once
// Signed distance between two KCCD volumes: GJK on the support points with the buffer radii
// applied analytically, EPA when the point hulls overlap (and, where EPA's polytope cannot
// grow on degenerate sets, the exact hull of the Minkowski difference). Plain structs in the
// manner of Box2D's b2DistanceInput/Output, with a warm-start cache reused from the last cycle.
#include <array>
#include <cstdint>
#include <memory>
#include <span>

#include "core/types.h"

namespace tg::geometry {

enum class DistanceStatus : std::uint8_t {
  Separated,      // distance > 0 or touching, from GJK
  Penetrating,    // the volumes overlap; distance < 0 is minus the penetration depth
  Degenerate,     // overlapping with a flat or collinear Minkowski difference: depth from its plane
  MaxIterations,  // the iteration cap was reached; the result is the best found
  EmptyInput,     // a volume had no points: distance is +inf
};
const char* distance_status_name(DistanceStatus s);

struct DistanceInput {
  std::span<const Vec3> a, b;  // support points, both in the same (world) frame
  double radius_a = 0.0, radius_b = 0.0;
  int max_iterations = 64;
};

// The last simplex: pairs of support indices (into a and b). Reuse it for the same pair.
struct DistanceCache {
  std::uint8_t count = 0;
  std::array<std::uint16_t, 4> index_a{}, index_b{};
};

struct DistanceOutput {
  double distance = 0.0;        // signed: < 0 when penetrating
  Vec3 point_a = Vec3::Zero();  // closest (or deepest) point on volume a's surface
  Vec3 point_b = Vec3::Zero();  // on volume b's surface
  Vec3 normal = Vec3::UnitX();  // unit, from a towards b: moving b along it increases distance
  DistanceStatus status = DistanceStatus::Separated;
  int iterations = 0;  // GJK + EPA iterations
};

// `cache` may be null. Never NaN: degenerate input has a defined result. Coordinates must be
// finite and well inside +-1e150 (squared norms overflow near 1e154); the Lua bindings refuse
// anything beyond +-1e9 m.
DistanceOutput distance(const DistanceInput& in, DistanceCache* cache = nullptr);

// Whether the signed distance of `in` is at most `limit`: yes as soon as the simplex's closest
// point is within limit (an upper bound), without refining the distance further or running EPA
// on an overlap (when limit >= -(radius_a + radius_b)); a no runs GJK to convergence, and
// *lower (when given) gets the support plane's distance there, a lower bound of the distance
// within GJK's tolerance of it (Algorithm 1 keeps it for the next pass). The answer is
// distance(in).distance <= limit's except where the two are within GJK's own tolerance.
bool distance_at_most(const DistanceInput& in, double limit, double* lower = nullptr);

// Algorithm 1's question about the points of a set that loses points between questions: is
// point i within r of the convex hull of the others? GJK as in distance_at_most, with the set
// kept by coordinate once instead of copied for every question, and a point asked again
// started from the simplex its last question ended with (when those points are still there):
// the same answers, in fewer iterations.
class HullGapQueries {
 public:
  HullGapQueries();
  ~HullGapQueries();
  HullGapQueries(HullGapQueries&&) noexcept;
  HullGapQueries& operator=(HullGapQueries&&) noexcept;
  void assign(std::span<const Vec3> points);
  void erase(std::size_t i);  // the later points move down by one, as in a vector
  std::size_t size() const;
  // Needs size() >= 2 and r >= 0. With a no, *lower (when given) gets a lower bound of the
  // distance, within GJK's tolerance of it.
  bool covered(std::size_t i, double r, double* lower = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The same between two KCCD volumes (volume.h): a = first's points and radius, b = second's.
struct Volume;
DistanceOutput distance(const Volume& a, const Volume& b, DistanceCache* cache = nullptr);

// Signed distance from a point to a volume's surface (negative inside): closed forms for a
// sphere (one point) and a capsule (two), GJK otherwise.
double point_distance(const Vec3& p, const Volume& v);

}  // namespace tg::geometry
