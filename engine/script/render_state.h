#pragma once
// What the rendering bindings share with the perception bindings: the GL context and renderer,
// the world snapshot, the cameras attached to simulations, and listeners told of each frame set.
#include <memory>
#include <string>
#include <vector>

#include "render/renderer.h"
#include "report/video.h"
#include "script/lua_support.h"
#include "sensors/camera.h"
#include "world/proximity.h"
#include "world/state.h"

namespace tg::script {

struct RenderCache;

// Told after a simulation rendered a frame set of its attached cameras.
struct FrameSetListener {
  virtual ~FrameSetListener() = default;
  virtual void on_frame_set(RenderCache& rc, const world::State& s) = 0;
};

// A camera and where its mount link is in the model it last rendered.
struct CameraBoxShared {
  explicit CameraBoxShared(sensors::CameraSpec spec) : camera(std::move(spec)) {}
  sensors::Camera camera;
  const world::Model* model = nullptr;
  int link = -1;
};

struct RenderCache {
  std::unique_ptr<render::GlContext> gl;
  std::unique_ptr<render::Renderer> renderer;
  std::string why;  // when no context could be made
  const world::Model* model = nullptr;
  render::Snapshot snapshot;
  std::vector<std::pair<int, Pose>> link_instances;  // tree link, X_LS per instance (robots)
  std::vector<std::pair<int, Pose>> prop_instances;  // prop index, X_PS
  std::uint64_t posed_revision = 0;  // the State revision the snapshot's poses are from
  // Cameras that simulations render on their frame ticks (sim:attach_camera).
  struct Attached {
    std::weak_ptr<world::State> state;
    std::shared_ptr<CameraBoxShared> camera;
  };

  std::vector<Attached> attached;
  std::vector<sensors::Camera*> due_cameras;  // scratch of a frame set
  std::vector<Pose> due_poses;
  // The view of --screenshot, --frames and --video (tg.view), and the video being written.
  render::Intrinsics view_K;
  Pose view_X_WC = Pose::Identity();
  bool view_set = false;
  std::unique_ptr<report::VideoWriter> video;
  std::string video_path;  // from tg.video (--video wins)
  int video_every = 0;     // steps per video frame (0: a real-time 30 fps video)
  bool video_done = false;  // tg.video_stop: no more frames, even with --video
  std::string video_note;   // "PATH (N frames)" of a video finished early
  render::Frame view_frame;
  std::vector<std::weak_ptr<FrameSetListener>> listeners;
  std::unique_ptr<world::Proximity> overlay_proximity;
  const world::Model* overlay_proximity_model = nullptr;
};

// The render state with a GL context (tg::Error saying why when there is none).
RenderCache& cache_of(lua_State* L);
// The snapshot of a state's world at its current poses (re-posed once per State revision).
const render::Snapshot& snapshot_of(RenderCache& c, const world::State& s);
CameraBoxShared& check_camera(lua_State* L, int i);
std::shared_ptr<CameraBoxShared> check_camera_ptr(lua_State* L, int i);
// A camera's world pose for a state (fixed, or on its link).
Pose camera_pose(CameraBoxShared& c, const world::State& s);
// Renders the attached cameras of a state that are due (all of them when `all`) as one frame
// set, then tells the listeners.
void render_attached(RenderCache& rc, const world::State& s, bool all);
// Attaches a camera to a simulation (no-op when it is already).
void attach_camera(RenderCache& rc, const std::shared_ptr<world::State>& s, const std::shared_ptr<CameraBoxShared>& cam);

}  // namespace tg::script
