#include "tuning/criteria.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace tg::tuning {

StepResponse step_response(std::span<const double> t, std::span<const double> y, double start, double target,
                           double t_step, double band_fraction, double band_min) {
  if (t.size() != y.size() || t.empty()) throw Error("step response: times and values must be non-empty and of equal length");
  // The settling time is read off the times: they must be finite and in order.
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i])) throw Error("step response: time " + std::to_string(i + 1) + " is not a finite number");
    if (i > 0 && t[i] < t[i - 1])
      throw Error("step response: the times must not decrease (time " + std::to_string(i + 1) + " = " + number_text(t[i]) +
                  " s is before time " + std::to_string(i) + " = " + number_text(t[i - 1]) + " s)");
  }
  if (!std::isfinite(start) || !std::isfinite(target) || !std::isfinite(t_step))
    throw Error("step response: start, target and t_step must be finite numbers");
  if (!std::isfinite(band_fraction) || band_fraction < 0.0 || !std::isfinite(band_min) || band_min < 0.0)
    throw Error("step response: band and band_min must be finite and at least 0 (band " + number_text(band_fraction) +
                ", band_min " + number_text(band_min) + ")");
  // Judged on the samples from the step on: without any, nothing was measured (not "settled").
  if (!(t.back() >= t_step))
    throw Error("step response: no sample at or after the step (t_step = " + number_text(t_step) + " s; the samples end at " +
                number_text(t.back()) + " s)");
  StepResponse r;
  const double step = target - start;
  const double band = std::max(band_fraction * std::abs(step), band_min);
  r.steady_state_error = std::abs(y.back() - target);
  double over = 0.0;
  std::size_t last_outside = 0;
  bool any_outside = false;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < t_step) continue;
    if (!std::isfinite(y[i])) {
      r.steady_state_error = std::numeric_limits<double>::infinity();
      r.settled = false;
      r.settling_time = t.back() - t_step;
      r.overshoot_pct = std::numeric_limits<double>::infinity();
      return r;
    }
    // Excursion past the target in the step's direction.
    const double past = step >= 0.0 ? y[i] - target : target - y[i];
    over = std::max(over, past);
    if (std::abs(y[i] - target) > band) {
      last_outside = i;
      any_outside = true;
    }
  }
  r.overshoot_pct = std::abs(step) > 0.0 ? 100.0 * over / std::abs(step) : 0.0;
  if (!any_outside) {
    r.settled = true;
    r.settling_time = 0.0;
  } else if (last_outside + 1 < t.size()) {
    r.settled = true;
    r.settling_time = t[last_outside + 1] - t_step;
  } else {
    r.settled = false;
    r.settling_time = t.back() - t_step;
  }
  return r;
}

double rms(std::span<const double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();  // nothing measured, not a perfect 0
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

double CriterionMap::operator()(double raw) const {
  if (std::isnan(raw)) return 0.0;
  const double z = (raw - centre) / slope;
  return 1.0 / (1.0 + std::exp(higher_is_better ? -z : z));
}

void validate(const FitnessSpec& spec) {
  for (const auto& c : spec.criteria)
    if (!(std::isfinite(c.slope) && c.slope > 0.0) || !std::isfinite(c.centre))
      throw Error("fitness: criterion '" + c.name + "' needs a finite centre and a slope > 0");
  if (spec.subtasks.empty()) throw Error("fitness: needs at least one subtask");
  for (const auto& s : spec.subtasks) {
    if (!(std::isfinite(s.weight) && s.weight >= 0.0)) throw Error("fitness: subtask '" + s.name + "' needs a weight >= 0");
    if (s.criteria.empty()) throw Error("fitness: subtask '" + s.name + "' has no criteria");
    for (const auto& n : s.criteria) {
      bool found = false;
      for (const auto& c : spec.criteria) found = found || c.name == n;
      if (!found) throw Error("fitness: subtask '" + s.name + "' names an unknown criterion '" + n + "'");
    }
  }
}

double regularization(double m) { return m > 0.0 ? std::exp(-(1.0 - m) / m) : 0.0; }

Fitness fitness(const FitnessSpec& spec, std::span<const double> raw) {
  if (raw.size() != spec.criteria.size())
    throw Error("fitness: " + std::to_string(raw.size()) + " criteria given, the spec has " + std::to_string(spec.criteria.size()));
  Fitness f;
  for (std::size_t i = 0; i < raw.size(); ++i) f.mapped.push_back(spec.criteria[i](raw[i]));
  double min_f = 1.0, sum = 0.0;
  for (const auto& s : spec.subtasks) {
    double acc = 0.0;
    for (const auto& n : s.criteria)
      for (std::size_t i = 0; i < spec.criteria.size(); ++i)
        if (spec.criteria[i].name == n) acc += f.mapped[i];
    const double fi = acc / static_cast<double>(s.criteria.size());
    f.subtask.push_back(fi);
    min_f = std::min(min_f, fi);
    sum += s.weight * fi;
  }
  f.xi = spec.regularize ? regularization(min_f) : 1.0;
  f.total = f.xi * sum;
  return f;
}

}  // namespace tg::tuning
