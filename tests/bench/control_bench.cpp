// One control cycle of the dual-arm set-up: circle tracking (left), keep-parallel (right),
// avoidance on every moving link of both arms against 5 obstacles, distance queries included,
// through the engine's control channel; and the twin's whole step with those stages.
// Run: build/tests/bench/control_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <random>

#include "control/controller.h"
#include "control/qp.h"
#include "control/qp_problems.h"
#ifdef TWINGUARD_HAVE_NLOPT
#include "control/nlopt_qp.h"
#endif
#include "test_support.h"
#include "twin/twin.h"
#include "world/state.h"

namespace {

using namespace tg;

struct Setup {
  std::shared_ptr<const world::Model> model = test::dual_arm_model(world::SimMode::Kinematic);
  twin::Twin twin{model};
  std::shared_ptr<twin::ControlChannel> channel = std::make_shared<twin::ControlChannel>(model, control::ControllerParams{});
  control::Controller& ctl = channel->controller();
  std::vector<geometry::Volume> obstacles;

  Setup() {
    world::State& state = twin.state();
    state.set_q(test::home_q());
    const auto& tree = model->tree;
    control::PoseTaskSpec c;
    c.name = "circle";
    c.link = tree.find_link("left_tool");
    c.reference = control::circle_from(state.link_pose(c.link), Vec3::UnitZ(), 0.15, 10.0);
    c.kp.setConstant(1.5);
    ctl.add_pose_task(c);
    control::KeepParallelSpec k;
    k.name = "keep";
    k.link = tree.find_link("right_tool");
    k.other = c.link;
    ctl.add_keep_parallel(k);
    control::AvoidSpec a;
    a.name = "avoid";
    for (const auto& lv : model->link_volumes)
      if (tree.link(lv.link).parent >= 0) a.links.push_back(lv.link);
    a.d0 = 0.5;
    ctl.add_avoidance(a);
    const Vec3 centres[5] = {{0.8, 0.3, 1.1}, {0.9, -0.3, 1.0}, {0.7, 0.0, 1.5}, {1.1, 0.5, 0.9}, {0.6, -0.6, 1.2}};
    for (const Vec3& p : centres)
      obstacles.push_back(geometry::Volume::box(make_pose(p, rpy_to_matrix(0.3, 0.2, 0.1)), Vec3(0.15, 0.2, 0.4), 0.02));
    twin::ControlSetup setup;
    setup.source = twin::ControlSetup::Source::Known;
    twin.attach_controller(channel, setup);
    twin.set_obstacles(obstacles);
  }

  // The step's distance and control stages (the engine's, as twin::step runs them), no physics.
  const VecX& cycle() {
    channel->measure(twin.state(), obstacles);
    return channel->control(twin.state());
  }
};

void BM_ControlCycle_DualArm_AllTasks(benchmark::State& bs) {
  Setup s;
  for (auto _ : bs) {
    const double u0 = s.cycle()[0];
    benchmark::DoNotOptimize(u0);
  }
  bs.counters["rows"] = s.ctl.solver_report().rows;
  bs.counters["active_links"] = s.ctl.report(2).active;
}
BENCHMARK(BM_ControlCycle_DualArm_AllTasks);

// The same case with the velocity dampers (avoidance = "damper"): every active link a hard
// constraint of the QP (control/qp.h) instead of rows of the stack; the budget is 50 us.
void BM_ControlCycle_DualArm_AllTasks_Dampers(benchmark::State& bs) {
  Setup s;
  s.ctl.params().avoidance = control::AvoidanceMethod::Damper;
  for (auto _ : bs) {
    const double u0 = s.cycle()[0];
    benchmark::DoNotOptimize(u0);
  }
  bs.counters["damper_rows"] = s.ctl.damper_report().rows;
  bs.counters["qp_active"] = s.ctl.damper_report().active;
}
BENCHMARK(BM_ControlCycle_DualArm_AllTasks_Dampers);

// The same with every singular value below eps damped on its own (damping = "each").
void BM_ControlCycle_DualArm_AllTasks_EachDamping(benchmark::State& bs) {
  Setup s;
  s.ctl.params().solver.damping = control::SolverParams::Damping::Each;
  for (auto _ : bs) {
    const double u0 = s.cycle()[0];
    benchmark::DoNotOptimize(u0);
  }
}
BENCHMARK(BM_ControlCycle_DualArm_AllTasks_EachDamping);

// The whole step of the twin while the arms move: distance, control and the kinematic act
// (new poses each cycle: distances and SVD from scratch), timed stages included.
void BM_TwinStep_DualArm_KnownObstacles(benchmark::State& bs) {
  Setup s;
  for (auto _ : bs) twin::step(*s.model, s.twin);
  const StageTimings& t = s.twin.state().timings();
  bs.counters["distance_us"] = 1e6 * t[static_cast<std::size_t>(Stage::Distance)].mean_s();
  bs.counters["control_us"] = 1e6 * t[static_cast<std::size_t>(Stage::Control)].mean_s();
  bs.counters["act_us"] = 1e6 * t[static_cast<std::size_t>(Stage::Act)].mean_s();
}
BENCHMARK(BM_TwinStep_DualArm_KnownObstacles);

void BM_SolverOnly_12x14(benchmark::State& bs) {
  Setup s;
  control::DampedSolver solver(14);
  Mat6X J(6, 14);
  const auto& tree = s.model->tree;
  const Eigen::Matrix<double, 6, 1> y = Eigen::Matrix<double, 6, 1>::Constant(0.1), w = Eigen::Matrix<double, 6, 1>::Ones();
  for (auto _ : bs) {
    solver.clear();
    for (const char* l : {"left_tool", "right_tool"}) {
      const int li = tree.find_link(l);
      model::point_jacobian(tree, s.twin.state().kinematics(), li, s.twin.state().link_pose(li).translation(), J);
      solver.add_rows(J, y, w);
    }
    const double u0 = solver.solve({})[0];
    benchmark::DoNotOptimize(u0);
  }
}
BENCHMARK(BM_SolverOnly_12x14);

// The velocity-damper QP's size (control/qp.h): 14 joints, the two flanges' 12 tracking rows in
// the objective (J^T J + 0.01 I), 13 links x 5 obstacles = 65 damper rows n^T J_p qd >= -xi
// (d - d_s) / (d_i - d_s) with the distances d drawn between d_s and d_i, and 28 joint speed
// bounds: the QP alone, without building the rows.
control::qp_ref::QpProblem damper_case() {
  Setup s;
  const auto& tree = s.model->tree;
  const auto& kin = s.twin.state().kinematics();
  Mat6X J(6, 14);
  Eigen::MatrixXd A(12, 14);
  for (int k = 0; k < 2; ++k) {
    const int li = tree.find_link(k == 0 ? "left_tool" : "right_tool");
    model::point_jacobian(tree, kin, li, s.twin.state().link_pose(li).translation(), J);
    A.middleRows(6 * k, 6) = J;
  }
  control::qp_ref::QpProblem p;
  p.G = A.transpose() * A + 0.01 * Eigen::MatrixXd::Identity(14, 14);
  p.a = -A.transpose() * Eigen::VectorXd::Constant(12, 0.2);
  std::mt19937 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  p.C.resize(65 + 28, 14);
  p.b.resize(65 + 28);
  for (int r = 0; r < 65; ++r) {
    const int robot = r % 2;
    const std::vector<int> lk = world::moving_links(*s.model, robot);
    const int li = lk[static_cast<std::size_t>(r / 2) % lk.size()];
    model::point_jacobian(tree, kin, li, kin.X_WL[static_cast<std::size_t>(li)].translation(), J);
    const Vec3 n = Vec3(N(rng), N(rng), N(rng)).normalized();
    p.C.row(r) = n.transpose() * J.topRows<3>();
    const double ds = 0.05, di = 0.3, d = ds + (di - ds) * U(rng);
    p.b[r] = -1.0 * (d - ds) / (di - ds);
  }
  for (int j = 0; j < 14; ++j) {
    p.C.row(65 + 2 * j) = Eigen::RowVectorXd::Unit(14, j);
    p.C.row(66 + 2 * j) = -Eigen::RowVectorXd::Unit(14, j);
    p.b[65 + 2 * j] = -1.4;
    p.b[66 + 2 * j] = -1.4;
  }
  return p;
}

void BM_Qp_14Joints_65Dampers_28Bounds(benchmark::State& bs) {
  const control::qp_ref::QpProblem p = damper_case();
  control::QpSolver qp(14);
  int active = 0;
  for (auto _ : bs) {
    const auto& r = qp.solve(p.G, p.a, p.C, p.b);
    active = r.active;
    benchmark::DoNotOptimize(qp.x()[0]);
  }
  bs.counters["active"] = active;
}
BENCHMARK(BM_Qp_14Joints_65Dampers_28Bounds);

#ifdef TWINGUARD_HAVE_NLOPT
// The same QP through NLopt's SLSQP (libnlopt-dev), the reference the issue of the solver
// weighed: its time per solve, its evaluations, and how far its point is from ours.
void BM_QpNlopt_Slsqp_14Joints_65Dampers_28Bounds(benchmark::State& bs) {
  const control::qp_ref::QpProblem p = damper_case();
  control::qp_ref::NloptQp ref(p);
  control::qp_ref::NloptResult r;
  for (auto _ : bs) {
    r = ref.solve();
    benchmark::DoNotOptimize(r.x[0]);
  }
  control::QpSolver qp(14);
  qp.solve(p.G, p.a, p.C, p.b);
  bs.counters["evaluations"] = r.evaluations;
  bs.counters["nlopt_code"] = r.code;
  bs.counters["distance_to_ours"] = (r.x - Eigen::VectorXd(qp.x())).norm();
  bs.counters["violation"] = control::qp_ref::qp_violation(p, r.x);
}
BENCHMARK(BM_QpNlopt_Slsqp_14Joints_65Dampers_28Bounds);
#endif

}  // namespace

BENCHMARK_MAIN();
