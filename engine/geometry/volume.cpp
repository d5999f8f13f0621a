#include "geometry/volume.h"

namespace tg::geometry {

Volume Volume::box(const Pose& X, const Vec3& size, double r) {
  Volume v;
  set_box(v, X, size, r);
  return v;
}

void set_capsule(Volume& v, const Vec3& a, const Vec3& b, double r) {
  v.points.resize(2);
  v.points[0] = a;
  v.points[1] = b;
  v.radius = r;
}

void set_box(Volume& v, const Pose& X, const Vec3& size, double r) {
  v.radius = r;
  v.points.resize(8);
  const Vec3 h = size * 0.5;
  for (int i = 0; i < 8; ++i)
    v.points[static_cast<std::size_t>(i)] = X * Vec3((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
}

BoundingSphere bounding_sphere(std::span<const Vec3> points, double buffer) {
  BoundingSphere s;
  if (points.empty()) return s;
  // Centre of the axis-aligned box: cheap, and within sqrt(3) of the optimum.
  Vec3 lo = points[0], hi = points[0];
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  s.center = 0.5 * (lo + hi);
  double r2 = 0.0;
  for (const Vec3& p : points) r2 = std::max(r2, (p - s.center).squaredNorm());
  s.radius = std::sqrt(r2) + buffer;
  return s;
}

void transform_points(const Pose& X, std::span<const Vec3> in, std::vector<Vec3>& out) {
  if (out.size() != in.size()) out.resize(in.size());
  const Mat3 R = X.linear();
  const Vec3 t = X.translation();
  for (std::size_t i = 0; i < in.size(); ++i) out[i] = R * in[i] + t;
}

}  // namespace tg::geometry
