#pragma once
// Random dense QPs for the tests of control/qp.h and its NLopt cross-check:
//   minimize 1/2 x^T G x + a^T x  subject to  C x >= b.
#include <Eigen/Dense>

#include <random>

namespace tg::control::qp_ref {

struct QpProblem {
  Eigen::MatrixXd G, C;
  Eigen::VectorXd a, b;
};

// A random SPD G (M M^T + 0.1 I), a, and m rows through a point x0 that satisfies them all
// strictly (feasible), or, with feasible = false and m >= 2, rows 0 and 1 two opposite
// half-spaces that do not meet (c x >= 1 and -c x >= 1).
inline QpProblem random_qp(std::mt19937& rng, int n, int m, bool feasible) {
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  QpProblem p;
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = N(rng);
  p.G = M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
  p.a.resize(n);
  for (int i = 0; i < n; ++i) p.a[i] = 3.0 * N(rng);
  p.C.resize(m, n);
  p.b.resize(m);
  Eigen::VectorXd x0(n);
  for (int i = 0; i < n; ++i) x0[i] = N(rng);
  for (int r = 0; r < m; ++r) {
    for (int j = 0; j < n; ++j) p.C(r, j) = N(rng);
    p.b[r] = p.C.row(r).dot(x0) - U(rng);  // x0 strictly inside
  }
  if (!feasible && m >= 2) {
    p.C.row(1) = -p.C.row(0);
    p.b[0] = 1.0;
    p.b[1] = 1.0;
  }
  return p;
}

// The largest violation max(0, b_i - C_i x) of a point.
inline double qp_violation(const QpProblem& p, const Eigen::VectorXd& x) {
  double v = 0.0;
  for (int r = 0; r < p.C.rows(); ++r) v = std::max(v, p.b[r] - p.C.row(r).dot(x));
  return v;
}

inline double qp_objective(const QpProblem& p, const Eigen::VectorXd& x) { return 0.5 * x.dot(p.G * x) + p.a.dot(x); }

}  // namespace tg::control::qp_ref
