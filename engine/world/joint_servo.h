#pragma once
// The dynamic mode's joint servo: Bullet's joint motor with its constraint row made for less.
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>

namespace tg::world {

// Bullet's velocity-and-position joint motor (btMultiBodyJointMotor), with its constraint row
// made and solved for less. The row acts on the motor's own joint: its Jacobian on the link's
// side is the joint's unit vector, and on the parent's side (the same tree) it is zero. Bullet
// still treats that side as a second body: per row and step an articulated-body pass that
// yields zeros, and per solver iteration a dot product and an update with them. Here the row
// has the link's side only. Everything else is computed by the same operations in the same
// order as btMultiBodyJointMotor::createConstraintRows with
// btMultiBodyConstraint::fillMultiBodyConstraint of Bullet 3.24, so the solver's impulses and
// the joints' motion are bit for bit the same (joint_servo_test runs both side by side, with a
// prismatic joint, a saturated motor and a limit; the pinned episode hashes of twin_test hold);
// the terms left out are products with zero. What is lost is the motor's reaction force on the
// parent link in Bullet's joint-feedback record, which nothing here reads (no joint feedback).
class JointServo final : public btMultiBodyJointMotor {
 public:
  // A motor on `link` of `body` (revolute or prismatic), the largest impulse it may apply per step.
  JointServo(btMultiBody* body, int link, btScalar max_impulse) : btMultiBodyJointMotor(body, link, 0.0, max_impulse) {}
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;
};

}  // namespace tg::world
