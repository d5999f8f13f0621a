#pragma once
// The reference solver of the QP cross-check and benchmark: NLopt's SLSQP (Kraft's sequential
// least squares programming, libnlopt-dev) on the same problem as control/qp.h,
//   minimize 1/2 x^T G x + a^T x  subject to  b - C x <= 0 (one vector constraint),
// from x = 0, with analytic gradients.
#include <nlopt.h>

#include <vector>

#include "qp_problems.h"

namespace tg::control::qp_ref {

struct NloptResult {
  nlopt_result code = NLOPT_FAILURE;
  Eigen::VectorXd x;
  double objective = 0.0;
  int evaluations = 0;
};

class NloptQp {
 public:
  // NLopt's xtol_rel and ftol_rel (0: not used; SLSQP stops early on a relative change of f).
  explicit NloptQp(const QpProblem& p, double xtol_rel = 1e-12, double ftol_rel = 0.0, int maxeval = 5000)
      : p_(p), n_(static_cast<int>(p.G.rows())) {
    opt_ = nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(n_));
    nlopt_set_min_objective(opt_, &NloptQp::objective, this);
    const unsigned m = static_cast<unsigned>(p.C.rows());
    if (m > 0) {
      tol_.assign(m, 1e-10);
      nlopt_add_inequality_mconstraint(opt_, m, &NloptQp::constraints, this, tol_.data());
    }
    nlopt_set_xtol_rel(opt_, xtol_rel);
    nlopt_set_ftol_rel(opt_, ftol_rel);
    nlopt_set_maxeval(opt_, maxeval);
  }
  ~NloptQp() { nlopt_destroy(opt_); }
  NloptQp(const NloptQp&) = delete;
  NloptQp& operator=(const NloptQp&) = delete;

  NloptResult solve() {
    NloptResult r;
    r.x = Eigen::VectorXd::Zero(n_);
    evaluations_ = 0;
    r.code = nlopt_optimize(opt_, r.x.data(), &r.objective);
    r.evaluations = evaluations_;
    return r;
  }

 private:
  static double objective(unsigned n, const double* x, double* grad, void* data) {
    auto* self = static_cast<NloptQp*>(data);
    ++self->evaluations_;
    const Eigen::Map<const Eigen::VectorXd> X(x, n);
    const Eigen::VectorXd Gx = self->p_.G * X;
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = Gx + self->p_.a;
    return 0.5 * X.dot(Gx) + self->p_.a.dot(X);
  }
  // result_i = b_i - C_i x <= 0; grad (m x n, row-major) = -C.
  static void constraints(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
    auto* self = static_cast<NloptQp*>(data);
    const Eigen::Map<const Eigen::VectorXd> X(x, n);
    Eigen::Map<Eigen::VectorXd>(result, m) = self->p_.b - self->p_.C * X;
    if (grad) Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(grad, m, n) = -self->p_.C;
  }

  const QpProblem& p_;
  int n_;
  nlopt_opt opt_ = nullptr;
  std::vector<double> tol_;
  int evaluations_ = 0;
};

}  // namespace tg::control::qp_ref
