#include "control/controller.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace tg::control {
namespace {

// Rotation from actual to reference, as a rotation vector in the world (base) frame (Eq. 1).
Vec3 rotation_error(const Mat3& R_a, const Mat3& R_r) {
  const Eigen::AngleAxisd aa(R_a.transpose() * R_r);
  return R_a * (aa.axis() * aa.angle());
}

Vec6 clamp6(const Vec6& y, const Vec6& ybar) { return y.cwiseMax(-ybar).cwiseMin(ybar); }

void check_gains(const Vec6& kp, const Vec6& ybar, const Vec6& w, const std::string& name) {
  if (!kp.allFinite() || (kp.array() < 0.0).any()) throw Error("task '" + name + "': kp must be finite and >= 0");
  if (!ybar.allFinite() || (ybar.array() < 0.0).any()) throw Error("task '" + name + "': ybar must be finite and >= 0");
  if (!w.allFinite() || (w.array() < 0.0).any()) throw Error("task '" + name + "': w must be finite and >= 0");
}

}  // namespace

double avoidance_sigmoid(double d, double d0, double alpha) {
  return 1.0 / (1.0 + std::exp(alpha * (1.0 - 2.0 * (d0 - d) / d0)));
}

double avoidance_weight(double d, double d0) {
  if (d >= d0) return 0.0;
  return std::clamp((d0 - d) / d0, 0.0, 1.0);
}

const char* avoidance_method_name(AvoidanceMethod m) { return m == AvoidanceMethod::Field ? "field" : "damper"; }

AvoidanceMethod parse_avoidance_method(const std::string& name) {
  if (name == "field") return AvoidanceMethod::Field;
  if (name == "damper") return AvoidanceMethod::Damper;
  throw Error("avoidance '" + name + "' is not one of field (the paper's potential field), damper (velocity dampers in a QP)");
}

void validate(const ControllerParams& p) {
  validate(p.solver);
  if (!(std::isfinite(p.damper.acceleration) && p.damper.acceleration >= 0.0))
    throw Error("controller: acceleration must be >= 0 (0: no acceleration bound)");
  if (!(std::isfinite(p.damper.rho) && p.damper.rho > 0.0)) throw Error("controller: rho must be > 0");
  if (!(std::isfinite(p.limits.position_margin) && p.limits.position_margin > 0.0))
    throw Error("controller: position_margin must be > 0");
  if (!(std::isfinite(p.limits.velocity_scale) && p.limits.velocity_scale > 0.0 && p.limits.velocity_scale <= 1.0))
    throw Error("controller: velocity_scale must be in (0, 1]");
}

Controller::Controller(const model::KinematicTree& tree, const VecX& q_lower, const VecX& q_upper, const VecX& qd_max,
                       const ControllerParams& params)
    : tree_(tree), q_lower_(q_lower), q_upper_(q_upper), qd_max_(qd_max), params_(params), solver_(tree.dof()),
      qp_(std::min(tree.dof() + 1, kMaxQpVars)) {
  validate(params_);
  J_.resize(6, tree.dof());
  J2_.resize(6, tree.dof());
  u_.setZero(tree.dof());
  const int nv = qp_.vars();
  qp_G_.setZero(nv, nv);
  qp_C_.setZero(kMaxQpRows, nv);
  qp_a_.setZero(nv);
  qp_b_.setZero(kMaxQpRows);
  u_prev_.setZero(tree.dof());
  link_input_.assign(static_cast<std::size_t>(tree.link_count()), -1);
  damper_link_.assign(static_cast<std::size_t>(kMaxQpRows), -1);
  given_way_.assign(static_cast<std::size_t>(tree.link_count()), 0);
}

int Controller::find_task(const std::string& name) const {
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == name) return static_cast<int>(i);
  return -1;
}

int Controller::add_pose_task(const PoseTaskSpec& spec) {
  if (spec.name.empty() || find_task(spec.name) >= 0) throw Error("task name '" + spec.name + "' is empty or used twice");
  if (spec.link < 0 || spec.link >= tree_.link_count()) throw Error("task '" + spec.name + "': no such link");
  check_gains(spec.kp, spec.ybar, spec.w, spec.name);
  validate(spec.reference, spec.name);
  kinds_.push_back(Kind::Pose);
  names_.push_back(spec.name);
  slot_.push_back(static_cast<int>(pose_.size()));
  pose_.push_back(spec);
  reports_.emplace_back();
  return task_count() - 1;
}

int Controller::add_keep_parallel(const KeepParallelSpec& spec) {
  if (spec.name.empty() || find_task(spec.name) >= 0) throw Error("task name '" + spec.name + "' is empty or used twice");
  if (spec.link < 0 || spec.other < 0 || spec.link >= tree_.link_count() || spec.other >= tree_.link_count() ||
      spec.link == spec.other)
    throw Error("task '" + spec.name + "': needs two different links");
  check_gains(spec.kp, spec.ybar, spec.w, spec.name);
  kinds_.push_back(Kind::Keep);
  names_.push_back(spec.name);
  slot_.push_back(static_cast<int>(keep_.size()));
  keep_.push_back(spec);
  keep_offset_.push_back(Pose::Identity());
  keep_captured_.push_back(false);
  reports_.emplace_back();
  return task_count() - 1;
}

int Controller::add_avoidance(const AvoidSpec& spec) {
  if (spec.name.empty() || find_task(spec.name) >= 0) throw Error("task name '" + spec.name + "' is empty or used twice");
  for (int l : spec.links)
    if (l < 0 || l >= tree_.link_count()) throw Error("task '" + spec.name + "': no such link");
  if (!(std::isfinite(spec.d0) && spec.d0 > 0.0)) throw Error("task '" + spec.name + "': d0 must be > 0");
  if (!(std::isfinite(spec.alpha) && spec.alpha > 0.0)) throw Error("task '" + spec.name + "': alpha must be > 0");
  // ds matters to the velocity dampers only; the field ignores it.
  if (!(std::isfinite(spec.ds) && spec.ds >= 0.0))
    throw Error("task '" + spec.name + "': ds must be >= 0");
  if (params_.avoidance == AvoidanceMethod::Damper && !(spec.ds < spec.d0))
    throw Error("task '" + spec.name + "': ds must be >= 0 and below d0 (" + std::to_string(spec.d0) + ")");
  if (!(std::isfinite(spec.xi) && spec.xi > 0.0)) throw Error("task '" + spec.name + "': xi must be > 0");
  if (!spec.kp.allFinite() || (spec.kp.array() < 0.0).any() || !spec.ybar.allFinite() || (spec.ybar.array() < 0.0).any())
    throw Error("task '" + spec.name + "': kp and ybar must be finite and >= 0");
  kinds_.push_back(Kind::Avoid);
  names_.push_back(spec.name);
  slot_.push_back(static_cast<int>(avoid_.size()));
  avoid_.push_back(spec);
  reports_.emplace_back();
  return task_count() - 1;
}

double Controller::parameter(const std::string& task, const std::string& name) const {
  const int t = find_task(task);
  if (t < 0) throw Error("unknown task '" + task + "'");
  const std::size_t s = static_cast<std::size_t>(slot_[static_cast<std::size_t>(t)]);
  switch (kinds_[static_cast<std::size_t>(t)]) {
    case Kind::Pose:
    case Kind::Keep: {
      const bool pose = kinds_[static_cast<std::size_t>(t)] == Kind::Pose;
      if (name == "kp") return pose ? pose_[s].kp[0] : keep_[s].kp[0];
      if (name == "ybar") return pose ? pose_[s].ybar[0] : keep_[s].ybar[0];
      if (name == "w") return pose ? pose_[s].w[0] : keep_[s].w[0];
      throw Error("task '" + task + "' has no parameter '" + name + "' (kp, ybar, w)");
    }
    case Kind::Avoid: {
      const AvoidSpec& a = avoid_[s];
      if (name == "kp") return a.kp[0];
      if (name == "ybar") return a.ybar[0];
      if (name == "d0") return a.d0;
      if (name == "alpha") return a.alpha;
      if (name == "ds") return a.ds;
      if (name == "xi") return a.xi;
      throw Error("task '" + task + "' has no parameter '" + name + "' (kp, ybar, d0, alpha, ds, xi)");
    }
  }
  return 0.0;
}

void Controller::set_parameter(const std::string& task, const std::string& name, double value) {
  const int t = find_task(task);
  if (t < 0) {
    std::string known;
    for (const auto& n : names_) known += (known.empty() ? "" : ", ") + n;
    throw Error("unknown task '" + task + "'; tasks are: " + (known.empty() ? std::string("none") : known));
  }
  if (!std::isfinite(value) || value < 0.0) throw Error("task '" + task + "': " + name + " must be a finite number >= 0");
  const std::size_t s = static_cast<std::size_t>(slot_[static_cast<std::size_t>(t)]);
  switch (kinds_[static_cast<std::size_t>(t)]) {
    case Kind::Pose:
    case Kind::Keep: {
      Vec6& kp = kinds_[static_cast<std::size_t>(t)] == Kind::Pose ? pose_[s].kp : keep_[s].kp;
      Vec6& ybar = kinds_[static_cast<std::size_t>(t)] == Kind::Pose ? pose_[s].ybar : keep_[s].ybar;
      Vec6& w = kinds_[static_cast<std::size_t>(t)] == Kind::Pose ? pose_[s].w : keep_[s].w;
      if (name == "kp") kp.setConstant(value);
      else if (name == "ybar") ybar.setConstant(value);
      else if (name == "w") w.setConstant(value);
      else throw Error("task '" + task + "' has no parameter '" + name + "' (kp, ybar, w)");
      break;
    }
    case Kind::Avoid: {
      AvoidSpec& a = avoid_[s];
      if (name == "kp") a.kp.setConstant(value);
      else if (name == "ybar") a.ybar.setConstant(value);
      else if (name == "d0") {
        if (value <= 0.0) throw Error("task '" + task + "': d0 must be > 0");
        if (params_.avoidance == AvoidanceMethod::Damper && value <= a.ds)
          throw Error("task '" + task + "': d0 must be above ds (" + std::to_string(a.ds) + ") with the velocity dampers");
        a.d0 = value;
      } else if (name == "alpha") {
        if (value <= 0.0) throw Error("task '" + task + "': alpha must be > 0");
        a.alpha = value;
      } else if (name == "ds") {
        if (!(value >= 0.0)) throw Error("task '" + task + "': ds must be >= 0");
        if (params_.avoidance == AvoidanceMethod::Damper && value >= a.d0)
          throw Error("task '" + task + "': ds must be below d0 (" + std::to_string(a.d0) + ")");
        a.ds = value;
      } else if (name == "xi") {
        if (value <= 0.0) throw Error("task '" + task + "': xi must be > 0");
        a.xi = value;
      } else {
        throw Error("task '" + task + "' has no parameter '" + name + "' (kp, ybar, d0, alpha, ds, xi)");
      }
      break;
    }
  }
}

void Controller::set_reference(int task, const MotionGenerator& reference) {
  if (task < 0 || task >= task_count() || kinds_[static_cast<std::size_t>(task)] != Kind::Pose)
    throw Error("set_reference: not a pose task");
  validate(reference, names_[static_cast<std::size_t>(task)]);
  pose_[static_cast<std::size_t>(slot_[static_cast<std::size_t>(task)])].reference = reference;
}

void Controller::reset_keep_parallel() { std::fill(keep_captured_.begin(), keep_captured_.end(), false); }

const VecX& Controller::update(double t, const VecX& q, const model::KinematicsData& kin, std::span<const AvoidInput> avoid) {
  solver_.clear();
  const bool dampers = params_.avoidance == AvoidanceMethod::Damper;
  if (dampers && tree_.dof() + 1 > kMaxQpVars)
    throw Error("controller: damper avoidance handles up to " + std::to_string(kMaxQpVars - 1) + " joints, this model has " +
                std::to_string(tree_.dof()));
  damper_rows_ = 0;
  // Nearest input per link (a link may have several volumes).
  for (std::size_t i = 0; i < avoid.size(); ++i) {
    const int l = avoid[i].link;
    if (l < 0 || l >= tree_.link_count()) continue;
    int& slot = link_input_[static_cast<std::size_t>(l)];
    if (slot < 0 || avoid[i].distance < avoid[static_cast<std::size_t>(slot)].distance) slot = static_cast<int>(i);
  }
  for (std::size_t k = 0; k < kinds_.size(); ++k) {
    TaskReport& rep = reports_[k];
    const std::size_t s = static_cast<std::size_t>(slot_[k]);
    if (kinds_[k] == Kind::Avoid) {
      const AvoidSpec& a = avoid_[s];
      rep = {};
      rep.distance = std::numeric_limits<double>::infinity();
      for (int l : a.links) {
        const int in = link_input_[static_cast<std::size_t>(l)];
        if (in < 0) continue;
        const AvoidInput& d = avoid[static_cast<std::size_t>(in)];
        rep.distance = std::min(rep.distance, d.distance);
        const double w = avoidance_weight(d.distance, a.d0);
        if (w <= 0.0) continue;
        ++rep.active;
        rep.weight = std::max(rep.weight, w);
        if (dampers) {
          // n^T J_p qd + s >= -xi (d - ds) / (d0 - ds): the slack s is the last variable.
          if (!(a.ds < a.d0))  // the method was switched to dampers after the task was made
            throw Error("task '" + a.name + "': ds must be below d0 (" + std::to_string(a.d0) + ") with the velocity dampers");
          if (damper_rows_ + 1 + 2 * tree_.dof() >= kMaxQpRows)
            throw Error("controller: more than " + std::to_string(kMaxQpRows - 1 - 2 * tree_.dof()) + " active damper rows");
          model::point_jacobian(tree_, kin, l, d.link_point, J_);
          qp_C_.row(damper_rows_).head(tree_.dof()).noalias() = d.away.transpose() * J_.topRows<3>();
          qp_C_(damper_rows_, tree_.dof()) = 1.0;
          qp_b_[damper_rows_] = -a.xi * (d.distance - a.ds) / (a.d0 - a.ds);
          damper_link_[static_cast<std::size_t>(damper_rows_)] = l;
          if (rep.active == 1) rep.y[0] = qp_b_[damper_rows_];
          ++damper_rows_;
          continue;
        }
        // Eq. 3: along (x_a - x_0) / d, which is `away` (also defined when touching).
        Eigen::Vector3d y = a.kp.cwiseProduct(d.away) * avoidance_sigmoid(d.distance, a.d0, a.alpha);
        y = y.cwiseMax(-a.ybar).cwiseMin(a.ybar);
        model::point_jacobian(tree_, kin, l, d.link_point, J_);
        // A named vector: an expression bound to Ref<const VectorXd> would be copied to the heap.
        const Eigen::Vector3d w3 = Eigen::Vector3d::Constant(w);
        solver_.add_rows(J_.topRows<3>(), y, w3, params_.solver.weight_outputs);
        if (rep.active == 1) rep.y.head<3>() = y;
      }
      continue;
    }
    int link;
    Pose X_r;
    Vec6 kp, ybar, w;
    if (kinds_[k] == Kind::Pose) {
      const PoseTaskSpec& p = pose_[s];
      link = p.link;
      X_r = reference_at(p.reference, t);
      kp = p.kp;
      ybar = p.ybar;
      w = p.w;
    } else {
      const KeepParallelSpec& p = keep_[s];
      link = p.link;
      const Pose& X_WO = kin.X_WL[static_cast<std::size_t>(p.other)];
      if (!keep_captured_[s]) {
        keep_offset_[s] = X_WO.inverse() * kin.X_WL[static_cast<std::size_t>(p.link)];
        keep_captured_[s] = true;
      }
      X_r = X_WO * keep_offset_[s];
      kp = p.kp;
      ybar = p.ybar;
      w = p.w;
    }
    const Pose& X_a = kin.X_WL[static_cast<std::size_t>(link)];
    rep.error.head<3>() = X_r.translation() - X_a.translation();
    rep.error.tail<3>() = rotation_error(X_a.linear(), X_r.linear());
    rep.y = clamp6(kp.cwiseProduct(rep.error), ybar);
    rep.weight = w.maxCoeff();
    model::point_jacobian(tree_, kin, link, X_a.translation(), J_);
    solver_.add_rows(J_, rep.y, w, params_.solver.weight_outputs);
  }
  for (std::size_t i = 0; i < avoid.size(); ++i)
    if (avoid[i].link >= 0 && avoid[i].link < tree_.link_count()) link_input_[static_cast<std::size_t>(avoid[i].link)] = -1;
  if (dampers) {
    solve_dampers(t, q);
  } else {
    const JointVector& u = solver_.solve(params_.solver);
    for (int i = 0; i < tree_.dof(); ++i) u_[i] = u[i];
  }
  apply_limits(q);
  u_prev_ = u_;
  t_prev_ = t;
  return u_;
}

void Controller::solve_dampers(double t, const VecX& q) {
  const int n = tree_.dof();
  // Objective: |A qd - y|^2 + qd^T D qd + mu |qd|^2 + rho s^2 (halved). D is Eq. 7's damping of
  // the same stack, block by block, as the field's solve applies it: without an active
  // constraint the QP's command is the field's damped least squares (to within mu), so the two
  // methods differ by their avoidance alone. mu, 1e-8 (1 + sigma_max^2), keeps the objective
  // strictly convex where D is 0 (no joint near a singularity, or lambda_max = 0) and the task
  // rows leave joints free (a redundant arm, an arm without tasks).
  const auto A = solver_.stacked();
  const auto y = solver_.outputs();
  solver_.solve(params_.solver, &qp_D_);
  const double smax = solver_.report().sigma_max;
  const double mu = 1e-8 * (1.0 + smax * smax);
  qp_G_.setZero();
  qp_G_.topLeftCorner(n, n).noalias() = A.transpose() * A;
  qp_G_.topLeftCorner(n, n) += qp_D_;
  for (int i = 0; i < n; ++i) qp_G_(i, i) += mu;
  qp_G_(n, n) = params_.damper.rho;
  qp_a_.head(n).noalias() = -(A.transpose() * y);
  qp_a_[n] = 0.0;
  int m = damper_rows_;
  // s >= 0.
  qp_C_.row(m).setZero();
  qp_C_(m, n) = 1.0;
  qp_b_[m++] = 0.0;
  // Joint bounds: speed, position (the speed allowed within position_margin of a limit, as
  // apply_limits), acceleration from the last command.
  const double dt = t_prev_ >= 0.0 && t > t_prev_ ? t - t_prev_ : 0.0;
  const double margin = params_.limits.position_margin, acc = params_.damper.acceleration;
  for (int i = 0; i < n; ++i) {
    double hi = params_.limits.velocity_scale * (std::isfinite(qd_max_[i]) ? qd_max_[i] : 1e3), lo = -hi;
    if (std::isfinite(q_upper_[i])) hi = std::min(hi, speed_toward_limit(i, q_upper_[i] - q[i], margin));
    if (std::isfinite(q_lower_[i])) lo = std::max(lo, -speed_toward_limit(i, q[i] - q_lower_[i], margin));
    if (acc > 0.0 && dt > 0.0) {
      const double ahi = std::min(hi, u_prev_[i] + acc * dt), alo = std::max(lo, u_prev_[i] - acc * dt);
      // Moving fast near a limit, the two can exclude each other: the position bound wins.
      if (alo <= ahi) {
        hi = ahi;
        lo = alo;
      }
    }
    lo = std::min(lo, hi);
    qp_C_.row(m).setZero();
    qp_C_(m, i) = 1.0;
    qp_b_[m++] = lo;
    qp_C_.row(m).setZero();
    qp_C_(m, i) = -1.0;
    qp_b_[m++] = -hi;
  }
  const QpReport& r = qp_.solve(qp_G_, qp_a_, qp_C_.topRows(m), qp_b_.head(m), 1e-9);
  std::fill(given_way_.begin(), given_way_.end(), 0);
  damper_ = {};
  damper_.rows = damper_rows_;
  damper_.status = r.status;
  damper_.active = r.active;
  if (r.status == QpStatus::Optimal) {
    for (int i = 0; i < n; ++i) u_[i] = qp_.x()[i];
    damper_.slack = std::max(0.0, qp_.x()[n]);
    damper_.infeasible = damper_.slack > 1e-6;
    if (damper_.infeasible) {
      // The active damper rows hold with the slack: n^T J qd + s = b, so n^T J qd = b - s < b.
      for (int k = 0; k < damper_rows_; ++k)
        if (qp_.multipliers()[k] > 0.0) given_way_[static_cast<std::size_t>(damper_link_[static_cast<std::size_t>(k)])] = 1;
    }
  } else {
    u_.setZero();  // no command satisfies the joint bounds themselves: stop
    damper_.failed = true;
    damper_.infeasible = damper_rows_ > 0;
    for (int k = 0; k < damper_rows_; ++k) given_way_[static_cast<std::size_t>(damper_link_[static_cast<std::size_t>(k)])] = 1;
  }
  for (char g : given_way_) damper_.given_way += g;
}

double Controller::speed_toward_limit(int i, double room, double margin) const {
  const double vmax = std::isfinite(qd_max_[i]) ? qd_max_[i] : 1e3;
  return vmax * std::max(0.0, room / margin);
}

void Controller::apply_limits(const VecX& q) {
  position_clipped_ = false;
  const double m = params_.limits.position_margin;
  for (int i = 0; i < u_.size(); ++i) {
    if (!std::isfinite(u_[i])) u_[i] = 0.0;
    // Within the margin the speed towards the limit falls linearly to 0 at the limit.
    if (u_[i] > 0.0 && std::isfinite(q_upper_[i])) {
      const double cap = speed_toward_limit(i, q_upper_[i] - q[i], m);
      if (u_[i] > cap) {
        u_[i] = cap;
        position_clipped_ = true;
      }
    } else if (u_[i] < 0.0 && std::isfinite(q_lower_[i])) {
      const double cap = speed_toward_limit(i, q[i] - q_lower_[i], m);
      if (-u_[i] > cap) {
        u_[i] = -cap;
        position_clipped_ = true;
      }
    }
  }
  double scale = 1.0;
  for (int i = 0; i < u_.size(); ++i) {
    const double vmax = params_.limits.velocity_scale * (std::isfinite(qd_max_[i]) ? qd_max_[i] : 1e3);
    if (std::abs(u_[i]) > vmax) scale = std::min(scale, vmax / std::abs(u_[i]));
  }
  velocity_scaled_ = scale < 1.0;
  if (velocity_scaled_) u_ *= scale;
}

}  // namespace tg::control
