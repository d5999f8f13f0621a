#pragma once
// The default scene's episode (scenes/coexistence.lua with its default parameters, one worker,
// three cameras) assembled in C++ through the engine alone: no Lua state. The numbers are the
// scene's; the episode test checks that both give the same figures.
#include <cmath>
#include <memory>

#include "control/ssm.h"
#include "core/json.h"
#include "test_support.h"
#include "tuning/metrics.h"
#include "twin/twin.h"

namespace tg::test {

struct CoexistenceEpisode {
  std::shared_ptr<const world::Model> model;
  std::shared_ptr<twin::Twin> twin;
  std::shared_ptr<twin::ControlChannel> channel;
  std::shared_ptr<twin::PerceptionUnit> perception;
  std::shared_ptr<tuning::AvoidanceMetrics> metrics;
  std::vector<std::shared_ptr<sensors::Camera>> cameras;
};

inline std::shared_ptr<const world::Model> coexistence_model() {
  world::ModelBuilder b = dual_arm_builder(world::SimMode::Dynamic);
  world::HumanSpec worker;
  worker.name = "worker";
  worker.start = Vec3(3.2, -1.4, 0.0);  // declared there, placed by the episode
  worker.heading = 180.0 * M_PI / 180.0;
  worker.present = false;
  b.add_human(worker);
  return b.compile();
}

// scripts/cameras.lua's three(): 320 x 240, 58 degrees, near 0.3, far 8, looking at the table,
// depth only.
inline std::shared_ptr<sensors::Camera> cell_camera(const Vec3& eye, std::uint64_t seed) {
  sensors::CameraSpec spec;
  spec.K.width = 320;
  spec.K.height = 240;
  spec.K.fx = spec.K.fy = 0.5 * 320 / std::tan(0.5 * 58.0 * M_PI / 180.0);
  spec.K.cx = 0.5 * (320 - 1);
  spec.K.cy = 0.5 * (240 - 1);
  spec.K.near_m = 0.3;
  spec.K.far_m = 8.0;
  spec.X_MC = twin::look_at(eye, Vec3(0.7, 0.0, 1.05));
  spec.seed = seed;
  spec.images = render::Images::Depth;  // what perception reads, as cameras.three() renders it
  return std::make_shared<sensors::Camera>(spec);
}

// A pose as a Lua table carries it (position and quaternion), read back.
inline Pose through_quaternion(const Vec3& p, const Pose& X) {
  const Quat q(X.linear());
  return make_pose(p, Quat(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix());
}

inline CoexistenceEpisode coexistence_episode(std::shared_ptr<twin::RenderDevice> device, double duration,
                                              std::uint64_t seed = 1, int trace_every = 10, double set_off = 3.0) {
  CoexistenceEpisode e;
  e.model = coexistence_model();
  e.twin = std::make_shared<twin::Twin>(e.model);
  e.twin->set_device(std::move(device));
  world::State& s = e.twin->state();
  VecX q = home_q();
  s.set_q(q);
  for (const Vec3& eye : {Vec3(2.2, 0.0, 1.8), Vec3(1.1, 1.9, 1.9), Vec3(1.1, -1.9, 1.9)})
    e.cameras.push_back(cell_camera(eye, seed + e.cameras.size() + 1));
  twin::PerceptionSetup ps;
  ps.params.inflate = 0.05;
  e.perception = e.twin->attach_perception(e.cameras, ps);

  // The GA set, transferred as the scene does.
  const JsonValue doc = read_json_file(root_path("docs/figures/ga_best_xi.json"));
  const JsonValue& p = *doc.find("parameters");
  auto P = [&](const char* k) { return p.find(k)->number(); };
  control::ControllerParams cp;
  cp.limits.velocity_scale = 0.95;
  e.channel = std::make_shared<twin::ControlChannel>(e.model, cp);
  control::Controller& ctl = e.channel->controller();
  const int tool = e.model->link_index("left_tool");
  const Pose start = s.link_pose(tool);
  control::Waypoints w;
  const Vec3 corners[4] = {{0.55, 0.15, 1.15}, {0.80, 0.15, 1.15}, {0.80, 0.45, 1.15}, {0.55, 0.45, 1.15}};
  w.poses = {through_quaternion(start.translation(), start)};
  w.times = {0.0};
  double t = 2.0;
  const double lap[4] = {3.0, 2.0, 3.0, 2.0};
  w.poses.push_back(through_quaternion(corners[0], start));
  w.times.push_back(t);
  while (t < duration + 12) {
    for (int k = 2; k <= 5; ++k) {
      t = t + lap[k - 2];
      w.poses.push_back(through_quaternion(corners[(k - 1) % 4], start));
      w.times.push_back(t);
    }
  }
  control::PoseTaskSpec traj;
  traj.name = "traj";
  traj.link = tool;
  traj.reference = w;
  traj.kp.setConstant(P("kp_s"));
  traj.w.setConstant(P("w_s"));
  traj.ybar.setConstant(P("ybar_s"));
  ctl.add_pose_task(traj);
  control::KeepParallelSpec keep;
  keep.name = "keep";
  keep.link = e.model->link_index("right_tool");
  keep.other = tool;
  keep.kp.setConstant(P("kp_k"));
  keep.w.setConstant(P("w_k"));
  keep.ybar.setConstant(P("ybar_k"));
  ctl.add_keep_parallel(keep);
  for (const char* arm : {"left", "right"}) {
    control::AvoidSpec a;
    a.name = std::string("avoid_") + arm;
    a.links = world::moving_links(*e.model, e.model->find_robot(arm));
    a.kp.setConstant(P("kp_a"));
    a.d0 = P("d0_a");
    a.ybar.setConstant(P("ybar_a"));
    ctl.add_avoidance(a);
  }
  twin::ControlSetup cs;
  cs.source = twin::ControlSetup::Source::Perceived;
  cs.perception = e.perception;
  e.channel->set_safety(control::SsmParams{});  // the scene's default: ssm = true
  e.twin->attach_controller(e.channel, cs);
  tuning::AvoidanceMetricsSpec ms;
  ms.track_task = "traj";
  ms.follow_task = "keep";
  ms.avoid_tasks = {"avoid_left", "avoid_right"};
  ms.link = "left_tool";
  ms.warmup_s = 3.0;
  ms.human_every = 5;
  ms.trace_every = trace_every;
  e.metrics = std::make_shared<tuning::AvoidanceMetrics>(e.model, e.channel, ms);
  e.twin->attach_recorder(e.metrics);

  // The worker's day: from the front, standing at the table's far side (x 1.30 + 0.12) with the
  // right shoulder (0.18 m) in line with the reach target (0.76, 0.45, 1.18), after a walk of
  // max(1.8, v^2 / 1.2 + 1) m at 1.2 m/s.
  world::HumanMotion& h = s.human_motion(0);
  double now = s.time();
  const Vec3 stand(1.30 + 0.12, 0.45 - 0.18, 0.0);
  h.place(Vec3(stand.x() + std::max(1.8, 1.2 * 1.2 / 1.2 + 1.0), stand.y(), 0.0), 180.0 * M_PI / 180.0);
  h.stand(now, set_off);
  h.walk_to(now, stand, 1.2);
  h.turn_to(now, 180.0 * M_PI / 180.0, 0.6);
  h.reach(now, 1, Vec3(0.76, 0.45, 1.18), 1.0);
  h.stand(now, 4.0);
  h.lower(now, 1, 0.8);
  h.leave(now, Vec3(stand.x() + 1.6, stand.y() - 2.0, 0.0), 1.2);
  s.refresh_humans();
  return e;
}

}  // namespace tg::test
