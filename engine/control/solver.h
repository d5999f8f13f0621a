#pragma once
// The paper's Eq. 5-7: stack weighted task Jacobians and outputs, u = A+ y by SVD with damping
// (Maciejewski & Klein / Chiaverini): no damping while the smallest singular value that matters
// is above eps, rising smoothly to lambda_max as it approaches zero. Singular values of rows
// that carry no weight are structural zeros and do not count. Rows and joints that do not
// interact (the two arms, when no task couples them) form separate blocks, each solved and
// damped on its own: one arm near a singularity does not slow the other. All storage is
// fixed-capacity: solving allocates nothing.
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "core/types.h"

namespace tg::control {

constexpr int kMaxRows = 96;  // stacked task rows
constexpr int kMaxDof = 32;   // joints

using StackMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxRows, kMaxDof>;
using StackVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRows, 1>;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1>;
using JointMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDof, kMaxDof>;

struct SolverParams {
  double eps = 0.05;        // singular value below which damping starts
  double lambda_max = 0.1;  // damping as the singular value reaches zero
  double zero_tol = 1e-9;   // relative to the largest: smaller singular values are structural
  // true: rows and outputs are weighted, W (J u - y), the weighted least-squares reading of
  // Eq. 5. false: Eq. 5 as printed, W J u = y (outputs unweighted).
  bool weight_outputs = true;
  // How each block's singular values and vectors are found: Eigen's JacobiSVD of the block, or
  // the symmetric eigen-decomposition of its normal matrix (the same V and sigma, several times
  // faster on these sizes; singular values below 1e-7 of the largest count as zero there).
  enum class Method { Svd, NormalEquations } method = Method::NormalEquations;
  // Which singular values the damping of Eq. 7 acts on. Smallest: the paper's reading, one
  // delta from the smallest singular value that matters, applied to all of them. Each: every
  // singular value below eps gets its own delta_i^2 = (1 - (sigma_i / eps)^2) lambda_max^2, so a
  // task that enters with a tiny weight (an avoidance row at the edge of d0) is damped on its
  // own and the command of the other tasks stays continuous.
  enum class Damping { Smallest, Each } damping = Damping::Smallest;
};
void validate(const SolverParams& p);
// "smallest" or "each"; tg::Error explaining both for anything else.
SolverParams::Damping parse_damping(const std::string& name);

struct SolverReport {
  int rows = 0;               // stacked rows with non-zero weight
  double sigma_min = 0.0;     // smallest singular value that matters (0 when none)
  double sigma_max = 0.0;
  double damping = 0.0;       // delta of Eq. 7 for the smallest singular value (the largest over the blocks)
  int rank = 0;               // singular values above the structural tolerance
  int blocks = 0;             // independent groups of joints solved separately
};

class DampedSolver {
 public:
  explicit DampedSolver(int dof);
  void clear();
  // Appends rows w_i * J_i (one per row of J) and outputs w_i * y_i; rows with w = 0 are skipped.
  // tg::Error when the stack would exceed kMaxRows.
  void add_rows(const Eigen::Ref<const Eigen::MatrixXd>& J, const Eigen::Ref<const Eigen::VectorXd>& y,
                const Eigen::Ref<const Eigen::VectorXd>& w, bool weight_outputs = true);
  // u = A+ y with the damping of Eq. 7. With `damping`, also the damping as a matrix D over the
  // joints, such that u = (A^T A + D)^-1 A^T y wherever A^T A + D is invertible: per block
  // delta^2 on its joints (Smallest: the classical damped least squares), or the sum of
  // delta_i^2 v_i v_i^T over its singular vectors (Each). The velocity dampers' QP takes it as
  // its regularization, so that without an active constraint it gives the field's command.
  const JointVector& solve(const SolverParams& p, JointMatrix* damping = nullptr);
  const SolverReport& report() const { return report_; }
  int dof() const { return dof_; }
  // The stacked (weighted) rows and outputs added since clear(): the velocity dampers' QP takes
  // them as its objective.
  int rows() const { return rows_; }
  auto stacked() const { return A_.topRows(rows_); }
  auto outputs() const { return y_.head(rows_); }

 private:
  void solve_block(const SolverParams& p, JointMatrix* damping);
  // D += d2 v v^T over the block's joints (v(k): the block's k-th entry).
  template <class V>
  void add_outer(JointMatrix& D, double d2, V&& v) const;
  template <class Values>
  double damping_for(const SolverParams& p, const Values& s, double smax, double zero_tol);

  int dof_;
  StackMatrix A_;
  StackVector y_;
  int rows_ = 0;
  // Per block: its rows and joints gathered into B_ / yb_.
  StackMatrix B_;
  StackVector yb_;
  int block_cols_[kMaxDof];
  int ncols_ = 0;
  Eigen::JacobiSVD<StackMatrix, Eigen::ColPivHouseholderQRPreconditioner> svd_;
  using SquareMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDof, kMaxDof>;
  SquareMatrix normal_;
  Eigen::SelfAdjointEigenSolver<SquareMatrix> eig_;
  JointVector u_;
  SolverReport report_;
};

}  // namespace tg::control
