#include "world/state.h"

#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/error.h"
#include "core/hash.h"
#include "world/joint_servo.h"

namespace tg::world {
namespace {

// Joint servo of the dynamic mode: position gain (fraction of the error removed per step) and
// the largest lag of the reference behind the joint (rad).
constexpr double kServoGain = 0.2;
constexpr double kMaxLag = 0.05;
// Collision margin of mesh hulls (m), by which Bullet grows them.
constexpr double kHullMargin = 0.001;

btVector3 bt(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
Vec3 eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btQuaternion bt(const Mat3& R) {
  const Quat q(R);
  return {q.x(), q.y(), q.z(), q.w()};
}
btTransform bt(const Pose& X) { return btTransform(bt(Mat3(X.linear())), bt(Vec3(X.translation()))); }
Pose eig(const btTransform& T) {
  const btQuaternion q = T.getRotation();
  return make_pose(eig(T.getOrigin()), Quat(q.w(), q.x(), q.y(), q.z()).toRotationMatrix());
}

// Bullet puts each link's frame at its centre of mass along the principal axes of inertia.
struct MassFrame {
  Pose X_LB = Pose::Identity();  // Bullet frame in the URDF link frame
  double mass = 1e-3;
  Vec3 inertia = Vec3::Constant(1e-6);
};

MassFrame mass_frame(const model::Link& link) {
  MassFrame f;
  if (!link.has_inertial || link.inertial.mass <= 0.0) return f;  // massless: tiny placeholder
  Eigen::SelfAdjointEigenSolver<Mat3> eig_solver(link.inertial.I_I);
  Mat3 R = eig_solver.eigenvectors();
  if (R.determinant() < 0.0) R.col(2) = -R.col(2);
  f.X_LB = link.inertial.X_LI * make_pose(Vec3::Zero(), R);
  f.mass = link.inertial.mass;
  f.inertia = eig_solver.eigenvalues().cwiseMax(1e-9);
  return f;
}

std::unique_ptr<btCollisionShape> make_shape(const model::Shape& s) {
  switch (s.kind) {
    case model::ShapeKind::Box: return std::make_unique<btBoxShape>(bt(Vec3(s.box_size * 0.5)));
    case model::ShapeKind::Cylinder:
      return std::make_unique<btCylinderShapeZ>(btVector3(s.radius, s.radius, s.length * 0.5));
    case model::ShapeKind::Sphere: return std::make_unique<btSphereShape>(s.radius);
    case model::ShapeKind::Mesh: {
      auto hull = std::make_unique<btConvexHullShape>();
      for (const Vec3& p : s.points) hull->addPoint(bt(p), false);
      // Bullet grows a hull by its collision margin (4 cm by default): links would touch 8 cm
      // early, and neighbouring links that the self-collision table checks (clear of each other
      // in the link volumes) would push each other apart for ever. 1 mm keeps contacts stable.
      hull->setMargin(kHullMargin);
      hull->recalcLocalAabb();
      return hull;
    }
  }
  return nullptr;
}

// A link collider that also skips the pairs of its arm that the model's self-collision table
// disables (Bullet itself only skips a link and its parent).
class LinkCollider : public btMultiBodyLinkCollider {
 public:
  LinkCollider(btMultiBody* mb, int mb_link, const Model* model, int tree_link)
      : btMultiBodyLinkCollider(mb, mb_link), model_(model), tree_link_(tree_link) {}
  bool checkCollideWithOverride(const btCollisionObject* co) const override {
    if (!btMultiBodyLinkCollider::checkCollideWithOverride(co)) return false;
    const btMultiBodyLinkCollider* other = btMultiBodyLinkCollider::upcast(co);
    if (!other || other->m_multiBody != m_multiBody) return true;
    return !model_->self_collision_disabled(tree_link_, static_cast<const LinkCollider*>(other)->tree_link_);
  }

 private:
  const Model* model_;
  int tree_link_;
};

}  // namespace

struct State::Physics {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  btMultiBodyDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};

  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBody>> bodies;  // one per robot
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::vector<btMultiBodyJointMotor*> motors;  // per q, owned by constraints
  std::vector<std::unique_ptr<btDefaultMotionState>> motion_states;
  std::vector<std::unique_ptr<btRigidBody>> props;  // per prop, null once removed
  std::unique_ptr<btRigidBody> floor;
  // Human capsules, human-major (h * kHumanSegments + segment).
  struct HumanBody {
    std::unique_ptr<btCapsuleShapeZ> shape;
    std::unique_ptr<btRigidBody> body;
    double length = -1.0;
    bool in_world = false;
  };
  std::vector<HumanBody> human_bodies;
  // Per human, the box it can carry (no body when its spec declares none).
  struct BoxBody {
    std::unique_ptr<btBoxShape> shape;
    std::unique_ptr<btRigidBody> body;
    bool in_world = false;
  };
  std::vector<BoxBody> human_boxes;

  // Per tree link: robot index and multibody link index (-1 = base).
  std::vector<int> link_robot, link_mb;
  std::vector<MassFrame> frames;
  // Per q: robot and multibody link.
  std::vector<int> q_robot, q_mb;
  // Mimic joints: multibody link, the q they follow, position = scale * q + bias.
  struct Mimic {
    int robot, mb_link, q;
    double scale, bias;
    btMultiBodyJointMotor* motor;  // owned by constraints
  };
  std::vector<Mimic> mimics;

  // Bullet's joints (mimic joints following theirs) and collision objects at q, qd.
  void write_joints(const VecX& q, const VecX& qd) {
    for (int qi = 0; qi < q.size(); ++qi) {
      btMultiBody* mb = bodies[static_cast<std::size_t>(q_robot[static_cast<std::size_t>(qi)])].get();
      mb->setJointPos(q_mb[static_cast<std::size_t>(qi)], q[qi]);
      mb->setJointVel(q_mb[static_cast<std::size_t>(qi)], qd[qi]);
    }
    for (const Mimic& mj : mimics) {
      btMultiBody* mb = bodies[static_cast<std::size_t>(mj.robot)].get();
      mb->setJointPos(mj.mb_link, mj.scale * q[mj.q] + mj.bias);
      mb->setJointVel(mj.mb_link, mj.scale * qd[mj.q]);
    }
    for (auto& mb : bodies) mb->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
  }
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;

  btCollisionShape* own(std::unique_ptr<btCollisionShape> s) {
    shapes.push_back(std::move(s));
    return shapes.back().get();
  }

  // All collision shapes of a link in its Bullet frame, or null when it has none.
  btCollisionShape* link_shape(const model::Link& link, const MassFrame& f) {
    if (link.collisions.empty()) return nullptr;
    auto compound = std::make_unique<btCompoundShape>();
    for (const model::Shape& s : link.collisions)
      compound->addChildShape(bt(f.X_LB.inverse() * s.X_LS), own(make_shape(s)));
    return own(std::move(compound));
  }

  ~Physics() {
    for (auto& c : constraints) world.removeMultiBodyConstraint(c.get());
    for (auto& p : props)
      if (p) world.removeRigidBody(p.get());
    if (floor) world.removeRigidBody(floor.get());
    for (auto& h : human_bodies)
      if (h.in_world) world.removeRigidBody(h.body.get());
    for (auto& b : human_boxes)
      if (b.in_world) world.removeRigidBody(b.body.get());
    for (auto& c : colliders) world.removeCollisionObject(c.get());
    for (auto& b : bodies) world.removeMultiBody(b.get());
  }
};

State::State(std::shared_ptr<const Model> model) : model_(std::move(model)), physics_(std::make_unique<Physics>()) {
  TG_ASSERT(model_ != nullptr, "State needs a model");
  const Model& m = *model_;
  Physics& P = *physics_;
  const double dt = m.settings.dt();
  P.world.setGravity(bt(m.settings.gravity));
  const int n = m.dof();
  q_ = VecX::Zero(n);
  qd_ = VecX::Zero(n);
  u_ = VecX::Zero(n);
  kin_.resize(m.tree);
  P.link_robot.assign(static_cast<std::size_t>(m.tree.link_count()), -1);
  P.link_mb.assign(static_cast<std::size_t>(m.tree.link_count()), -1);
  P.frames.resize(static_cast<std::size_t>(m.tree.link_count()));
  P.q_robot.assign(static_cast<std::size_t>(n), -1);
  P.q_mb.assign(static_cast<std::size_t>(n), -1);

  const int static_group = btBroadphaseProxy::StaticFilter;
  const int all = btBroadphaseProxy::AllFilter;
  for (std::size_t r = 0; r < m.robots.size(); ++r) {
    const RobotInstance& inst = m.robots[r];
    const auto& robot = inst.robot;
    const int first = inst.tree_root;
    const int count = static_cast<int>(robot.links.size());
    for (int k = 0; k < count; ++k) {
      const auto& tl = m.tree.link(first + k);
      P.frames[static_cast<std::size_t>(first + k)] = mass_frame(robot.links[static_cast<std::size_t>(tl.robot_link)]);
      P.link_robot[static_cast<std::size_t>(first + k)] = static_cast<int>(r);
      P.link_mb[static_cast<std::size_t>(first + k)] = k - 1;
    }
    const MassFrame& base = P.frames[static_cast<std::size_t>(first)];
    auto mb = std::make_unique<btMultiBody>(count - 1, base.mass, bt(base.inertia), true, false);
    mb->setBaseWorldTransform(bt(inst.X_WB * base.X_LB));
    for (int k = 1; k < count; ++k) {
      const int li = first + k;
      const auto& tl = m.tree.link(li);
      const MassFrame& f = P.frames[static_cast<std::size_t>(li)];
      const MassFrame& pf = P.frames[static_cast<std::size_t>(tl.parent)];
      const int parent_mb = P.link_mb[static_cast<std::size_t>(tl.parent)];
      // Bullet frame of the parent (Bp) and of this link (Bc) at q = 0; joint frame J = link frame.
      const Pose X_BpJ = pf.X_LB.inverse() * tl.X_PJ;
      const Mat3 R_BpBc = X_BpJ.linear() * f.X_LB.linear();
      const btQuaternion rot_parent_to_this = bt(Mat3(R_BpBc.transpose()));
      const btVector3 parent_com_to_pivot = bt(Vec3(X_BpJ.translation()));
      const btVector3 pivot_to_com = bt(Vec3(f.X_LB.linear().transpose() * f.X_LB.translation()));
      const btVector3 axis = bt(Vec3(f.X_LB.linear().transpose() * tl.axis));
      switch (tl.type) {
        case model::JointType::Revolute:
        case model::JointType::Continuous:
          mb->setupRevolute(k - 1, f.mass, bt(f.inertia), parent_mb, rot_parent_to_this, axis, parent_com_to_pivot,
                            pivot_to_com, true);
          break;
        case model::JointType::Prismatic:
          mb->setupPrismatic(k - 1, f.mass, bt(f.inertia), parent_mb, rot_parent_to_this, axis, parent_com_to_pivot,
                             pivot_to_com, true);
          break;
        case model::JointType::Fixed:
          mb->setupFixed(k - 1, f.mass, bt(f.inertia), parent_mb, rot_parent_to_this, parent_com_to_pivot,
                         pivot_to_com, true);
          break;
      }
      if (tl.q_index >= 0 && tl.mimic) {
        P.mimics.push_back({static_cast<int>(r), k - 1, tl.q_index, tl.q_scale, tl.q_bias, nullptr});
      } else if (tl.q_index >= 0) {
        P.q_robot[static_cast<std::size_t>(tl.q_index)] = static_cast<int>(r);
        P.q_mb[static_cast<std::size_t>(tl.q_index)] = k - 1;
      }
    }
    mb->setHasSelfCollision(m.settings.self_collision);
    mb->setLinearDamping(0.0);
    mb->setAngularDamping(0.0);
    mb->finalizeMultiDof();
    P.world.addMultiBody(mb.get());

    // Links with no moving joint between them and the base.
    std::vector<bool> rooted(static_cast<std::size_t>(count), true);
    for (int k = 1; k < count; ++k) {
      const auto& tl = m.tree.link(first + k);
      rooted[static_cast<std::size_t>(k)] = tl.q_index < 0 && rooted[static_cast<std::size_t>(tl.parent - first)];
    }
    for (int k = 0; k < count; ++k) {
      const int li = first + k;
      const auto& tl = m.tree.link(li);
      btCollisionShape* shape = P.link_shape(robot.links[static_cast<std::size_t>(tl.robot_link)],
                                             P.frames[static_cast<std::size_t>(li)]);
      if (!shape) continue;
      auto col = std::make_unique<LinkCollider>(mb.get(), k - 1, &m, li);
      col->setCollisionShape(shape);
      col->setUserIndex(li);
      col->setUserIndex2(0);  // 0 = robot link, 1 = prop, 2 = floor
      // The fixed base, and links fixed to it, are static: they rest on their stand without
      // generating contacts (a link below the first moving joint cannot move).
      if (k == 0) {
        P.world.addCollisionObject(col.get(), static_group, all ^ static_group);
        mb->setBaseCollider(col.get());
      } else if (rooted[static_cast<std::size_t>(k)]) {
        P.world.addCollisionObject(col.get(), static_group, all ^ static_group);
        mb->getLink(k - 1).m_collider = col.get();
      } else {
        P.world.addCollisionObject(col.get(), btBroadphaseProxy::DefaultFilter, all);
        mb->getLink(k - 1).m_collider = col.get();
      }
      P.colliders.push_back(std::move(col));
    }
    P.bodies.push_back(std::move(mb));
  }

  // Velocity motors and limits, one per generalized coordinate.
  P.motors.assign(static_cast<std::size_t>(n), nullptr);
  for (int qi = 0; qi < n; ++qi) {
    btMultiBody* mb = P.bodies[static_cast<std::size_t>(P.q_robot[static_cast<std::size_t>(qi)])].get();
    const int link = P.q_mb[static_cast<std::size_t>(qi)];
    const double effort = std::isfinite(m.effort_max[qi]) ? m.effort_max[qi] : 1e4;
    auto motor = std::make_unique<JointServo>(mb, link, effort * dt);
    P.motors[static_cast<std::size_t>(qi)] = motor.get();
    P.world.addMultiBodyConstraint(motor.get());
    P.constraints.push_back(std::move(motor));
    if (std::isfinite(m.q_lower[qi]) && std::isfinite(m.q_upper[qi])) {
      auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(mb, link, m.q_lower[qi], m.q_upper[qi]);
      P.world.addMultiBodyConstraint(limit.get());
      P.constraints.push_back(std::move(limit));
    }
  }

  // A mimic joint follows its joint through a servo of its own.
  for (Physics::Mimic& mj : P.mimics) {
    btMultiBody* mb = P.bodies[static_cast<std::size_t>(mj.robot)].get();
    const double effort = std::isfinite(m.effort_max[mj.q]) ? m.effort_max[mj.q] : 1e4;
    auto motor = std::make_unique<JointServo>(mb, mj.mb_link, effort * dt);
    mj.motor = motor.get();
    P.world.addMultiBodyConstraint(motor.get());
    P.constraints.push_back(std::move(motor));
  }

  for (std::size_t i = 0; i < m.props.size(); ++i) {
    const PropSpec& p = m.props[i];
    btCollisionShape* shape = P.own(make_shape(prop_shape(p)));
    auto ms = std::make_unique<btDefaultMotionState>(bt(p.X_WP));
    const bool dynamic = p.kind == PropKind::Dynamic;
    btVector3 inertia(0, 0, 0);
    if (dynamic) shape->calculateLocalInertia(p.mass, inertia);
    btRigidBody::btRigidBodyConstructionInfo info(dynamic ? p.mass : 0.0, ms.get(), shape, inertia);
    info.m_friction = 0.6;
    auto body = std::make_unique<btRigidBody>(info);
    body->setUserIndex(static_cast<int>(i));
    body->setUserIndex2(1);
    if (p.kind == PropKind::Kinematic) {
      body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
      body->setActivationState(DISABLE_DEACTIVATION);
    }
    if (dynamic) P.world.addRigidBody(body.get(), btBroadphaseProxy::DefaultFilter, all);
    else P.world.addRigidBody(body.get(), static_group, all ^ static_group);
    P.motion_states.push_back(std::move(ms));
    P.props.push_back(std::move(body));
  }
  if (m.settings.floor) {
    auto shape = P.own(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0));
    btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shape);
    P.floor = std::make_unique<btRigidBody>(info);
    P.floor->setUserIndex(-1);
    P.floor->setUserIndex2(2);
    P.world.addRigidBody(P.floor.get(), static_group, all ^ static_group);
  }
  for (const HumanSpec& spec : m.humans) {
    humans_.emplace_back(spec);
    human_poses_.emplace_back();
    for (int seg = 0; seg < kHumanSegments; ++seg) {
      Physics::HumanBody hb;
      hb.shape = std::make_unique<btCapsuleShapeZ>(spec.radius(seg), 0.1);
      btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, hb.shape.get());
      hb.body = std::make_unique<btRigidBody>(info);
      hb.body->setCollisionFlags(hb.body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
      hb.body->setActivationState(DISABLE_DEACTIVATION);
      hb.body->setUserIndex(static_cast<int>(humans_.size() - 1) * kHumanSegments + seg);
      hb.body->setUserIndex2(3);
      P.human_bodies.push_back(std::move(hb));
    }
    Physics::BoxBody box;
    if (spec.has_box()) {
      box.shape = std::make_unique<btBoxShape>(bt(Vec3(0.5 * spec.box)));
      btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, box.shape.get());
      box.body = std::make_unique<btRigidBody>(info);
      box.body->setCollisionFlags(box.body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
      box.body->setActivationState(DISABLE_DEACTIVATION);
      box.body->setUserIndex(static_cast<int>(humans_.size() - 1));
      box.body->setUserIndex2(4);
    }
    P.human_boxes.push_back(std::move(box));
  }
  set_q(VecX::Zero(n));
  refresh_humans();
}

void State::check_human(int h, const char* what) const {
  if (h < 0 || h >= human_count()) throw Error(std::string(what) + ": no such human");
}

HumanMotion& State::human_motion(int h) {
  check_human(h, "human motion");
  return humans_[static_cast<std::size_t>(h)];
}

const HumanPose& State::human_pose(int h) const {
  check_human(h, "human pose");
  return human_poses_[static_cast<std::size_t>(h)];
}

void State::human_capsule(int h, int segment, Vec3& a, Vec3& b, double& radius) const {
  check_human(h, "human capsule");
  TG_ASSERT(segment >= 0 && segment < kHumanSegments, "human_capsule: segment out of range");
  const HumanSegmentDef& def = human_segments()[static_cast<std::size_t>(segment)];
  const HumanPose& pose = human_poses_[static_cast<std::size_t>(h)];
  a = pose.p_W[static_cast<std::size_t>(def.a)];
  b = pose.p_W[static_cast<std::size_t>(def.b)];
  radius = model_->humans[static_cast<std::size_t>(h)].radius(segment);
}

// Poses every human at the current time and moves its kinematic bodies there (a body whose
// length changed, e.g. when a BVH clip starts, gets a new capsule shape).
void State::refresh_humans() {
  touch();
  Physics& P = *physics_;
  const int filter_all = btBroadphaseProxy::DefaultFilter;
  for (int h = 0; h < human_count(); ++h) {
    HumanPose& pose = human_poses_[static_cast<std::size_t>(h)];
    humans_[static_cast<std::size_t>(h)].pose_at(time_, pose);
    for (int seg = 0; seg < kHumanSegments; ++seg) {
      Physics::HumanBody& hb = P.human_bodies[static_cast<std::size_t>(h * kHumanSegments + seg)];
      if (!pose.present) {
        if (hb.in_world) P.world.removeRigidBody(hb.body.get());
        hb.in_world = false;
        continue;
      }
      Vec3 a, b;
      double r;
      human_capsule(h, seg, a, b, r);
      const Vec3 axis = b - a;
      const double len = axis.norm();
      if (std::abs(len - hb.length) > 1e-4) {
        if (hb.in_world) P.world.removeRigidBody(hb.body.get());
        hb.in_world = false;
        hb.shape = std::make_unique<btCapsuleShapeZ>(r, std::max(len, 1e-4));
        hb.body->setCollisionShape(hb.shape.get());
        hb.length = len;
      }
      const Mat3 R = len > 1e-9 ? Quat::FromTwoVectors(Vec3::UnitZ(), axis).toRotationMatrix() : Mat3::Identity();
      const btTransform T = bt(make_pose(0.5 * (a + b), R));
      hb.body->setWorldTransform(T);
      hb.body->setInterpolationWorldTransform(T);
      if (!hb.in_world) {
        // Humans meet arms and dynamic props; static props and each other need no contacts.
        P.world.addRigidBody(hb.body.get(), btBroadphaseProxy::KinematicFilter, filter_all);
        hb.in_world = true;
      }
    }
    Physics::BoxBody& box = P.human_boxes[static_cast<std::size_t>(h)];
    if (!box.body) continue;
    if (!pose.present || !pose.carrying) {
      if (box.in_world) P.world.removeRigidBody(box.body.get());
      box.in_world = false;
      continue;
    }
    const btTransform T = bt(pose.X_WB);
    box.body->setWorldTransform(T);
    box.body->setInterpolationWorldTransform(T);
    if (!box.in_world) {
      P.world.addRigidBody(box.body.get(), btBroadphaseProxy::KinematicFilter, filter_all);
      box.in_world = true;
    }
  }
}

bool State::human_box(int h, Pose& X_WB, Vec3& half) const {
  check_human(h, "human box");
  const HumanPose& pose = human_poses_[static_cast<std::size_t>(h)];
  const HumanSpec& spec = model_->humans[static_cast<std::size_t>(h)];
  half = 0.5 * spec.box;
  X_WB = pose.X_WB;
  return pose.present && pose.carrying && spec.has_box();
}

State::~State() = default;

void State::touch() {
  static std::atomic<std::uint64_t> counter{0};
  revision_ = ++counter;
}

void State::set_q(const VecX& q) {
  TG_ASSERT(q.size() == model_->dof(), "set_q: wrong size");
  const Model& m = *model_;
  for (int i = 0; i < q.size(); ++i) {
    const double v = std::isfinite(q[i]) ? q[i] : 0.0;
    q_[i] = std::clamp(v, m.q_lower[i], m.q_upper[i]);
  }
  qd_.setZero();
  q_ref_ = q_;
  physics_->write_joints(q_, qd_);
  physics_stale_ = false;
  forward_kinematics(m.tree, q_, kin_);
  touch();
}

void State::command(const VecX& u) {
  TG_ASSERT(u.size() == model_->dof(), "command: wrong size");
  const Model& m = *model_;
  double scale = 1.0;
  for (int i = 0; i < u.size(); ++i) {
    if (!std::isfinite(u[i])) {
      ++warnings_.non_finite_command;
      u_[i] = 0.0;
      continue;
    }
    u_[i] = u[i];
    const double a = std::abs(u[i]);
    // A command already at the limit (up to rounding) is not a violation.
    if (a > m.qd_max[i] * (1.0 + 1e-12)) scale = std::min(scale, m.qd_max[i] / a);
  }
  if (scale < 1.0) {
    ++warnings_.velocity_clamped;
    u_ *= scale;
  }
}

void State::step() {
  ScopedStage stage(timings_, Stage::Act);
  const Model& m = *model_;
  Physics& P = *physics_;
  const double dt = m.settings.dt();
  // Dynamic mode: the servo's reference clamped at a position limit with the command pointing
  // past it (the servo then feeds nothing forward past the limit, and a joint there is held by
  // the limit, not pushed).
  auto commanded_past_limit = [&](int qi) {
    return (u_[qi] > 0.0 && q_ref_[qi] >= m.q_upper[qi]) || (u_[qi] < 0.0 && q_ref_[qi] <= m.q_lower[qi]);
  };
  if (m.settings.mode == SimMode::Kinematic) {
    // Ideal velocity tracking: integrate the command exactly and stop at the limits.
    for (int i = 0; i < q_.size(); ++i) {
      const double next = std::clamp(q_[i] + u_[i] * dt, m.q_lower[i], m.q_upper[i]);
      qd_[i] = (next - q_[i]) / dt;
      q_[i] = next;
    }
    // Bullet's copy of the joints is refreshed only when something reads it (contacts).
    physics_stale_ = true;
  } else {
    // Like the arm's own joint servo under FRI: track the integral of the velocity command
    // as a position reference (no sag under gravity), the command itself as feed-forward.
    // The reference stays within kMaxLag of the joint, so a blocked arm does not wind it up.
    for (int qi = 0; qi < u_.size(); ++qi) {
      const double lead = q_ref_[qi] + u_[qi] * dt;
      q_ref_[qi] = std::clamp(std::clamp(lead, q_[qi] - kMaxLag, q_[qi] + kMaxLag), m.q_lower[qi], m.q_upper[qi]);
      btMultiBodyJointMotor* motor = P.motors[static_cast<std::size_t>(qi)];
      motor->setPositionTarget(q_ref_[qi], kServoGain);
      // No feed-forward past a limit (the joint overshot it by its speed's worth otherwise).
      motor->setVelocityTarget(commanded_past_limit(qi) ? 0.0 : u_[qi], 1.0);
    }
    for (const Physics::Mimic& mj : P.mimics) {
      mj.motor->setPositionTarget(mj.scale * q_ref_[mj.q] + mj.bias, kServoGain);
      mj.motor->setVelocityTarget(mj.scale * u_[mj.q], 1.0);
    }
    P.world.stepSimulation(dt, 0, dt);
    read_back();
  }
  // Physics faults on the joints (kinematic mode tracks its commands exactly: none there).
  if (m.settings.mode != SimMode::Kinematic) {
    bool over = false, pushed = false;
    for (int qi = 0; qi < q_.size(); ++qi) {
      const double ratio = std::abs(qd_[qi]) / m.qd_max[qi];
      warnings_.overspeed_max_ratio = std::max(warnings_.overspeed_max_ratio, ratio);
      over = over || ratio > Warnings::kOverspeedFactor;
      // A joint held at its position limit while its command points past it is stopped by the
      // limit, as kinematic mode stops it, not pushed off its command by a contact: its servo's
      // reference is clamped at the limit and the joint is there (within 2 mrad; a joint held
      // short of its limit by a contact, its reference running up to it, is pushed).
      constexpr double kAtLimit = 2e-3;
      const bool at_limit = commanded_past_limit(qi) && (u_[qi] > 0.0 ? q_[qi] >= m.q_upper[qi] - kAtLimit
                                                                      : q_[qi] <= m.q_lower[qi] + kAtLimit);
      pushed = pushed || (!at_limit && std::abs(qd_[qi] - u_[qi]) > Warnings::kPushedFraction * m.qd_max[qi]);
    }
    warnings_.joint_overspeed += over ? 1 : 0;
    warnings_.joint_pushed += pushed ? 1 : 0;
  }
  time_ += dt;
  ++steps_;
  forward_kinematics(m.tree, q_, kin_);
  if (!humans_.empty()) refresh_humans();
  touch();
}

void State::read_back() {
  Physics& P = *physics_;
  bool finite = true;
  for (int qi = 0; qi < q_.size(); ++qi) {
    const btMultiBody* mb = P.bodies[static_cast<std::size_t>(P.q_robot[static_cast<std::size_t>(qi)])].get();
    q_[qi] = mb->getJointPos(P.q_mb[static_cast<std::size_t>(qi)]);
    qd_[qi] = mb->getJointVel(P.q_mb[static_cast<std::size_t>(qi)]);
    finite = finite && std::isfinite(q_[qi]) && std::isfinite(qd_[qi]);
  }
  if (!finite) {
    // Keep the run alive and say so: a tuning episode reads this counter and scores 0.
    ++warnings_.non_finite_state;
    set_q(VecX::Zero(q_.size()));
  }
}

void State::jacobian(int tree_link, const Vec3& p_W, Mat6X& J_W) const {
  if (J_W.cols() != model_->dof()) J_W.resize(6, model_->dof());
  model::point_jacobian(model_->tree, kin_, tree_link, p_W, J_W);
}

Pose State::physics_link_pose(int tree_link) {
  sync_physics();
  const Physics& P = *physics_;
  const std::size_t li = static_cast<std::size_t>(tree_link);
  const btMultiBody* mb = P.bodies[static_cast<std::size_t>(P.link_robot[li])].get();
  const int k = P.link_mb[li];
  // The collider's transform is what collision detection uses; links without one are posed
  // from the multibody's own forward kinematics.
  const btCollisionObject* col = k < 0 ? mb->getBaseCollider() : mb->getLink(k).m_collider;
  btTransform T;
  if (col) {
    T = col->getWorldTransform();
  } else if (k < 0) {
    T = mb->getBaseWorldTransform();
  } else {
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    const_cast<btMultiBody*>(mb)->forwardKinematics(scratch_q, scratch_m);
    T = mb->getLink(k).m_cachedWorldTransform;
  }
  return eig(T) * P.frames[li].X_LB.inverse();
}

void State::check_prop(int prop, const char* what) const {
  if (prop < 0 || prop >= static_cast<int>(model_->props.size())) throw Error(std::string(what) + ": no such prop");
  if (!physics_->props[static_cast<std::size_t>(prop)])
    throw Error(std::string(what) + ": prop '" + model_->props[static_cast<std::size_t>(prop)].name + "' was removed");
}

bool State::prop_removed(int prop) const {
  return prop >= 0 && prop < static_cast<int>(physics_->props.size()) && !physics_->props[static_cast<std::size_t>(prop)];
}

Pose State::prop_pose(int prop) const {
  check_prop(prop, "prop pose");
  return eig(physics_->props[static_cast<std::size_t>(prop)]->getWorldTransform());
}

void State::set_prop_pose(int prop, const Pose& X_WP) {
  check_prop(prop, "set prop pose");
  const PropSpec& spec = model_->props[static_cast<std::size_t>(prop)];
  if (spec.kind == PropKind::Static)
    throw Error("prop '" + spec.name + "' is static; declare it kinematic (or dynamic) to move it");
  if (!all_finite(X_WP)) throw Error("prop '" + spec.name + "': new pose has a non-finite value");
  btRigidBody* body = physics_->props[static_cast<std::size_t>(prop)].get();
  body->getMotionState()->setWorldTransform(bt(X_WP));
  body->setWorldTransform(bt(X_WP));
  touch();
  if (spec.kind == PropKind::Dynamic) {
    // A teleported dynamic prop starts at rest.
    body->setLinearVelocity(btVector3(0, 0, 0));
    body->setAngularVelocity(btVector3(0, 0, 0));
    body->activate(true);
  }
}

void State::remove_prop(int prop) {
  check_prop(prop, "remove prop");
  auto& body = physics_->props[static_cast<std::size_t>(prop)];
  physics_->world.removeRigidBody(body.get());
  body.reset();
  touch();
}

void State::sync_physics() {
  if (!physics_stale_) return;
  physics_->write_joints(q_, qd_);
  physics_stale_ = false;
}

std::vector<Contact> State::contacts() {
  sync_physics();
  Physics& P = *physics_;
  if (model_->settings.mode == SimMode::Kinematic || steps_ == 0) {
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    for (auto& mb : P.bodies) mb->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
    P.world.performDiscreteCollisionDetection();
  }
  auto name_of = [&](const btCollisionObject* o) -> std::string {
    switch (o->getUserIndex2()) {
      case 0: return model_->tree.link(o->getUserIndex()).name;
      case 1: return model_->props[static_cast<std::size_t>(o->getUserIndex())].name;
      case 3:
        return model_->humans[static_cast<std::size_t>(o->getUserIndex() / kHumanSegments)].name + "/" +
               human_segments()[static_cast<std::size_t>(o->getUserIndex() % kHumanSegments)].name;
      case 4: return model_->humans[static_cast<std::size_t>(o->getUserIndex())].name + "/box";
      default: return "floor";
    }
  };
  std::vector<Contact> out;
  const int manifolds = P.dispatcher.getNumManifolds();
  for (int i = 0; i < manifolds; ++i) {
    const btPersistentManifold* mf = P.dispatcher.getManifoldByIndexInternal(i);
    for (int c = 0; c < mf->getNumContacts(); ++c) {
      const btManifoldPoint& pt = mf->getContactPoint(c);
      if (pt.getDistance() > 0.0) continue;
      Contact contact;
      contact.body_a = name_of(mf->getBody0());
      contact.body_b = name_of(mf->getBody1());
      contact.p_W_a = eig(pt.getPositionWorldOnA());
      contact.p_W_b = eig(pt.getPositionWorldOnB());
      contact.n_W = eig(pt.m_normalWorldOnB);
      contact.distance = pt.getDistance();
      out.push_back(std::move(contact));
    }
  }
  return out;
}

std::uint64_t State::hash() const {
  Hasher h;
  h.add(std::span<const double>(q_.data(), static_cast<std::size_t>(q_.size())));
  h.add(std::span<const double>(qd_.data(), static_cast<std::size_t>(qd_.size())));
  h.add(time_);
  for (const Pose& X : kin_.X_WL) h.add(std::span<const double>(X.data(), 16));
  for (const HumanPose& p : human_poses_)
    for (const Vec3& k : p.p_W) h.add(std::span<const double>(k.data(), 3));
  for (const auto& body : physics_->props)
    if (body && !body->isStaticOrKinematicObject())
      h.add(std::span<const double>(body->getWorldTransform().getOrigin().m_floats, 3));
  return h.value();
}

}  // namespace tg::world
