#include "control/qp.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace tg::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

const char* qp_status_name(QpStatus s) {
  switch (s) {
    case QpStatus::Optimal: return "optimal";
    case QpStatus::Infeasible: return "infeasible";
    case QpStatus::NotConvex: return "not convex";
    case QpStatus::IterationLimit: return "iteration limit";
  }
  return "?";
}

QpSolver::QpSolver(int n) : n_(n) {
  if (n < 1 || n > kMaxQpVars)
    throw Error("QP: " + std::to_string(n) + " variables, expected 1 to " + std::to_string(kMaxQpVars));
  L_.setZero(n, n);
  J_.setZero(n, n);
  R_.setZero(n, n);
  x_.setZero(n);
  d_.setZero(n);
  z_.setZero(n);
  r_.setZero(n);
  u_.setZero(n);
  np_.setZero(n);
  active_.setZero(n);
  lambda_.setZero(kMaxQpRows);
  slack_.setZero(kMaxQpRows);
  in_active_.setConstant(kMaxQpRows, false);
}

bool QpSolver::add_constraint(const QpVector& np) {
  d_.noalias() = J_.transpose() * np;
  // Rotate columns q..n-1 of J so that J^T np has zeros below position q.
  for (int j = n_ - 1; j > q_; --j) {
    const double a = d_[j - 1], b = d_[j];
    if (b == 0.0) continue;
    const double h = std::hypot(a, b), c = a / h, s = b / h;
    d_[j - 1] = h;
    d_[j] = 0.0;
    for (int k = 0; k < n_; ++k) {
      const double p = J_(k, j - 1), w = J_(k, j);
      J_(k, j - 1) = c * p + s * w;
      J_(k, j) = -s * p + c * w;
    }
  }
  if (std::abs(d_[q_]) <= 1e-14 * d_.head(q_ + 1).norm()) return false;
  for (int i = 0; i <= q_; ++i) R_(i, q_) = d_[i];
  ++q_;
  return true;
}

void QpSolver::drop_constraint(int k) {
  in_active_[active_[k]] = false;
  for (int c = k; c < q_ - 1; ++c) {
    R_.col(c).head(q_) = R_.col(c + 1).head(q_);
    active_[c] = active_[c + 1];
    u_[c] = u_[c + 1];
  }
  u_[q_ - 1] = u_[q_];  // the multiplier of the constraint being added, if any, moves down
  --q_;
  // R is upper Hessenberg from row k: rotate rows j, j+1 (and columns j, j+1 of J) to restore it.
  for (int j = k; j < q_; ++j) {
    const double a = R_(j, j), b = R_(j + 1, j);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b), c = a / h, s = b / h;
    for (int col = j; col < q_; ++col) {
      const double p = R_(j, col), w = R_(j + 1, col);
      R_(j, col) = c * p + s * w;
      R_(j + 1, col) = -s * p + c * w;
    }
    R_(j + 1, j) = 0.0;
    for (int row = 0; row < n_; ++row) {
      const double p = J_(row, j), w = J_(row, j + 1);
      J_(row, j) = c * p + s * w;
      J_(row, j + 1) = -s * p + c * w;
    }
  }
}

const QpReport& QpSolver::solve(const Eigen::Ref<const Eigen::MatrixXd>& G, const Eigen::Ref<const Eigen::VectorXd>& a,
                                const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& b,
                                double tolerance) {
  TG_ASSERT(G.rows() == n_ && G.cols() == n_ && a.size() == n_, "QP: G and a must match the variables");
  TG_ASSERT(C.cols() == n_ && C.rows() == b.size() && C.rows() <= kMaxQpRows, "QP: C and b must match");
  const int m = static_cast<int>(C.rows());
  report_ = {};
  q_ = 0;
  lambda_.setZero(m);
  in_active_.setConstant(m, false);
  // G = L L^T (Cholesky), J = L^-T, x = -G^-1 a.
  L_.setZero(n_, n_);
  for (int j = 0; j < n_; ++j) {
    double s = G(j, j);
    for (int k = 0; k < j; ++k) s -= L_(j, k) * L_(j, k);
    if (!(s > 1e-300) || !std::isfinite(s)) {
      report_.status = QpStatus::NotConvex;
      return report_;
    }
    L_(j, j) = std::sqrt(s);
    for (int i = j + 1; i < n_; ++i) {
      double t = G(i, j);
      for (int k = 0; k < j; ++k) t -= L_(i, k) * L_(j, k);
      L_(i, j) = t / L_(j, j);
    }
  }
  // Columns of L^-1 by forward substitution, J = (L^-1)^T.
  J_.setZero(n_, n_);
  for (int c = 0; c < n_; ++c) {
    for (int i = c; i < n_; ++i) {
      double s = i == c ? 1.0 : 0.0;
      for (int k = c; k < i; ++k) s -= L_(i, k) * J_(c, k);
      J_(c, i) = s / L_(i, i);
    }
  }
  d_.noalias() = J_.transpose() * a;
  x_.noalias() = -(J_ * d_);

  const int max_iterations = 3 * (n_ + m) + 10;
  for (;;) {
    // The most violated row (by its distance, the violation over the row's norm).
    int p = -1;
    double worst = -tolerance;
    for (int i = 0; i < m; ++i) {
      if (in_active_[i]) continue;
      const double norm = C.row(i).norm();
      const double s = C.row(i).dot(x_) - b[i];
      if (norm == 0.0) {
        if (s < -tolerance) {
          report_.status = QpStatus::Infeasible;
          report_.violated = i;
          return report_;
        }
        continue;
      }
      if (s / norm < worst) {
        worst = s / norm;
        p = i;
      }
    }
    if (p < 0) break;
    np_ = C.row(p).transpose();
    u_[q_] = 0.0;  // the multiplier of p, grown by the steps below
    for (;;) {
      if (++report_.iterations > max_iterations) {
        report_.status = QpStatus::IterationLimit;
        return report_;
      }
      d_.noalias() = J_.transpose() * np_;
      z_.noalias() = J_.rightCols(n_ - q_) * d_.tail(n_ - q_);
      // r = R^-1 d[0..q): the change of the active multipliers per unit step.
      for (int i = q_ - 1; i >= 0; --i) {
        double s = d_[i];
        for (int k = i + 1; k < q_; ++k) s -= R_(i, k) * r_[k];
        r_[i] = s / R_(i, i);
      }
      double t1 = kInf;
      int l = -1;
      for (int j = 0; j < q_; ++j)
        if (r_[j] > 0.0 && u_[j] / r_[j] < t1) {
          t1 = u_[j] / r_[j];
          l = j;
        }
      const double zn = z_.dot(np_);
      const double sp = np_.dot(x_) - b[p];
      const double t2 = z_.norm() > 1e-14 * np_.norm() && zn > 0.0 ? -sp / zn : kInf;
      const double t = std::min(t1, t2);
      if (t == kInf) {
        report_.status = QpStatus::Infeasible;
        report_.violated = p;
        return report_;
      }
      for (int j = 0; j < q_; ++j) u_[j] -= t * r_[j];
      u_[q_] += t;
      if (t2 == kInf) {  // no primal step possible yet: free a constraint first
        drop_constraint(l);
        continue;
      }
      x_ += t * z_;
      if (t2 <= t1) {
        const int at = q_;
        const double up = u_[q_];
        if (!add_constraint(np_)) {
          report_.status = QpStatus::Infeasible;
          report_.violated = p;
          return report_;
        }
        active_[at] = p;
        u_[at] = up;
        in_active_[p] = true;
        break;
      }
      drop_constraint(l);
    }
  }
  for (int k = 0; k < q_; ++k) lambda_[active_[k]] = std::max(0.0, u_[k]);
  report_.active = q_;
  d_.noalias() = G * x_;
  report_.objective = 0.5 * x_.dot(d_) + a.dot(x_);
  return report_;
}

}  // namespace tg::control
