#pragma once
// What the rendering bindings share with the others: the run's render device (GL context,
// renderer, snapshots; made on first use) and the run's view (screenshots, frames, video).
#include <memory>
#include <string>

#include "script/lua_support.h"
#include "sensors/camera.h"
#include "twin/twin.h"

namespace tg::script {

struct RenderCache {
  std::shared_ptr<twin::RenderDevice> device;
  std::string why;  // when no context could be made
  std::shared_ptr<twin::ViewRecorder> view;
};

// The render state without a GL context (views and videos can be set up before one exists).
RenderCache& render_state(lua_State* L);
// The run's render device (tg::Error saying why when there is no EGL).
const std::shared_ptr<twin::RenderDevice>& device_of(lua_State* L);
// A simulation that is to render: given the run's device when it has none yet.
twin::Twin& rendering_twin(lua_State* L, int index);
std::shared_ptr<sensors::Camera> check_camera(lua_State* L, int i);

}  // namespace tg::script
