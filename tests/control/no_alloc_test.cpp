// DESIGN.md: no allocation inside the step loop. Counts malloc calls (this binary replaces
// malloc; built only without sanitizers) during the twin's steps: distance queries, control
// cycles, the metrics recorder and the physics; the sense stage on the CPU depth path, the
// perceive and the volumes stage (they need EGL and skip without it).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "control/controller.h"
#include "control/qp.h"
#include "test_support.h"
#include "tuning/episode.h"
#include "tuning/metrics.h"
#include "twin/coexistence_cell.h"
#include "twin/twin.h"
#include "twin/watchdog.h"
#include "world/state.h"

extern "C" void* __libc_malloc(std::size_t);
static std::atomic<long> g_mallocs{0};
static std::atomic<bool> g_counting{false};
extern "C" void* malloc(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}

namespace tg {
namespace {

long count(const std::function<void()>& f) {
  g_mallocs = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_mallocs.load();
}

// The dual-arm controller of the benchmarks on the twin's step: distances to a known obstacle,
// the control cycle, the metrics recorder and the physics, as an episode runs them.
struct ControlledTwin {
  std::shared_ptr<const world::Model> model = test::dual_arm_model(world::SimMode::Kinematic);
  twin::Twin twin{model};
  std::shared_ptr<twin::ControlChannel> channel = std::make_shared<twin::ControlChannel>(model, control::ControllerParams{});
  std::shared_ptr<tuning::AvoidanceMetrics> metrics;
  ControlledTwin() {
    twin.state().set_q(test::home_q());
    control::Controller& ctl = channel->controller();
    control::PoseTaskSpec c;
    c.name = "circle";
    c.link = model->tree.find_link("left_tool");
    c.reference = control::circle_from(twin.state().link_pose(c.link), Vec3::UnitZ(), 0.15, 10.0);
    ctl.add_pose_task(c);
    control::KeepParallelSpec k;
    k.name = "keep";
    k.link = model->tree.find_link("right_tool");
    k.other = c.link;
    ctl.add_keep_parallel(k);
    control::AvoidSpec a;
    a.name = "avoid";
    for (const auto& lv : model->link_volumes) a.links.push_back(lv.link);
    ctl.add_avoidance(a);
    twin::ControlSetup setup;
    setup.source = twin::ControlSetup::Source::Known;
    setup.delay = 30;  // a sensor pipeline's latency through the delay ring
    twin.attach_controller(channel, setup);
    const geometry::Volume box = geometry::Volume::box(make_pose(Vec3(0.8, 0.3, 1.1), Mat3::Identity()), Vec3(0.2, 0.2, 0.4), 0.02);
    twin.set_obstacles(std::span<const geometry::Volume>(&box, 1));
    tuning::AvoidanceMetricsSpec spec;
    spec.track_task = "circle";
    spec.follow_task = "keep";
    spec.link = "left_tool";
    metrics = std::make_shared<tuning::AvoidanceMetrics>(model, channel, spec);
    twin.attach_recorder(metrics);
  }
};

TEST(NoAlloc, TwinStepWithDistancesControlRecordAndKinematicAct) {
  ControlledTwin t;
  t.twin.begin_episode(1000);  // the recorder's room for the episode
  for (int i = 0; i < 10; ++i) twin::step(*t.model, t.twin);  // buffers reach their size
  const long n = count([&] {
    for (int i = 0; i < 500; ++i) twin::step(*t.model, t.twin);
  });
  EXPECT_EQ(n, 0) << "allocations in 500 steps of the twin";
  EXPECT_GT(t.channel->controller().report(2).active, 0);  // the avoidance rows were really stacked
  EXPECT_EQ(t.twin.state().timings()[static_cast<std::size_t>(Stage::Record)].count, 510);
}

// The speed and separation monitor after the controller: apply() on distances to a near box,
// with measured speeds and every health, and the twin's step with its safety stage.
TEST(NoAlloc, SpeedSeparationMonitorApplyAndTheSafetyStage) {
  ControlledTwin t;
  control::SsmParams p;
  p.joint_decel.assign(14, 4.0);
  t.channel->set_safety(p);
  control::SpeedSeparationMonitor& m = *t.channel->safety();
  const double speeds[] = {1.2};
  t.twin.set_safety_inputs({speeds, control::PerceptionHealth::Fresh, 0.02});
  t.twin.begin_episode(1000);
  for (int i = 0; i < 10; ++i) twin::step(*t.model, t.twin);
  world::State& s = t.twin.state();
  t.channel->measure(s, t.twin.obstacles());
  VecX u = VecX::Constant(14, 0.3);
  const control::PerceptionHealth healths[] = {control::PerceptionHealth::Fresh, control::PerceptionHealth::Stale,
                                               control::PerceptionHealth::Lost};
  const long n = count([&] {
    for (int i = 0; i < 1500; ++i) {
      u.setConstant(0.3);
      m.apply(0.001 * i, 0.001, t.model->tree, s.kinematics(), t.channel->inputs(), speeds, healths[i / 500], 0.0, u);
    }
  });
  EXPECT_EQ(n, 0) << "allocations in 1500 cycles of the monitor";
  EXPECT_GT(m.status(0).stops, 0);
  EXPECT_GE(m.status(0).obstacle, 0);
  const long steps = count([&] {
    for (int i = 0; i < 500; ++i) twin::step(*t.model, t.twin);
  });
  EXPECT_EQ(steps, 0) << "allocations in 500 steps of the twin with its safety stage";
  EXPECT_EQ(s.timings()[static_cast<std::size_t>(Stage::Safety)].count, 510);
}

// The perceive stage (background, cloud, self-filter, clustering) on the coexistence cell's three
// cameras once the worker is in view: the chain reuses its buffers frame after frame. (The
// volumes stage is counted on a moving sequence below.)
TEST(NoAlloc, PerceiveStageOnAFrameSet) {
  std::string why;
  auto device = twin::RenderDevice::create(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  test::CoexistenceEpisode e = test::coexistence_episode(device, 8.0, 1, 10, 0.0);
  tuning::run_episode(*e.twin, 3.0);
  std::vector<perception::DepthView> views(e.cameras.size());
  for (std::size_t i = 0; i < views.size(); ++i) {
    const render::Intrinsics& K = e.cameras[i]->spec().K;
    views[i] = {{K.width, K.height, K.fx, K.fy, K.cx, K.cy, e.cameras[i]->last_pose()}, e.cameras[i]->frame().depth.data()};
  }
  world::Proximity robot(e.model);
  robot.update_links(e.twin->state().kinematics());
  perception::Perception& chain = e.perception->chain();
  for (int i = 0; i < 5; ++i) chain.update(views, robot.world_volumes());
  const long n = count([&] {
    for (int i = 0; i < 20; ++i) {
      chain.update_clusters(views, robot.world_volumes());
      g_counting = false;
      chain.update_volumes();
      g_counting = true;
    }
  });
  EXPECT_EQ(n, 0) << "allocations in 20 perceive stages";
  EXPECT_GT(chain.clusters().cluster_count(), 0);
  EXPECT_GT(e.perception->chain().obstacles().size(), 0u);
}

// The twin's steps between frame sets with a person in the cell: distances, control, the
// recorder with its true distance to the person (every step), the physics. 8 s of the
// coexistence episode, the worker walking up and reaching; counted from 0.5 s on.
TEST(NoAlloc, StepsBetweenFrameSetsWithAMovingWorker) {
  std::string why;
  auto device = twin::RenderDevice::create(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  device->renderer().set_depth_backend(render::DepthBackend::Cpu);
  test::CoexistenceEpisode e = test::coexistence_episode(device, 8.0, 1, 10, 0.0);
  e.twin->begin_episode(8000);
  long between = 0;
  int counted = 0;
  for (int k = 0; k < 8000; ++k) {
    const long long frames = e.cameras[0]->frame_count();
    const long n = count([&] { twin::step(*e.model, *e.twin); });
    if (k < 500 || e.cameras[0]->frame_count() != frames) continue;
    between += n;
    ++counted;
  }
  EXPECT_EQ(between, 0) << "allocations in " << counted << " steps without a frame set";
  EXPECT_GT(counted, 7000);
  EXPECT_GT(e.perception->chain().tracks_born(), 0);
}

// The perceive and volumes stages (Algorithm 1, the tracker) on a recorded stretch of the
// coexistence episode, 24 frame sets of the worker coming up to the table, run twice: once to
// grow the buffers, then counted. At the wrap the worker jumps back, so the second pass has the
// tracks it knows retire and new ones born (from the retired ones' storage) besides the frames'
// matches and refits.
TEST(NoAlloc, PerceiveAndVolumesOnARecordedApproach) {
  std::string why;
  auto device = twin::RenderDevice::create(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  device->renderer().set_depth_backend(render::DepthBackend::Cpu);
  test::CoexistenceEpisode e = test::coexistence_episode(device, 8.0, 1, 10, 0.0);
  e.twin->begin_episode(3000);
  world::Proximity robot(e.model);
  struct Set {
    std::vector<std::vector<float>> depth;
    std::vector<geometry::Volume> robot;
  };
  std::vector<Set> sets;
  for (int k = 0; k < 3000; ++k) {
    const long long frames = e.cameras[0]->frame_count();
    twin::step(*e.model, *e.twin);
    if (k < 1700 || e.cameras[0]->frame_count() == frames || sets.size() == 24) continue;
    Set set;
    for (const auto& c : e.cameras) set.depth.push_back(c->frame().depth);
    robot.update_links(e.twin->state().kinematics());
    set.robot = robot.world_volumes();
    sets.push_back(std::move(set));
  }
  ASSERT_EQ(sets.size(), 24u);
  perception::Perception& chain = e.perception->chain();
  std::vector<perception::DepthView> views(e.cameras.size());
  auto replay = [&] {
    for (const Set& set : sets) {
      for (std::size_t i = 0; i < views.size(); ++i) {
        const render::Intrinsics& K = e.cameras[i]->spec().K;
        views[i] = {{K.width, K.height, K.fx, K.fy, K.cx, K.cy, e.cameras[i]->last_pose()}, set.depth[i].data()};
      }
      chain.update(views, set.robot);
    }
  };
  replay();
  const int born = chain.tracks_born();
  const long n = count(replay);
  EXPECT_EQ(n, 0) << "allocations in 24 perceive and volumes stages";
  EXPECT_GT(chain.tracks_born(), born) << "no track was born in the counted pass";
  EXPECT_GT(chain.obstacles().size(), 0u);
}

// The sense stage on the CPU depth path (what llvmpipe machines take): three noisy cameras of
// the coexistence cell, the worker in view; the rasterizer, the fixed images and the noise
// cache reuse their buffers. (The GL path's allocations are the driver's.)
TEST(NoAlloc, SenseStageOnTheCpuDepthPath) {
  std::string why;
  auto device = twin::RenderDevice::create(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  device->renderer().set_depth_backend(render::DepthBackend::Cpu);
  test::CoexistenceEpisode e = test::coexistence_episode(device, 8.0, 1, 10, 0.0);
  tuning::run_episode(*e.twin, 3.0);
  for (int i = 0; i < 3; ++i) e.twin->sense(true);
  const long n = count([&] {
    for (int i = 0; i < 20; ++i) e.twin->sense(true);
  });
  EXPECT_EQ(n, 0) << "allocations in 20 frame sets";
  EXPECT_GT(e.cameras[0]->frame_count(), 20);
}

// Camera faults on the sense stage (CPU depth path) and the perception watchdog after every
// step: the latency ring, the NaN blocks, the noise fault's own cache and the watchdog's state
// are sized before the frame loop. Warm-up and counted steps each see every kind of fault.
TEST(NoAlloc, SenseStageWithCameraFaultsAndTheWatchdog) {
  std::string why;
  auto device = twin::RenderDevice::create(&why);
  if (!device) GTEST_SKIP() << "no EGL display: " << why;
  device->renderer().set_depth_backend(render::DepthBackend::Cpu);
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  twin::Twin t(model);
  t.set_device(device);
  t.state().set_q(test::home_q());
  std::vector<std::shared_ptr<sensors::Camera>> cams = {test::cell_camera(Vec3(2.2, 0.0, 1.8), 1),
                                                        test::cell_camera(Vec3(1.1, 1.9, 1.9), 2),
                                                        test::cell_camera(Vec3(1.1, -1.9, 1.9), 3)};
  using sensors::FaultKind;
  for (double t0 : {0.0, 0.5, 1.0}) {
    cams[0]->add_fault({FaultKind::Latency, t0 + 0.05, t0 + 0.45, 0.15});
    cams[1]->add_fault({FaultKind::NanBurst, t0 + 0.05, t0 + 0.2, 0.3});
    cams[1]->add_fault({FaultKind::Noise, t0 + 0.25, t0 + 0.4, 4.0});
    cams[2]->add_fault({FaultKind::Dropout, t0 + 0.1, t0 + 0.2, 0.0});
    cams[2]->add_fault({FaultKind::Frozen, t0 + 0.3, t0 + 0.4, 0.0});
  }
  for (const auto& c : cams) t.attach_camera(c);
  twin::PerceptionUnit unit(cams, twin::PerceptionSetup{});  // not attached: the watchdog reads its cameras
  twin::Watchdog wd(unit);
  auto run = [&](int steps) {
    for (int i = 0; i < steps; ++i) {
      twin::step(*model, t);
      wd.update(t.state().time(), unit);
    }
  };
  run(500);
  const sensors::FaultCounts before = cams[2]->fault_counts();
  const long n = count([&] { run(1000); });
  EXPECT_EQ(n, 0) << "allocations in 1000 steps with faulty cameras";
  EXPECT_GT(cams[0]->fault_counts().late, 0);
  EXPECT_GT(cams[1]->fault_counts().nan_pixels, 0);
  EXPECT_GT(cams[1]->fault_counts().noisy, 0);
  EXPECT_GT(cams[2]->fault_counts().dropped, before.dropped);
  EXPECT_GT(cams[2]->fault_counts().frozen, before.frozen);
  EXPECT_GT(wd.stale_episodes(), 0);
}

TEST(NoAlloc, DynamicStepWithoutContacts) {
  const auto model = test::dual_arm_model(world::SimMode::Dynamic);
  world::State state(model);
  state.set_q(test::home_q());
  VecX u = VecX::Constant(14, 0.05);
  for (int i = 0; i < 10; ++i) {
    state.command(u);
    state.step();
  }
  const long n = count([&] {
    for (int i = 0; i < 500; ++i) {
      state.command(u);
      state.step();
    }
  });
  EXPECT_EQ(n, 0) << "allocations in 500 physics steps";
}

// The velocity-damper QP: a solve with an active set (Cholesky, factor updates, drops) allocates
// nothing once the problem's matrices exist.
TEST(NoAlloc, QpSolveAndADamperControlCycle) {
  const int n = 14, m = 60;
  Eigen::MatrixXd G = Eigen::MatrixXd::Identity(n, n), C(m, n);
  Eigen::VectorXd a = Eigen::VectorXd::Constant(n, -1.0), b(m);
  for (int r = 0; r < m; ++r) {
    for (int j = 0; j < n; ++j) C(r, j) = std::sin(1.0 + r * 13 + j * 7);
    b[r] = -0.1 * (r % 5);
  }
  control::QpSolver qp(n);
  qp.solve(G, a, C, b);
  long active = 0;
  const long calls = count([&] {
    for (int i = 0; i < 100; ++i) active += qp.solve(G, a, C, b).active;
  });
  EXPECT_GT(active, 0);
  EXPECT_EQ(calls, 0) << "allocations in 100 QP solves";
  // A damper control cycle: tracking of both flanges, dampers on every moving link.
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  world::State state(model);
  state.set_q(test::home_q());
  control::ControllerParams params;
  params.avoidance = control::AvoidanceMethod::Damper;
  control::Controller ctl(model->tree, model->q_lower, model->q_upper, model->qd_max, params);
  for (const char* l : {"left_tool", "right_tool"}) {
    control::PoseTaskSpec t;
    t.name = l;
    t.link = model->tree.find_link(l);
    Pose goal = state.link_pose(t.link);
    goal.translation().x() += 0.2;
    t.reference = control::FixedPose{goal};
    ctl.add_pose_task(t);
  }
  control::AvoidSpec dampers;
  dampers.name = "avoid";
  for (int r = 0; r < 2; ++r)
    for (int l : world::moving_links(*model, r)) dampers.links.push_back(l);
  ctl.add_avoidance(dampers);
  std::vector<control::AvoidInput> inputs;
  for (int l : dampers.links) {
    control::AvoidInput in;
    in.link = l;
    in.link_point = state.link_pose(l).translation();
    in.distance = 0.2;
    in.away = Vec3(-1, 0, 0);
    inputs.push_back(in);
  }
  ctl.update(0.0, state.q(), state.kinematics(), inputs);
  const long cycle_calls = count([&] {
    for (int i = 1; i <= 100; ++i) ctl.update(i * 1e-3, state.q(), state.kinematics(), inputs);
  });
  EXPECT_GT(ctl.damper_report().rows, 10);
  EXPECT_EQ(cycle_calls, 0) << "allocations in 100 damper control cycles";
}

}  // namespace
}  // namespace tg
