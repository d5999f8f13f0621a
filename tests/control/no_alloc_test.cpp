// DESIGN.md: no allocation inside the step loop. Counts malloc calls (this binary replaces
// malloc; built only without sanitizers) during control cycles, distance queries and steps.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "control/controller.h"
#include "test_support.h"
#include "world/proximity.h"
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

TEST(NoAlloc, ControlCycleWithDistancesAndKinematicStep) {
  const auto model = test::dual_arm_model(world::SimMode::Kinematic);
  world::State state(model);
  state.set_q(test::home_q());
  world::Proximity prox(model);
  control::Controller ctl(model->tree, model->q_lower, model->q_upper, model->qd_max);
  control::PoseTaskSpec c;
  c.name = "circle";
  c.link = model->tree.find_link("left_tool");
  c.reference = control::circle_from(state.link_pose(c.link), Vec3::UnitZ(), 0.15, 10.0);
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
  std::vector<geometry::Volume> obstacles = {geometry::Volume::box(make_pose(Vec3(0.8, 0.3, 1.1), Mat3::Identity()),
                                                                   Vec3(0.2, 0.2, 0.4), 0.02)};
  std::vector<world::ObstacleDistance> distances;
  std::vector<control::AvoidInput> inputs;
  inputs.reserve(64);
  auto cycle = [&] {
    prox.update_links(state.kinematics());
    prox.nearest_obstacles(obstacles, 0.5, distances);
    inputs.clear();
    for (const auto& d : distances)
      if (d.obstacle >= 0) inputs.push_back({d.link, d.result.distance, d.result.point_a, d.result.point_b, -d.result.normal});
    state.command(ctl.update(state.time(), state.q(), state.kinematics(), inputs));
    state.step();
  };
  for (int i = 0; i < 10; ++i) cycle();  // buffers reach their size
  const long n = count([&] {
    for (int i = 0; i < 500; ++i) cycle();
  });
  EXPECT_EQ(n, 0) << "allocations in 500 control cycles";
  EXPECT_EQ(count([&] { prox.update_links(state.kinematics()); prox.nearest_obstacles(obstacles, 0.5, distances); }), 0) << "distances";
  EXPECT_EQ(count([&] { ctl.update(state.time(), state.q(), state.kinematics(), inputs); }), 0) << "controller";
  EXPECT_EQ(count([&] { state.step(); }), 0) << "step";
  EXPECT_GT(ctl.report(2).active, 0);  // the avoidance rows were really stacked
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

}  // namespace
}  // namespace tg
