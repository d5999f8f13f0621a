// The dense QP of the velocity dampers (control/qp.h): the KKT conditions on random problems,
// infeasible and non-convex problems reported as such, and known solutions.
#include <gtest/gtest.h>

#include <random>

#include "control/qp.h"
#include "core/error.h"
#include "qp_problems.h"

namespace tg::control {
namespace {

using qp_ref::random_qp;
using Problem = qp_ref::QpProblem;

// Stationarity G x + a = C^T lambda, lambda >= 0, C x >= b, complementarity.
void expect_kkt(const Problem& p, const QpSolver& qp, const std::string& what) {
  const int m = static_cast<int>(p.C.rows());
  const Eigen::VectorXd x = qp.x();
  const Eigen::VectorXd lambda = qp.multipliers().head(m);
  const double scale = 1.0 + p.G.norm() * x.norm() + p.a.norm();
  EXPECT_LT((p.G * x + p.a - p.C.transpose() * lambda).norm(), 1e-9 * scale) << what;
  for (int r = 0; r < m; ++r) {
    const double s = p.C.row(r).dot(x) - p.b[r];
    EXPECT_GE(s, -1e-9 * (1.0 + p.C.row(r).norm() * x.norm())) << what << " row " << r;
    EXPECT_GE(lambda[r], 0.0) << what << " row " << r;
    EXPECT_LT(std::abs(lambda[r] * s), 1e-8 * scale) << what << " row " << r;
  }
}

TEST(Qp, RandomFeasibleProblemsMeetTheKktConditions) {
  std::mt19937 rng(11);
  int with_active = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 1 + trial % 30, m = trial % 97;
    const Problem p = random_qp(rng, n, m, true);
    QpSolver qp(n);
    const QpReport& r = qp.solve(p.G, p.a, p.C, p.b);
    ASSERT_EQ(r.status, QpStatus::Optimal) << "trial " << trial << " n " << n << " m " << m;
    expect_kkt(p, qp, "trial " + std::to_string(trial));
    with_active += r.active > 0;
  }
  EXPECT_GT(with_active, 200);  // the constraints mattered in most of them
}

TEST(Qp, InfeasibleProblemsAreFound) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 100; ++trial) {
    const int n = 2 + trial % 20, m = 2 + trial % 40;
    const Problem p = random_qp(rng, n, m, false);
    QpSolver qp(n);
    EXPECT_EQ(qp.solve(p.G, p.a, p.C, p.b).status, QpStatus::Infeasible) << trial;
    EXPECT_GE(qp.report().violated, 0);
  }
  // A zero row that asks for 0 >= 1.
  QpSolver qp(2);
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(1, 2);
  EXPECT_EQ(qp.solve(Eigen::MatrixXd::Identity(2, 2), Eigen::VectorXd::Zero(2), C, Eigen::VectorXd::Ones(1)).status,
            QpStatus::Infeasible);
}

TEST(Qp, KnownSolutionsAndBadInput) {
  // min 1/2 |x|^2 - (2, 2) x  s.t. x1 + x2 <= 1 (-x1 - x2 >= -1), x1 >= 0.8: x = (0.8, 0.2).
  QpSolver qp(2);
  Eigen::MatrixXd C(2, 2);
  C << -1, -1, 1, 0;
  Eigen::VectorXd b(2);
  b << -1, 0.8;
  const QpReport& r = qp.solve(Eigen::MatrixXd::Identity(2, 2), Eigen::Vector2d(-2, -2), C, b);
  ASSERT_EQ(r.status, QpStatus::Optimal);
  EXPECT_NEAR(qp.x()[0], 0.8, 1e-12);
  EXPECT_NEAR(qp.x()[1], 0.2, 1e-12);
  EXPECT_EQ(r.active, 2);
  // Without constraints: the unconstrained minimum.
  EXPECT_EQ(qp.solve(Eigen::MatrixXd::Identity(2, 2), Eigen::Vector2d(-2, -2), Eigen::MatrixXd(0, 2), Eigen::VectorXd(0)).active, 0);
  EXPECT_NEAR(qp.x()[0], 2.0, 1e-12);
  // G not positive definite.
  Eigen::Matrix2d bad;
  bad << 1, 2, 2, 1;
  EXPECT_EQ(qp.solve(bad, Eigen::Vector2d::Zero(), C, b).status, QpStatus::NotConvex);
  EXPECT_THROW(QpSolver(0), Error);
  EXPECT_THROW(QpSolver(kMaxQpVars + 1), Error);
}

// Many parallel and duplicated rows (degenerate active sets) still give the optimum.
TEST(Qp, DegenerateRowsStillGiveTheOptimum) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    Problem p = random_qp(rng, 6, 12, true);
    for (int r = 6; r < 12; ++r) {
      p.C.row(r) = p.C.row(r - 6) * (r % 2 ? 2.0 : 1.0);
      p.b[r] = p.b[r - 6] * (r % 2 ? 2.0 : 1.0);
    }
    QpSolver qp(6);
    ASSERT_EQ(qp.solve(p.G, p.a, p.C, p.b).status, QpStatus::Optimal) << trial;
    expect_kkt(p, qp, "trial " + std::to_string(trial));
  }
}

}  // namespace
}  // namespace tg::control
