#pragma once
// An RGB-D camera of the twin: pinhole intrinsics, a mount (fixed in the world or on a robot
// link), a frame rate, and the structured-light noise model. The simulation renders it only on
// its frame ticks (30 Hz by default); its latest frame and the time it was taken stay here,
// in buffers reused frame after frame.
#include <cstdint>
#include <random>
#include <span>
#include <string>

#include "render/renderer.h"
#include "sensors/depth_noise.h"

namespace tg::sensors {

struct CameraSpec {
  std::string name;
  render::Intrinsics K;
  Pose X_MC = Pose::Identity();  // camera in its mount: the world, or the link named `link`
  std::string link;              // empty: fixed in the world
  double rate_hz = 30.0;
  DepthNoise noise;
  std::uint64_t seed = 1;
  // Depth alone (what perception reads), or colour and object ids as well.
  render::Images images = render::Images::All;
};

// tg::Error for intrinsics render::validate rejects or a rate outside (0, 1000] Hz.
void validate(const CameraSpec& spec);

class Camera {
 public:
  // tg::Error for a spec that validate() rejects.
  explicit Camera(CameraSpec spec);

  const CameraSpec& spec() const { return spec_; }
  // True when time t has reached the next frame tick (k / rate_hz) after the last frame.
  bool due(double t) const;
  // Renders colour, metric depth (noise applied when enabled) and ids from X_WC at time t.
  void capture(render::Renderer& renderer, const render::Snapshot& snapshot, const Pose& X_WC, double t);

  const render::Frame& frame() const { return frame_; }
  friend void capture_set(render::Renderer&, const render::Snapshot&, std::span<Camera* const>, std::span<const Pose>,
                          double);
  const Pose& last_pose() const { return X_WC_; }
  double last_time() const { return last_time_; }
  long long frame_count() const { return frames_; }
  // Pixels of this camera's frames so far through the noise model's cache and through the
  // full model (see DepthNoiseCache).
  long long noise_cached_pixels() const { return noise_cache_.fast; }
  long long noise_full_pixels() const { return noise_cache_.full; }

 private:
  CameraSpec spec_;
  std::mt19937_64 rng_;
  render::Frame frame_;
  std::vector<float> scratch_;
  DepthNoiseCache noise_cache_;
  Pose X_WC_ = Pose::Identity();
  double last_time_ = -1.0;
  long long last_tick_ = -1;
  long long frames_ = 0;
};

// Renders several cameras of one snapshot at time t; each camera's noise pass runs while the next
// one rasterizes. X_WC[i] is the pose of cameras[i].
void capture_set(render::Renderer& renderer, const render::Snapshot& snapshot, std::span<Camera* const> cameras,
                 std::span<const Pose> X_WC, double t);

}  // namespace tg::sensors
