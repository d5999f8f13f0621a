#include "twin/snapshot.h"

#include "core/error.h"
#include "world/human.h"

namespace tg::twin {

namespace {
const Vec3 kAway(1e6, 1e6, 1e6);  // out of every view
}

render::MeshData shape_mesh(const model::Shape& s) {
  switch (s.kind) {
    case model::ShapeKind::Box: return render::box_mesh(s.box_size);
    // At sensor resolutions a 10 cm sphere spans a few dozen pixels; on llvmpipe the triangle
    // count is what a frame costs.
    case model::ShapeKind::Cylinder: return render::cylinder_mesh(s.radius, s.length, 16, true);
    case model::ShapeKind::Sphere: return render::sphere_mesh(s.radius, 10, true);
    case model::ShapeKind::Mesh: {
      render::MeshData m;
      for (const Vec3& p : s.points) m.vertices.push_back(p.cast<float>());
      m.normals.assign(m.vertices.size(), Eigen::Vector3f::Zero());
      for (const auto& t : s.triangles) {
        const auto& v = m.vertices;
        const Eigen::Vector3f n = (v[static_cast<std::size_t>(t[1])] - v[static_cast<std::size_t>(t[0])])
                                      .cross(v[static_cast<std::size_t>(t[2])] - v[static_cast<std::size_t>(t[0])]);
        for (int k : t) {
          m.normals[static_cast<std::size_t>(k)] += n;
          m.indices.push_back(static_cast<std::uint32_t>(k));
        }
      }
      for (auto& n : m.normals) n = n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::UnitZ();
      return m;
    }
  }
  return {};
}

void capsule_core_pose(const Vec3& a, const Vec3& b, Pose& X_WM, Eigen::Vector3f& scale) {
  const Vec3 axis = b - a;
  const double len = axis.norm();
  const Mat3 R = len > 1e-9 ? Quat::FromTwoVectors(Vec3::UnitZ(), axis).toRotationMatrix() : Mat3::Identity();
  X_WM = make_pose(0.5 * (a + b), R);
  scale = Eigen::Vector3f(1.0f, 1.0f, static_cast<float>(std::max(len, 1e-6)));
}

void SceneSnapshot::add(render::MeshData mesh, const Eigen::Vector4d& rgba, const ObjectId& id, int instances) {
  snapshot_.meshes.push_back(std::move(mesh));
  for (int k = 0; k < instances; ++k) {
    render::Instance inst;
    inst.mesh = static_cast<int>(snapshot_.meshes.size() - 1);
    inst.color = rgba.head<3>().cast<float>();
    inst.object_id = encode_object(id);
    snapshot_.instances.push_back(inst);
    ids_.push_back(id);
  }
}

SceneSnapshot::SceneSnapshot(std::shared_ptr<const world::Model> model) : model_(std::move(model)) {
  const world::Model& m = *model_;
  for (int li = 0; li < m.tree.link_count(); ++li) {
    const auto& tl = m.tree.link(li);
    const auto& link = m.robots[static_cast<std::size_t>(tl.robot)].robot.links[static_cast<std::size_t>(tl.robot_link)];
    for (const model::Shape& v : link.visuals) {
      if (v.kind == model::ShapeKind::Mesh && v.triangles.empty()) continue;  // not loaded
      add(shape_mesh(v), v.rgba, {ObjectKind::Link, li, -1});
      X_LS_.push_back(v.X_LS);
    }
  }
  links_ = snapshot_.instances.size();
  for (std::size_t p = 0; p < m.props.size(); ++p) {
    add(shape_mesh(world::prop_shape(m.props[p])), m.props[p].rgba, {ObjectKind::Prop, static_cast<int>(p), -1});
    snapshot_.instances.back().fixed = m.props[p].kind == world::PropKind::Static;  // a hint; the renderer checks
  }
  props_ = snapshot_.instances.size() - links_;
  // Humans: per segment one capsule mesh, stretched to the segment's length when posed.
  for (std::size_t h = 0; h < m.humans.size(); ++h)
    for (int seg = 0; seg < world::kHumanSegments; ++seg) {
      const double r = m.humans[h].radius(seg);
      add(render::stretch_capsule_mesh(r, 10, 6), m.humans[h].rgba, {ObjectKind::Human, static_cast<int>(h), seg});
    }
  // Carried boxes: one per human that declares one, away while not carried.
  for (std::size_t h = 0; h < m.humans.size(); ++h)
    if (m.humans[h].has_box()) {
      add(render::box_mesh(m.humans[h].box), m.humans[h].box_rgba,
          {ObjectKind::Human, static_cast<int>(h), world::kHumanBoxSegment});
      boxes_.push_back(static_cast<int>(h));
    }
  if (m.settings.floor) {
    add(render::box_mesh(Vec3(8.0, 8.0, 0.01)), Eigen::Vector4d(0.78, 0.78, 0.76, 1.0), {ObjectKind::Floor, -1, -1});
    snapshot_.instances.back().X_WM.translation() = Vec3(0, 0, -0.005);
    snapshot_.instances.back().fixed = true;
  }
}

const render::Snapshot& SceneSnapshot::posed(const world::State& s) {
  TG_ASSERT(&s.model() == model_.get(), "SceneSnapshot: the state belongs to another model");
  // The cameras of one frame set see the same poses: set them once per State revision.
  if (posed_revision_ == s.revision() && snapshot_.revision == s.revision()) return snapshot_;
  posed_revision_ = s.revision();
  snapshot_.revision = s.revision();
  auto& inst = snapshot_.instances;
  for (std::size_t k = 0; k < links_; ++k) inst[k].X_WM = s.link_pose(ids_[k].index) * X_LS_[k];
  for (std::size_t k = links_; k < links_ + props_; ++k) {
    const int p = ids_[k].index;
    if (s.prop_removed(p)) inst[k].X_WM.translation() = kAway;
    else inst[k].X_WM = s.prop_pose(p);
  }
  std::size_t k = links_ + props_;
  for (int h = 0; h < s.human_count(); ++h) {
    const bool present = s.human_pose(h).present;
    for (int seg = 0; seg < world::kHumanSegments; ++seg, ++k) {
      Vec3 a, b;
      double r;
      s.human_capsule(h, seg, a, b, r);
      Eigen::Vector3f scale;
      capsule_core_pose(a, b, inst[k].X_WM, scale);
      inst[k].stretch = scale.z();
      if (!present) inst[k].X_WM.translation() = kAway;
    }
  }
  for (const int h : boxes_) {
    Vec3 half;
    if (!s.human_box(h, inst[k].X_WM, half)) inst[k].X_WM.translation() = kAway;
    ++k;
  }
  return snapshot_;
}

const render::Snapshot& SceneSnapshot::posed_without_movers(const world::State& s, std::span<const int> hidden_props) {
  posed(s);
  for (std::size_t k = 0; k < snapshot_.instances.size(); ++k) {
    const ObjectId& id = ids_[k];
    bool hide = id.kind == ObjectKind::Link || id.kind == ObjectKind::Human;
    if (id.kind == ObjectKind::Prop)
      for (int p : hidden_props) hide = hide || p == id.index;
    if (hide) snapshot_.instances[k].X_WM.translation() = kAway;
  }
  // Not the State's poses any more: the next posed() and the renderer must not reuse them.
  snapshot_.revision = 0;
  posed_revision_ = 0;
  return snapshot_;
}

}  // namespace tg::twin
