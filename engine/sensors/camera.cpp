#include "sensors/camera.h"

#include <cmath>

#include "core/error.h"

namespace tg::sensors {

void validate(const CameraSpec& spec) {
  render::validate(spec.K);
  if (!(std::isfinite(spec.rate_hz) && spec.rate_hz > 0.0 && spec.rate_hz <= 1000.0))
    throw Error("camera '" + spec.name + "': rate_hz must be in (0, 1000], got " + std::to_string(spec.rate_hz));
}

Camera::Camera(CameraSpec spec) : spec_(std::move(spec)), rng_(spec_.seed) { validate(spec_); }

bool Camera::due(double t) const {
  // Tick k is at k / rate; 1e-9 absorbs the rounding of t accumulated step by step.
  return static_cast<long long>(std::floor(t * spec_.rate_hz + 1e-6)) > last_tick_;
}

void Camera::capture(render::Renderer& renderer, const render::Snapshot& snapshot, const Pose& X_WC, double t) {
  Camera* self = this;
  capture_set(renderer, snapshot, std::span<Camera* const>(&self, 1), std::span<const Pose>(&X_WC, 1), t);
}

void capture_set(render::Renderer& renderer, const render::Snapshot& snapshot, std::span<Camera* const> cameras,
                 std::span<const Pose> X_WC, double t) {
  TG_ASSERT(cameras.size() == X_WC.size(), "capture_set: one pose per camera");
  const std::size_t n = cameras.size();
  for (std::size_t i = 0; i < n; ++i) {
    Camera& c = *cameras[i];
    renderer.draw(snapshot, c.spec_.K, X_WC[i], c.spec_.images);
    if (i > 0) {
      Camera& p = *cameras[i - 1];
      apply_depth_noise(p.frame_, p.spec_.K, p.spec_.noise, p.rng_, p.scratch_, p.noise_cache_);
    }
    renderer.read(c.frame_);
    c.X_WC_ = X_WC[i];
    c.last_time_ = t;
    c.last_tick_ = static_cast<long long>(std::floor(t * c.spec_.rate_hz + 1e-6));
    ++c.frames_;
  }
  if (n > 0) {
    Camera& p = *cameras[n - 1];
    apply_depth_noise(p.frame_, p.spec_.K, p.spec_.noise, p.rng_, p.scratch_, p.noise_cache_);
  }
}

}  // namespace tg::sensors
