#include "control/solver.h"

#include <cmath>

#include "core/error.h"

namespace tg::control {

void validate(const SolverParams& p) {
  if (!(std::isfinite(p.eps) && p.eps > 0.0)) throw Error("solver: eps must be a finite number > 0");
  if (!(std::isfinite(p.lambda_max) && p.lambda_max >= 0.0)) throw Error("solver: lambda_max must be a finite number >= 0");
  if (!(std::isfinite(p.zero_tol) && p.zero_tol > 0.0 && p.zero_tol < 1e-3))
    throw Error("solver: zero_tol must be in (0, 1e-3)");
}

DampedSolver::DampedSolver(int dof) : dof_(dof) {
  if (dof < 1 || dof > kMaxDof) throw Error("solver: " + std::to_string(dof) + " joints, at most " + std::to_string(kMaxDof));
  A_.resize(kMaxRows, dof_);
  y_.resize(kMaxRows);
  u_.setZero(dof_);
  clear();
}

void DampedSolver::clear() { rows_ = 0; }

void DampedSolver::add_rows(const Eigen::Ref<const Eigen::MatrixXd>& J, const Eigen::Ref<const Eigen::VectorXd>& y,
                            const Eigen::Ref<const Eigen::VectorXd>& w, bool weight_outputs) {
  for (Eigen::Index r = 0; r < J.rows(); ++r) {
    if (w[r] == 0.0) continue;
    if (rows_ >= kMaxRows) throw Error("solver: more than " + std::to_string(kMaxRows) + " task rows");
    A_.row(rows_) = w[r] * J.row(r);
    y_[rows_] = weight_outputs ? w[r] * y[r] : y[r];
    ++rows_;
  }
}

const JointVector& DampedSolver::solve(const SolverParams& p) {
  report_ = {};
  report_.rows = rows_;
  u_.setZero(dof_);
  if (rows_ == 0) return u_;
  svd_.compute(A_.topRows(rows_), Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& s = svd_.singularValues();
  report_.sigma_max = s.size() ? s[0] : 0.0;
  const double tol = p.zero_tol * std::max(report_.sigma_max, 1e-300);
  double smin = 0.0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s[i] > tol) {
      smin = s[i];
      ++report_.rank;
    }
  report_.sigma_min = smin;
  // Eq. 7 damping: delta^2 = (1 - (sigma_min / eps)^2) lambda_max^2 below eps, else 0.
  double delta2 = 0.0;
  if (report_.rank > 0 && smin < p.eps) {
    const double r = smin / p.eps;
    delta2 = (1.0 - r * r) * p.lambda_max * p.lambda_max;
  }
  report_.damping = std::sqrt(delta2);
  const auto& U = svd_.matrixU();
  const auto& V = svd_.matrixV();
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (s[i] <= tol) continue;
    const double gain = s[i] / (s[i] * s[i] + delta2);
    const double c = gain * U.col(i).head(rows_).dot(y_.head(rows_));
    u_ += c * V.col(i);
  }
  return u_;
}

}  // namespace tg::control
