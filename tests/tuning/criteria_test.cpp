#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "tuning/criteria.h"

namespace tg::tuning {
namespace {

TEST(Criteria, FirstOrderStepResponse) {
  // y = 1 - exp(-(t - 1) / tau) after a step at t = 1 from 0 to 1.
  const double tau = 0.4;
  std::vector<double> t, y;
  for (int i = 0; i <= 8000; ++i) {
    t.push_back(i * 1e-3);
    y.push_back(t.back() < 1.0 ? 0.0 : 1.0 - std::exp(-(t.back() - 1.0) / tau));
  }
  const StepResponse r = step_response(t, y, 0.0, 1.0, 1.0, 0.02);
  EXPECT_NEAR(r.overshoot_pct, 0.0, 1e-12);
  EXPECT_TRUE(r.settled);
  EXPECT_NEAR(r.settling_time, tau * std::log(50.0), 2e-3);  // enters the 2 % band for good
  EXPECT_NEAR(r.steady_state_error, std::exp(-7.0 / tau), 1e-9);
}

TEST(Criteria, UnderdampedOvershoot) {
  const double zeta = 0.3, wn = 6.0, wd = wn * std::sqrt(1 - zeta * zeta);
  std::vector<double> t, y;
  for (int i = 0; i <= 10000; ++i) {
    const double s = i * 1e-3;
    t.push_back(s);
    y.push_back(2.0 + 0.5 * (1 - std::exp(-zeta * wn * s) * (std::cos(wd * s) + zeta / std::sqrt(1 - zeta * zeta) * std::sin(wd * s))));
  }
  const StepResponse r = step_response(t, y, 2.0, 2.5, 0.0, 0.02);
  EXPECT_NEAR(r.overshoot_pct, 100.0 * std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta)), 0.01);
  // A downward step mirrors it.
  for (double& v : y) v = 4.0 - v;
  EXPECT_NEAR(step_response(t, y, 2.0, 1.5, 0.0, 0.02).overshoot_pct, 100.0 * std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta)), 0.01);
}

TEST(Criteria, NeverSettledAndBadInput) {
  const std::vector<double> t = {0, 1, 2}, y = {0, 0.5, 0.6};
  const StepResponse r = step_response(t, y, 0.0, 1.0, 0.0);
  EXPECT_FALSE(r.settled);
  EXPECT_DOUBLE_EQ(r.settling_time, 2.0);
  EXPECT_THROW(step_response(t, std::vector<double>{0, 1}, 0, 1, 0), Error);
  const std::vector<double> nan = {0, std::nan(""), 1};
  EXPECT_TRUE(std::isinf(step_response(t, nan, 0.0, 1.0, 0.0).steady_state_error));
  // A step after the last sample: nothing to judge, an error (it was "settled" at once).
  try {
    step_response(t, y, 0.0, 1.0, 5.0);
    ADD_FAILURE() << "no error for a step after the samples";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no sample at or after the step"), std::string::npos) << e.what();
  }
  // Times out of order or not finite, a negative band, a NaN target: errors, not a settling time.
  auto message = [&](const std::vector<double>& tt, double target, double band) {
    try {
      step_response(tt, y, 0.0, target, 0.0, band);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({0, 2, 1}, 1.0, 0.02).find("the times must not decrease (time 3 = 1 s is before time 2"),
            std::string::npos);
  EXPECT_NE(message({0, std::nan(""), 2}, 1.0, 0.02).find("time 2 is not a finite number"), std::string::npos);
  EXPECT_NE(message(t, 1.0, -0.1).find("band and band_min must be finite and at least 0"), std::string::npos);
  EXPECT_NE(message(t, std::nan(""), 0.02).find("start, target and t_step must be finite"), std::string::npos);
  EXPECT_NO_THROW(step_response(std::vector<double>{0, 1, 1}, y, 0.0, 1.0, 0.0));  // equal times are in order
}

TEST(Criteria, Rms) {
  EXPECT_DOUBLE_EQ(rms(std::vector<double>{3, -4, 0, 0}), 2.5);
  EXPECT_TRUE(std::isnan(rms(std::vector<double>{})));  // nothing measured: the fitness maps it to 0, the worst
}

TEST(Fitness, SigmoidMapsAndRegularization) {
  CriterionMap err{"e", 0.01, 0.002, false}, dist{"d", 0.05, 0.01, true};
  EXPECT_DOUBLE_EQ(err(0.01), 0.5);
  EXPECT_GT(err(0.0), 0.99);
  EXPECT_LT(err(0.03), 0.01);
  EXPECT_DOUBLE_EQ(dist(0.05), 0.5);
  EXPECT_GT(dist(0.2), 0.99);
  EXPECT_EQ(err(std::nan("")), 0.0);
  EXPECT_DOUBLE_EQ(regularization(1.0), 1.0);
  EXPECT_DOUBLE_EQ(regularization(0.5), std::exp(-1.0));
  EXPECT_DOUBLE_EQ(regularization(0.0), 0.0);
}

TEST(Fitness, HandComputedGlobalFitness) {
  FitnessSpec spec;
  spec.criteria = {{"a", 0.0, 1.0, false}, {"b", 0.0, 1.0, false}, {"c", 0.0, 1.0, true}};
  spec.subtasks = {{"s", 0.2, {"a", "b"}}, {"k", 0.3, {"c"}}};
  // raw 0 maps to 0.5 for all three: f_s = 0.5, f_k = 0.5, xi = exp(-1), f = xi (0.1 + 0.15).
  Fitness f = fitness(spec, std::vector<double>{0, 0, 0});
  EXPECT_DOUBLE_EQ(f.subtask[0], 0.5);
  EXPECT_DOUBLE_EQ(f.subtask[1], 0.5);
  EXPECT_DOUBLE_EQ(f.xi, std::exp(-1.0));
  EXPECT_DOUBLE_EQ(f.total, std::exp(-1.0) * 0.25);
  spec.regularize = false;
  f = fitness(spec, std::vector<double>{0, 0, 0});
  EXPECT_DOUBLE_EQ(f.total, 0.25);
  // A subtask at exactly 0 gives f = 0 with the regularization on.
  spec.regularize = true;
  spec.criteria[2].slope = 1e-300;
  f = fitness(spec, std::vector<double>{0, 0, -1});
  EXPECT_EQ(f.subtask[1], 0.0);
  EXPECT_EQ(f.total, 0.0);
}

TEST(Fitness, SpecErrors) {
  FitnessSpec spec;
  spec.criteria = {{"a", 0.0, 1.0, false}};
  spec.subtasks = {{"s", 0.2, {"b"}}};
  EXPECT_THROW(validate(spec), Error);
  spec.subtasks = {{"s", -1, {"a"}}};
  EXPECT_THROW(validate(spec), Error);
  spec.subtasks = {{"s", 1, {"a"}}};
  spec.criteria[0].slope = 0;
  EXPECT_THROW(validate(spec), Error);
  spec.criteria[0].slope = 1;
  EXPECT_NO_THROW(validate(spec));
  EXPECT_THROW(fitness(spec, std::vector<double>{1, 2}), Error);
}

}  // namespace
}  // namespace tg::tuning
