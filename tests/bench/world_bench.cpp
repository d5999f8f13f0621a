// Physics step of the dual-arm world in both modes, and FK + all link Jacobians (14 joints).
#include <benchmark/benchmark.h>

#include <cmath>

#include "test_support.h"
#include "world/state.h"

namespace {

using namespace tg;

void step_world(benchmark::State& bs, world::SimMode mode) {
  const auto m = test::dual_arm_model(mode);
  world::State s(m);
  s.set_q(test::home_q());
  VecX u(14);
  long k = 0;
  for (auto _ : bs) {
    for (int i = 0; i < 14; ++i) u[i] = 0.3 * std::sin(0.002 * static_cast<double>(k) + i);
    s.command(u);
    s.step();
    ++k;
  }
  bs.counters["sim_s_per_wall_s"] = benchmark::Counter(static_cast<double>(k) * m->settings.dt(), benchmark::Counter::kIsRate);
}

void BM_StepDynamic(benchmark::State& bs) { step_world(bs, world::SimMode::Dynamic); }
void BM_StepKinematic(benchmark::State& bs) { step_world(bs, world::SimMode::Kinematic); }

void BM_FkAndAllLinkJacobians(benchmark::State& bs) {
  const auto m = test::dual_arm_model();
  model::KinematicsData d;
  d.resize(m->tree);
  Mat6X J(6, m->dof());
  VecX q = test::home_q();
  double sink = 0.0;
  for (auto _ : bs) {
    q[0] += 1e-6;
    model::forward_kinematics(m->tree, q, d);
    for (int l = 0; l < m->tree.link_count(); ++l) {
      model::point_jacobian(m->tree, d, l, d.X_WL[static_cast<std::size_t>(l)].translation(), J);
      sink += J(0, 0);
    }
  }
  const double total = sink;
  benchmark::DoNotOptimize(total);
  bs.counters["links"] = m->tree.link_count();
}

}  // namespace

BENCHMARK(BM_StepDynamic);
BENCHMARK(BM_StepKinematic);
BENCHMARK(BM_FkAndAllLinkJacobians);
BENCHMARK_MAIN();
