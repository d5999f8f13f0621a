#include "world/joint_servo.h"

#include <BulletDynamics/Featherstone/btMultiBody.h>

namespace tg::world {

void JointServo::createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                                      const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  if (m_numDofsFinalized != m_jacSizeBoth || m_maxAppliedImpulse == 0.0) return;
  btMultiBody* mb = m_bodyA;
  const btScalar q = mb->getJointPosMultiDof(m_linkA)[0], qd = mb->getJointVelMultiDof(m_linkA)[0];
  const btScalar stabilisation = m_erp * (m_desiredPosition - q) / info.m_timeStep;
  btScalar target = m_kp * stabilisation + qd + m_kd * (m_desiredVelocity - qd);
  if (target > m_rhsClamp) target = m_rhsClamp;
  if (target < -m_rhsClamp) target = -m_rhsClamp;

  btMultiBodySolverConstraint& row = rows.expandNonInitializing();
  row.m_multiBodyA = mb;
  row.m_multiBodyB = nullptr;
  row.m_solverBodyIdA = row.m_solverBodyIdB = -1;  // no rigid body on either side
  row.m_linkA = m_linkA;
  row.m_linkB = m_linkB;
  const int n = mb->getNumDofs() + 6;
  int velocities = mb->getCompanionId();
  if (velocities < 0) {
    velocities = data.m_deltaVelocities.size();
    mb->setCompanionId(velocities);
    data.m_deltaVelocities.resize(velocities + n);
  }
  row.m_deltaVelAindex = velocities;
  row.m_deltaVelBindex = -1;
  row.m_jacAindex = data.m_jacobians.size();
  row.m_jacBindex = -1;
  data.m_jacobians.resize(row.m_jacAindex + n);
  data.m_deltaVelocitiesUnitImpulse.resize(row.m_jacAindex + n);
  btScalar* jac = &data.m_jacobians[row.m_jacAindex];
  btScalar* response = &data.m_deltaVelocitiesUnitImpulse[row.m_jacAindex];
  const btScalar* ja = jacobianA(0);
  for (int i = 0; i < n; ++i) jac[i] = ja[i];
  mb->calcAccelerationDeltasMultiDof(jac, response, data.scratch_r, data.scratch_v);
  // The effective mass, then the row's velocity, each summed from 0 in dof order.
  btScalar d = 0.0;
  for (int i = 0; i < n; ++i) d += jac[i] * response[i];
  row.m_jacDiagABInv = d > SIMD_EPSILON ? btScalar(1.0) / d : btScalar(0.0);
  btScalar rel_vel = 0.0;
  const btScalar* v = mb->getVelocityVector();
  for (int i = 0; i < n; ++i) rel_vel += v[i] * jac[i];
  row.m_friction = 0.0;
  row.m_appliedImpulse = 0.0;
  row.m_appliedPushImpulse = 0.0;
  // Bullet's right-hand side: a positional term (no position error) and the velocity error.
  const btScalar positional = -btScalar(0.0) * info.m_erp / info.m_timeStep;
  row.m_rhs = positional * row.m_jacDiagABInv + (target - rel_vel) * row.m_jacDiagABInv;
  row.m_rhsPenetration = 0.0;
  row.m_cfm = 0.0;
  row.m_lowerLimit = -m_maxAppliedImpulse;
  row.m_upperLimit = m_maxAppliedImpulse;
  row.m_orgConstraint = this;
  row.m_orgDofIndex = 0;
  // The joint's axis in the world frame, as Bullet records it with the row.
  const btMultibodyLink& link = mb->getLink(m_linkA);
  row.m_angularComponentA.setZero();
  row.m_angularComponentB.setZero();
  if (link.m_jointType == btMultibodyLink::ePrismatic) {
    const btVector3 axis = quatRotate(link.m_cachedWorldTransform.getRotation(), link.m_axes[0].m_bottomVec);
    row.m_contactNormal1 = axis;
    row.m_contactNormal2 = -axis;
    row.m_relpos1CrossNormal.setZero();
    row.m_relpos2CrossNormal.setZero();
  } else {
    const btVector3 axis = quatRotate(link.m_cachedWorldTransform.getRotation(), link.m_axes[0].m_topVec);
    row.m_contactNormal1.setZero();
    row.m_contactNormal2.setZero();
    row.m_relpos1CrossNormal = axis;
    row.m_relpos2CrossNormal = -axis;
  }
}

}  // namespace tg::world
