#pragma once
// The world as the renderer sees it (DESIGN.md: render/ never sees Bullet): the meshes of every
// robot link's visuals, of every prop, of each human's capsules and of the floor, made once per
// Model, and their poses for a State, set once per State revision. Each instance carries a typed
// ObjectId, which is also what the id image shows.
#include <memory>
#include <span>
#include <vector>

#include "render/scene.h"
#include "twin/object_id.h"
#include "world/state.h"

namespace tg::twin {

// A triangle mesh of a shape (visual meshes as loaded; primitives tessellated coarsely, with
// enclosing vertices, so that they never render smaller than the true surface).
render::MeshData shape_mesh(const model::Shape& shape);

// The pose and per-axis scale that turn a unit-length cylinder along z into the core of the
// capsule from a to b (the end spheres sit at a and b).
void capsule_core_pose(const Vec3& a, const Vec3& b, Pose& X_WM, Eigen::Vector3f& scale);

class SceneSnapshot {
 public:
  explicit SceneSnapshot(std::shared_ptr<const world::Model> model);

  const world::Model& model() const { return *model_; }
  // The snapshot at the state's poses (re-posed only when the State's revision changed).
  const render::Snapshot& posed(const world::State& s);
  // The same with the robots, the humans and the listed props moved out of every view: what a
  // camera sees of the empty cell (background frames). The next posed() poses everything again.
  const render::Snapshot& posed_without_movers(const world::State& s, std::span<const int> hidden_props);
  // Per instance, what it is.
  const std::vector<ObjectId>& ids() const { return ids_; }

 private:
  void add(render::MeshData mesh, const Eigen::Vector4d& rgba, const ObjectId& id, int instances = 1);
  std::shared_ptr<const world::Model> model_;
  render::Snapshot snapshot_;
  std::vector<ObjectId> ids_;
  std::vector<Pose> X_LS_;  // per link instance: the visual in its link
  std::size_t links_ = 0, props_ = 0;  // instance counts of each group (links first, then props, humans, boxes, floor)
  std::vector<int> boxes_;             // the human of each carried-box instance
  std::uint64_t posed_revision_ = 0;
};

}  // namespace tg::twin
