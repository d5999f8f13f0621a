// control/qp.h against NLopt's SLSQP (libnlopt-dev) on random feasible and infeasible QPs:
// where NLopt converges, both reach the same minimizer (the problems are strictly convex, so it
// is unique); on problems with two half-spaces that do not meet, ours reports Infeasible and
// NLopt's best point violates a constraint; and the dampers' slack formulation of an infeasible
// case (the controller's) gives the same slack in both.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "control/qp.h"
#include "nlopt_qp.h"

namespace tg::control {
namespace {

using qp_ref::NloptQp;
using qp_ref::QpProblem;

TEST(QpNlopt, RandomFeasibleProblemsReachNloptsMinimizer) {
  std::mt19937 rng(23);
  int compared = 0, nlopt_failed = 0, with_active = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + trial % 16, m = trial % 60;
    const QpProblem p = qp_ref::random_qp(rng, n, m, true);
    QpSolver qp(n);
    const QpReport& r = qp.solve(p.G, p.a, p.C, p.b);
    ASSERT_EQ(r.status, QpStatus::Optimal) << "trial " << trial;
    with_active += r.active > 0;
    const Eigen::VectorXd ours = qp.x();
    NloptQp ref(p);
    const qp_ref::NloptResult theirs = ref.solve();
    if (theirs.code < 0 || qp_ref::qp_violation(p, theirs.x) > 1e-6) {
      ++nlopt_failed;  // counted below: NLopt must converge on nearly all of them
      continue;
    }
    ++compared;
    const double scale = 1.0 + ours.norm();
    EXPECT_LT((ours - theirs.x).norm(), 1e-5 * scale) << "trial " << trial << " n " << n << " m " << m;
    // Ours is feasible and no worse than NLopt's point (which may violate by its tolerance).
    EXPECT_LE(qp_ref::qp_violation(p, ours), 1e-9 * scale) << "trial " << trial;
    EXPECT_LE(qp_ref::qp_objective(p, ours), theirs.objective + 1e-7 * (1.0 + std::abs(theirs.objective)))
        << "trial " << trial;
  }
  std::printf("feasible: compared with NLopt on %d of 300, NLopt without a result on %d\n", compared, nlopt_failed);
  EXPECT_GE(compared, 285) << nlopt_failed << " of 300 without a converged NLopt result";
  EXPECT_GT(with_active, 200);
}

TEST(QpNlopt, InfeasibleProblemsAreInfeasibleForBoth) {
  std::mt19937 rng(29);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 2 + trial % 14, m = 2 + trial % 30;
    const QpProblem p = qp_ref::random_qp(rng, n, m, false);
    QpSolver qp(n);
    EXPECT_EQ(qp.solve(p.G, p.a, p.C, p.b).status, QpStatus::Infeasible) << "trial " << trial;
    NloptQp ref(p);
    const qp_ref::NloptResult theirs = ref.solve();
    // c x >= 1 and -c x >= 1 cannot both hold: some row is violated by at least 1 at NLopt's point.
    EXPECT_GE(qp_ref::qp_violation(p, theirs.x), 1.0 - 1e-6) << "trial " << trial << " NLopt code " << theirs.code;
  }
}

// The controller's way out: one slack s >= 0 added to every damper row and rho s^2 in the
// objective. Random infeasible damper sets become feasible QPs with s > 0; both solvers find the
// same slack, ours is never the worse, and where NLopt reached the minimum, the same joint speeds.
TEST(QpNlopt, SlackedInfeasibleDampersAgree) {
  std::mt19937 rng(31);
  int compared = 0, stalled = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int joints = 4 + trial % 11, dampers = 2 + trial % 10;
    const QpProblem base = qp_ref::random_qp(rng, joints, dampers, false);
    QpProblem p;
    const int n = joints + 1;
    p.G = Eigen::MatrixXd::Zero(n, n);
    p.G.topLeftCorner(joints, joints) = base.G;
    p.G(joints, joints) = 1e3;
    p.a = Eigen::VectorXd::Zero(n);
    p.a.head(joints) = base.a;
    p.C = Eigen::MatrixXd::Zero(dampers + 1, n);
    p.b = Eigen::VectorXd::Zero(dampers + 1);
    p.C.topLeftCorner(dampers, joints) = base.C;
    p.C.block(0, joints, dampers, 1).setOnes();
    p.b.head(dampers) = base.b;
    p.C(dampers, joints) = 1.0;  // s >= 0
    QpSolver qp(n);
    ASSERT_EQ(qp.solve(p.G, p.a, p.C, p.b).status, QpStatus::Optimal) << "trial " << trial;
    const Eigen::VectorXd ours = qp.x();
    EXPECT_GT(ours[joints], 0.5) << "the opposite rows need a slack of at least 1 between them";
    NloptQp ref(p);
    const qp_ref::NloptResult theirs = ref.solve();
    // SLSQP may end on a round-off limit here (the slack's weight makes the problem stiff);
    // its point then counts where it is feasible.
    if ((theirs.code < 0 && theirs.code != NLOPT_ROUNDOFF_LIMITED) || qp_ref::qp_violation(p, theirs.x) > 1e-6) continue;
    ++compared;
    // Ours is never worse; where SLSQP reached the same objective, it is the same point.
    const double f_ours = qp_ref::qp_objective(p, ours);
    EXPECT_LE(f_ours, theirs.objective + 1e-7 * (1.0 + std::abs(theirs.objective))) << "trial " << trial;
    EXPECT_NEAR(ours[joints], theirs.x[joints], 1e-6 * (1.0 + ours[joints])) << "trial " << trial;
    if (theirs.objective > f_ours + 1e-6 * (1.0 + std::abs(f_ours))) {
      ++stalled;
      continue;
    }
    EXPECT_LT((ours - theirs.x).norm(), 1e-4 * (1.0 + ours.norm())) << "trial " << trial;
  }
  std::printf("slacked dampers: compared on %d of 40, NLopt stalled short of the minimum on %d\n", compared, stalled);
  EXPECT_GE(compared, 36) << "NLopt converged on too few of the 40";
  // SLSQP stops short of the minimum on some (its step test ends it with the slack's stiff
  // weight): 4 of the 40 when this was written, ours lower by up to a third there.
  EXPECT_LE(stalled, 8);
}

}  // namespace
}  // namespace tg::control
