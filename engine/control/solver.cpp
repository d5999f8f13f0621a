#include "control/solver.h"

#include <cmath>
#include <limits>

#include "core/error.h"

namespace tg::control {

void validate(const SolverParams& p) {
  if (!(std::isfinite(p.eps) && p.eps > 0.0)) throw Error("solver: eps must be a finite number > 0");
  if (!(std::isfinite(p.lambda_max) && p.lambda_max >= 0.0)) throw Error("solver: lambda_max must be a finite number >= 0");
  if (!(std::isfinite(p.zero_tol) && p.zero_tol > 0.0 && p.zero_tol < 1e-3))
    throw Error("solver: zero_tol must be in (0, 1e-3)");
}

SolverParams::Damping parse_damping(const std::string& name) {
  if (name == "smallest") return SolverParams::Damping::Smallest;
  if (name == "each") return SolverParams::Damping::Each;
  throw Error("damping must be \"smallest\" (Eq. 7: one delta from the smallest singular value) "
              "or \"each\" (every singular value below eps damped on its own), not \"" + name + "\"");
}

DampedSolver::DampedSolver(int dof) : dof_(dof) {
  if (dof < 1)
    throw Error("solver: the arm has no movable joints (its joints are all fixed, or it has none): nothing to control");
  if (dof > kMaxDof) throw Error("solver: " + std::to_string(dof) + " joints, at most " + std::to_string(kMaxDof));
  A_.resize(kMaxRows, dof_);
  y_.resize(kMaxRows);
  B_.resize(kMaxRows, dof_);
  yb_.resize(kMaxRows);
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

const JointVector& DampedSolver::solve(const SolverParams& p, JointMatrix* damping) {
  report_ = {};
  report_.rows = rows_;
  report_.sigma_min = std::numeric_limits<double>::infinity();
  u_.setZero(dof_);
  if (damping) damping->setZero(dof_, dof_);
  if (rows_ == 0) {
    report_.sigma_min = 0.0;
    return u_;
  }
  // Union-find over joints: a row joins every joint it touches.
  int parent[kMaxDof];
  for (int c = 0; c < dof_; ++c) parent[c] = c;
  auto find = [&](int c) {
    while (parent[c] != c) c = parent[c] = parent[parent[c]];
    return c;
  };
  bool used[kMaxDof] = {};
  for (int r = 0; r < rows_; ++r) {
    int first = -1;
    for (int c = 0; c < dof_; ++c) {
      if (A_(r, c) == 0.0) continue;
      used[c] = true;
      if (first < 0) first = c;
      else parent[find(c)] = find(first);
    }
  }
  bool done[kMaxDof] = {};
  for (int c0 = 0; c0 < dof_; ++c0) {
    if (!used[c0]) continue;
    const int root = find(c0);
    if (done[root]) continue;
    done[root] = true;
    ncols_ = 0;
    for (int c = 0; c < dof_; ++c)
      if (used[c] && find(c) == root) block_cols_[ncols_++] = c;
    solve_block(p, damping);
    ++report_.blocks;
  }
  if (!std::isfinite(report_.sigma_min)) report_.sigma_min = 0.0;
  return u_;
}

namespace {
// Eq. 7 damping for one singular value: delta^2 = (1 - (sigma / eps)^2) lambda_max^2 below eps.
double delta2_of(const SolverParams& p, double sigma) {
  if (sigma >= p.eps) return 0.0;
  const double ratio = sigma / p.eps;
  return (1.0 - ratio * ratio) * p.lambda_max * p.lambda_max;
}

// The damping applied to singular value sigma: its own (Each) or the block's, delta2_smallest.
double applied_delta2(const SolverParams& p, double sigma, double delta2_smallest) {
  return p.damping == SolverParams::Damping::Each ? delta2_of(p, sigma) : delta2_smallest;
}
}  // namespace

template <class Values>
double DampedSolver::damping_for(const SolverParams& p, const Values& s, double smax, double zero_tol) {
  report_.sigma_max = std::max(report_.sigma_max, smax);
  const double tol = zero_tol * std::max(smax, 1e-300);
  double smin = 0.0;
  int rank = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s[i] > tol) {
      smin = s[i];
      ++rank;
    }
  report_.rank += rank;
  if (rank > 0) report_.sigma_min = std::min(report_.sigma_min, smin);
  const double delta2 = rank > 0 ? delta2_of(p, smin) : 0.0;
  report_.damping = std::max(report_.damping, std::sqrt(delta2));
  return delta2;
}

void DampedSolver::solve_block(const SolverParams& p, JointMatrix* D) {
  // Gather the rows that touch this block's joints (they touch no other joint).
  int nr = 0;
  B_.resize(kMaxRows, ncols_);
  for (int r = 0; r < rows_; ++r) {
    bool touches = false;
    for (int k = 0; k < ncols_ && !touches; ++k) touches = A_(r, block_cols_[k]) != 0.0;
    if (!touches) continue;
    for (int k = 0; k < ncols_; ++k) B_(nr, k) = A_(r, block_cols_[k]);
    yb_[nr] = y_[r];
    ++nr;
  }
  if (p.method == SolverParams::Method::Svd) {
    svd_.compute(B_.topRows(nr), Eigen::ComputeThinU | Eigen::ComputeThinV);
    const auto& s = svd_.singularValues();
    const double smax = s.size() ? s[0] : 0.0;
    const double delta2 = damping_for(p, s, smax, p.zero_tol);
    const auto& U = svd_.matrixU();
    const auto& V = svd_.matrixV();
    const double tol = p.zero_tol * std::max(smax, 1e-300);
    for (Eigen::Index i = 0; i < s.size(); ++i) {
      if (s[i] <= tol) continue;
      const double d2 = applied_delta2(p, s[i], delta2);
      const double c = s[i] / (s[i] * s[i] + d2) * U.col(i).head(nr).dot(yb_.head(nr));
      for (int k = 0; k < ncols_; ++k) u_[block_cols_[k]] += c * V(k, i);
      if (D && p.damping == SolverParams::Damping::Each) add_outer(*D, d2, [&](int k) { return V(k, i); });
    }
    if (D && p.damping == SolverParams::Damping::Smallest)
      for (int k = 0; k < ncols_; ++k) (*D)(block_cols_[k], block_cols_[k]) += delta2;
    return;
  }
  // Normal equations: B^T B = V S^2 V^T (tall) or B B^T = U S^2 U^T (wide), the smaller one.
  const auto Bb = B_.topRows(nr);
  const bool tall = nr >= ncols_;
  if (tall) normal_.noalias() = Bb.transpose() * Bb;
  else normal_.noalias() = Bb * Bb.transpose();
  eig_.compute(normal_);
  const auto& lam = eig_.eigenvalues();  // ascending
  const auto& E = eig_.eigenvectors();
  const Eigen::Index m = lam.size();
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1> s(m);
  for (Eigen::Index i = 0; i < m; ++i) s[i] = std::sqrt(std::max(0.0, lam[m - 1 - i]));  // descending
  const double smax = m ? s[0] : 0.0;
  const double ztol = std::max(p.zero_tol, 1e-7);
  const double delta2 = damping_for(p, s, smax, ztol);
  const double tol = ztol * std::max(smax, 1e-300);
  if (tall) {
    // u = V diag(1 / (s^2 + d^2)) V^T B^T y
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1> g = Bb.transpose() * yb_.head(nr);
    for (Eigen::Index i = 0; i < m; ++i) {
      const double si = s[i];
      if (si <= tol) continue;
      const auto v = E.col(m - 1 - i);
      const double d2 = applied_delta2(p, si, delta2);
      const double c = v.dot(g) / (si * si + d2);
      for (int k = 0; k < ncols_; ++k) u_[block_cols_[k]] += c * v[k];
      if (D && p.damping == SolverParams::Damping::Each) add_outer(*D, d2, [&](int k) { return v[k]; });
    }
  } else {
    // u = B^T U diag(1 / (s^2 + d^2)) U^T y
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1> z = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1>::Zero(nr);
    for (Eigen::Index i = 0; i < m; ++i) {
      const double si = s[i];
      if (si <= tol) continue;
      const auto uvec = E.col(m - 1 - i);
      const double d2 = applied_delta2(p, si, delta2);
      z += (uvec.dot(yb_.head(nr)) / (si * si + d2)) * uvec;
      if (D && p.damping == SolverParams::Damping::Each) {
        // The right singular vector v_i = B^T u_i / s_i.
        const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1> v = Bb.transpose() * uvec / si;
        add_outer(*D, d2, [&](int k) { return v[k]; });
      }
    }
    const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1> ub = Bb.transpose() * z;
    for (int k = 0; k < ncols_; ++k) u_[block_cols_[k]] += ub[k];
  }
  if (D && p.damping == SolverParams::Damping::Smallest)
    for (int k = 0; k < ncols_; ++k) (*D)(block_cols_[k], block_cols_[k]) += delta2;
}

template <class V>
void DampedSolver::add_outer(JointMatrix& D, double d2, V&& v) const {
  if (d2 == 0.0) return;
  for (int a = 0; a < ncols_; ++a)
    for (int b = 0; b < ncols_; ++b) D(block_cols_[a], block_cols_[b]) += d2 * v(a) * v(b);
}

}  // namespace tg::control
