#pragma once
// A KCCD volume (paper section 3.2): the convex hull of a few support points grown by a buffer
// radius in every direction. A sphere is one point plus r, a capsule two points plus r.
#include <span>
#include <vector>

#include "core/types.h"

namespace tg::geometry {

struct Volume {
  std::vector<Vec3> points;  // support points, in the frame the volume is expressed in
  double radius = 0.0;       // buffer radius r >= 0

  static Volume sphere(const Vec3& c, double r) { return {{c}, r}; }
  static Volume capsule(const Vec3& a, const Vec3& b, double r) { return {{a, b}, r}; }
  // The 8 corners of a box with the given full edge lengths, centred at X's origin.
  static Volume box(const Pose& X, const Vec3& size, double r = 0.0);
};

// The same volumes written into v, reusing its points' storage (no allocation once it has
// room): the step loop's way to refresh volumes it keeps.
void set_capsule(Volume& v, const Vec3& a, const Vec3& b, double r);
void set_box(Volume& v, const Pose& X, const Vec3& size, double r = 0.0);

// Centre and radius of a sphere that contains the whole volume (points and buffer).
struct BoundingSphere {
  Vec3 center = Vec3::Zero();
  double radius = 0.0;
};
BoundingSphere bounding_sphere(std::span<const Vec3> points, double buffer);

// Writes X * p for every point into out (resized only when its size differs).
void transform_points(const Pose& X, std::span<const Vec3> in, std::vector<Vec3>& out);

}  // namespace tg::geometry
