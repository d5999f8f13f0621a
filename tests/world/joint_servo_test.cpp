// The dynamic mode's joint servo (world/joint_servo.h) against the Bullet joint motor whose row
// it makes for less: two identical worlds stepped side by side move bit for bit alike.
#include <gtest/gtest.h>

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "world/joint_servo.h"

namespace tg::world {
namespace {

// A fixed-base chain under gravity: revolute (z), prismatic (x), revolute (y), revolute (x),
// each joint servoed to a moving position and velocity target; the first joint's motor is too
// weak for its target (it saturates), the prismatic joint's target runs past its limits.
struct Chain {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  btMultiBodyDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  btSphereShape sphere{0.02};
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::vector<btMultiBodyJointMotor*> motors;
  static constexpr int kLinks = 4;
  static constexpr double kDt = 1e-3;

  explicit Chain(bool servo) {
    world.setGravity(btVector3(0, 0, -9.81));
    body = std::make_unique<btMultiBody>(kLinks, 3.0, btVector3(0.02, 0.02, 0.02), true, false);
    const btQuaternion same = btQuaternion::getIdentity();
    body->setupRevolute(0, 2.0, btVector3(0.03, 0.03, 0.01), -1, same, btVector3(0, 0, 1), btVector3(0, 0, 0.15),
                        btVector3(0.1, 0, 0.05), true);
    body->setupPrismatic(1, 1.5, btVector3(0.01, 0.02, 0.02), 0, same, btVector3(1, 0, 0), btVector3(0.1, 0, 0.05),
                         btVector3(0.1, 0, 0), true);
    body->setupRevolute(2, 1.0, btVector3(0.01, 0.01, 0.005), 1, btQuaternion(btVector3(1, 0, 0), 0.3), btVector3(0, 1, 0),
                        btVector3(0.1, 0, 0), btVector3(0, 0, 0.12), true);
    body->setupRevolute(3, 0.5, btVector3(0.004, 0.004, 0.002), 2, same, btVector3(1, 0, 0), btVector3(0, 0, 0.12),
                        btVector3(0.05, 0.02, 0), true);
    body->setLinearDamping(0.0);
    body->setAngularDamping(0.0);
    body->finalizeMultiDof();
    world.addMultiBody(body.get());
    // Colliders (which collide with nothing): Bullet solves a multibody's constraints in the
    // simulation island of its colliders.
    for (int link = -1; link < kLinks; ++link) {
      auto col = std::make_unique<btMultiBodyLinkCollider>(body.get(), link);
      col->setCollisionShape(&sphere);
      if (link < 0) {
        world.addCollisionObject(col.get(), btBroadphaseProxy::StaticFilter, 0);
        body->setBaseCollider(col.get());
      } else {
        world.addCollisionObject(col.get(), btBroadphaseProxy::DefaultFilter, 0);
        body->getLink(link).m_collider = col.get();
      }
      colliders.push_back(std::move(col));
    }
    const double effort[kLinks] = {0.5, 80.0, 40.0, 10.0};  // N m or N; joint 0 saturates
    for (int link = 0; link < kLinks; ++link) {
      const double impulse = effort[link] * kDt;
      std::unique_ptr<btMultiBodyJointMotor> motor;
      if (servo) motor = std::make_unique<JointServo>(body.get(), link, impulse);
      else motor = std::make_unique<btMultiBodyJointMotor>(body.get(), link, 0.0, impulse);
      motors.push_back(motor.get());
      world.addMultiBodyConstraint(motor.get());
      constraints.push_back(std::move(motor));
      if (link == 1 || link == 2) {
        auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(body.get(), link, link == 1 ? -0.05 : -0.6,
                                                                       link == 1 ? 0.05 : 0.6);
        world.addMultiBodyConstraint(limit.get());
        constraints.push_back(std::move(limit));
      }
    }
  }

  void step(int k) {
    const double t = k * kDt;
    for (int link = 0; link < kLinks; ++link) {
      const double w = 1.5 + link, amp = link == 1 ? 0.1 : 1.0;
      motors[static_cast<std::size_t>(link)]->setPositionTarget(amp * std::sin(w * t), 0.2);
      motors[static_cast<std::size_t>(link)]->setVelocityTarget(amp * w * std::cos(w * t), 1.0);
    }
    world.stepSimulation(kDt, 0, kDt);
  }
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(JointServo, MovesBitForBitLikeBulletsJointMotor) {
  Chain bullet(false), ours(true);
  double travel = 0.0, lowest = 0.0, highest = 0.0;
  for (int k = 0; k < 3000; ++k) {
    bullet.step(k);
    ours.step(k);
    for (int link = 0; link < Chain::kLinks; ++link) {
      ASSERT_TRUE(same_bits(bullet.body->getJointPos(link), ours.body->getJointPos(link))) << "step " << k << " joint " << link;
      ASSERT_TRUE(same_bits(bullet.body->getJointVel(link), ours.body->getJointVel(link))) << "step " << k << " joint " << link;
    }
    travel += std::abs(ours.body->getJointVel(2)) * Chain::kDt;
    lowest = std::min(lowest, ours.body->getJointPos(1));
    highest = std::max(highest, ours.body->getJointPos(1));
  }
  // The chain moved, the prismatic joint reached both of its limits (+-0.05 m) and stopped there
  // (a limit is a soft constraint: within a millimetre), and the weak motor lags its target.
  // (The comparison is sensitive: 4 ulp more on one row's effective mass in JointServo makes
  // the two worlds part within 10 steps.)
  EXPECT_GT(travel, 1.0);

  EXPECT_LT(lowest, -0.045);
  EXPECT_GT(highest, 0.045);
  EXPECT_GT(lowest, -0.051);
  EXPECT_LT(highest, 0.051);
  EXPECT_GT(std::abs(ours.body->getJointPos(0) - std::sin(1.5 * 2999 * Chain::kDt)), 0.05);
}

}  // namespace
}  // namespace tg::world
