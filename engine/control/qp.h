#pragma once
// A dense convex QP with inequality constraints, for the velocity-damper avoidance:
//
//   minimize    1/2 x^T G x + a^T x      (G symmetric positive definite, n x n)
//   subject to  C x >= b                 (m rows c_i^T x >= b_i)
//
// solved by Goldfarb and Idnani's dual active-set method ("A numerically stable dual method for
// solving strictly convex quadratic programs", Math. Programming 27, 1983): start from the
// unconstrained minimum x = -G^-1 a, add the most violated constraint, drop those whose
// multiplier would turn negative, until none is violated. Every iterate is optimal for the
// constraints taken so far, so an infeasible problem is found as such (a violated constraint that
// no step can satisfy) rather than by an iteration limit. J = L^-T Q and the upper-triangular R
// of the active set's QR factors are updated by Givens rotations.
//
// Storage is fixed-capacity (kMaxQpVars, kMaxQpRows): solve() allocates nothing.
#include <Eigen/Dense>

#include "core/types.h"

namespace tg::control {

constexpr int kMaxQpVars = 40;
constexpr int kMaxQpRows = 160;

enum class QpStatus { Optimal, Infeasible, NotConvex, IterationLimit };
const char* qp_status_name(QpStatus s);

using QpMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxQpVars, kMaxQpVars>;
using QpVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxQpVars, 1>;
using QpRows = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxQpRows, kMaxQpVars>;
using QpRowVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxQpRows, 1>;

struct QpReport {
  QpStatus status = QpStatus::Optimal;
  int iterations = 0;   // constraints added plus dropped
  int active = 0;       // constraints active at the solution
  int violated = -1;    // Infeasible: the row that could not be satisfied
  double objective = 0.0;
};

class QpSolver {
 public:
  // n variables; tg::Error when n is not in 1..kMaxQpVars.
  explicit QpSolver(int n);
  int vars() const { return n_; }
  // Solves with rows C (m x n, m <= kMaxQpRows) and bounds b. A row of C that is all zero is
  // satisfied or not by b alone (0 >= b). `tolerance` is the violation accepted, relative to each
  // row's norm. On Optimal, x() holds the minimizer and multipliers() one value >= 0 per row
  // (0 for inactive rows).
  const QpReport& solve(const Eigen::Ref<const Eigen::MatrixXd>& G, const Eigen::Ref<const Eigen::VectorXd>& a,
                        const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& b,
                        double tolerance = 1e-10);
  const QpVector& x() const { return x_; }
  const QpRowVector& multipliers() const { return lambda_; }
  const QpReport& report() const { return report_; }

 private:
  bool add_constraint(const QpVector& np);  // false: linearly dependent on the active set
  void drop_constraint(int k);               // k: position in the active set

  int n_;
  QpMatrix L_, J_, R_;
  QpVector x_, d_, z_, r_, u_, np_;
  QpRowVector lambda_, slack_;
  Eigen::Matrix<int, Eigen::Dynamic, 1, 0, kMaxQpVars, 1> active_;  // row index per active position
  Eigen::Matrix<bool, Eigen::Dynamic, 1, 0, kMaxQpRows, 1> in_active_;
  int q_ = 0;  // active constraints
  QpReport report_;
};

}  // namespace tg::control
