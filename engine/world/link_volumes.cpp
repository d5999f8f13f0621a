#include "world/link_volumes.h"

namespace tg::world {

geometry::Volume shape_volume(const model::Shape& s, const geometry::FitParams& mesh_fit) {
  const Pose& X = s.X_LS;
  switch (s.kind) {
    case model::ShapeKind::Sphere: return geometry::Volume::sphere(X.translation(), s.radius);
    case model::ShapeKind::Cylinder:
      return geometry::Volume::capsule(X * Vec3(0, 0, -0.5 * s.length), X * Vec3(0, 0, 0.5 * s.length), s.radius);
    case model::ShapeKind::Box: return geometry::Volume::box(X, s.box_size);
    case model::ShapeKind::Mesh: {
      std::vector<Vec3> pts;
      pts.reserve(s.points.size());
      for (const Vec3& p : s.points) pts.push_back(X * p);
      return geometry::fit_volume(pts, mesh_fit).volume;
    }
  }
  return {};
}

}  // namespace tg::world
