#include "control/motion.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace tg::control {

Pose reference_at(const MotionGenerator& g, double t) {
  if (const auto* f = std::get_if<FixedPose>(&g)) return f->X;
  if (const auto* s = std::get_if<StepInput>(&g)) return t < s->t_step ? s->before : s->after;
  if (const auto* w = std::get_if<Waypoints>(&g)) {
    if (t <= w->times.front()) return w->poses.front();
    if (t >= w->times.back()) return w->poses.back();
    const auto it = std::upper_bound(w->times.begin(), w->times.end(), t);
    const std::size_t k = static_cast<std::size_t>(it - w->times.begin());
    const double a = (t - w->times[k - 1]) / (w->times[k] - w->times[k - 1]);
    const Pose& A = w->poses[k - 1];
    const Pose& B = w->poses[k];
    const Quat qa(A.linear()), qb(B.linear());
    return make_pose((1.0 - a) * A.translation() + a * B.translation(), qa.slerp(a, qb).toRotationMatrix());
  }
  const auto& c = std::get<Circle>(g);
  const double th = c.phase + 2.0 * M_PI * t / c.period;
  return make_pose(c.centre + c.radius * (std::cos(th) * c.u + std::sin(th) * c.v), c.R);
}

void validate(const MotionGenerator& g, const std::string& task) {
  auto fail = [&](const std::string& why) { throw Error("task '" + task + "': " + why); };
  if (const auto* f = std::get_if<FixedPose>(&g)) {
    if (!all_finite(f->X)) fail("reference pose has a non-finite value");
  } else if (const auto* s = std::get_if<StepInput>(&g)) {
    if (!all_finite(s->before) || !all_finite(s->after) || !std::isfinite(s->t_step)) fail("step has a non-finite value");
  } else if (const auto* w = std::get_if<Waypoints>(&g)) {
    if (w->poses.empty() || w->poses.size() != w->times.size()) fail("waypoints need as many times as poses (at least one)");
    for (std::size_t k = 0; k < w->poses.size(); ++k) {
      if (!all_finite(w->poses[k]) || !std::isfinite(w->times[k])) fail("waypoint " + std::to_string(k + 1) + " is not finite");
      if (k > 0 && !(w->times[k] > w->times[k - 1])) fail("waypoint times must increase");
    }
  } else {
    const auto& c = std::get<Circle>(g);
    if (!(std::isfinite(c.period) && c.period > 0.0)) fail("circle period must be > 0");
    if (!(std::isfinite(c.radius) && c.radius >= 0.0)) fail("circle radius must be >= 0");
    if (!c.centre.allFinite() || std::abs(c.u.norm() - 1.0) > 1e-9 || std::abs(c.v.norm() - 1.0) > 1e-9 ||
        std::abs(c.u.dot(c.v)) > 1e-9)
      fail("circle axes must be orthogonal unit vectors");
  }
}

Circle circle_from(const Pose& start, const Vec3& normal, double radius, double period) {
  Circle c;
  const Vec3 n = normal.normalized();
  // u points from the centre to the start, so the circle passes through the start at t = 0.
  const Vec3 other = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  c.u = n.cross(other).normalized();
  c.v = n.cross(c.u);
  c.radius = radius;
  c.period = period;
  c.centre = start.translation() - radius * c.u;
  c.R = start.linear();
  return c;
}

}  // namespace tg::control
