#pragma once
// Quality criteria and fitness of the paper's section 3.4: raw criteria from signals (step
// response, RMS, minimum distance), Eq. 9's sigmoid map to [0, 1] (1 = best), subtask fitness as
// the mean of its criteria (Eq. 13), and the global fitness of Eq. 12 with the regularization
// term xi of Eq. 10.
#include <span>
#include <string>
#include <vector>

namespace tg::tuning {

struct StepResponse {
  double steady_state_error = 0.0;  // |y_end - target| (units of y)
  double overshoot_pct = 0.0;       // largest excursion beyond the target, % of the step
  double settling_time = 0.0;       // from the step until |y - target| stays within the band (s)
  bool settled = false;             // false: never settled (settling_time = the remaining time)
};

// `y` sampled at times `t`; the step goes from `start` to `target` at `t_step`. The band is
// max(band_fraction * |target - start|, band_min). tg::Error for mismatched or empty input, times
// that are not finite or decrease, a start, target, t_step or band that is not finite (or a
// band below 0), and samples that end before the step (nothing to judge).
StepResponse step_response(std::span<const double> t, std::span<const double> y, double start, double target,
                           double t_step, double band_fraction = 0.02, double band_min = 0.0);

// Root mean square; NaN for no values (nothing measured: a fitness maps it to 0, the worst).
double rms(std::span<const double> v);

// Eq. 9: 1 / (1 + exp((x - centre) / slope)) when lower raw values are better, mirrored when
// higher ones are (a minimum distance). NaN maps to 0.
struct CriterionMap {
  std::string name;
  double centre = 0.0;
  double slope = 1.0;  // > 0, in the criterion's units
  bool higher_is_better = false;
  double operator()(double raw) const;
};

struct Subtask {
  std::string name;
  double weight = 0.0;                // alpha_i of Eq. 12
  std::vector<std::string> criteria;  // names of CriterionMap entries; f^i is their mean (Eq. 13)
};

struct FitnessSpec {
  std::vector<CriterionMap> criteria;
  std::vector<Subtask> subtasks;
  bool regularize = true;  // the xi term of Eq. 10
};
// tg::Error when a subtask names an unknown criterion, a slope is not positive, or weights are negative.
void validate(const FitnessSpec& spec);

// Eq. 10: exp(-(1 - m) / m) for m = min f_i > 0, else 0.
double regularization(double min_subtask_fitness);

struct Fitness {
  std::vector<double> mapped;   // per criterion of the spec, in [0, 1]
  std::vector<double> subtask;  // f^i
  double xi = 1.0;
  double total = 0.0;           // f of Eq. 12
};

// `raw` holds one value per criterion of the spec, in the spec's order.
Fitness fitness(const FitnessSpec& spec, std::span<const double> raw);

}  // namespace tg::tuning
