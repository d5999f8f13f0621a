#pragma once
// An RGB-D camera of the twin: pinhole intrinsics, a mount (fixed in the world or on a robot
// link), a frame rate, the structured-light noise model and a schedule of sensor faults
// (sensors/faults.h). The simulation renders it only on its frame ticks (30 Hz by default);
// the frame it delivered last, the time that frame was rendered (its stamp) and the time it was
// delivered stay here, in buffers reused frame after frame.
#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "render/renderer.h"
#include "sensors/depth_noise.h"
#include "sensors/faults.h"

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
  std::vector<Fault> faults;  // see sensors/faults.h
};

// tg::Error for intrinsics render::validate rejects, a rate outside (0, 1000] Hz, a fault that
// sensors::validate(Fault) rejects (naming the camera and the fault's number) or a latency that
// needs more than 256 past frames at the rate.
void validate(const CameraSpec& spec);

class Camera {
 public:
  // tg::Error for a spec that validate() rejects.
  explicit Camera(CameraSpec spec);

  const CameraSpec& spec() const { return spec_; }
  // True when time t has reached the next frame tick (k / rate_hz) after the last tick.
  bool due(double t) const;
  // A frame tick at time t from X_WC: renders colour, metric depth (noise applied when enabled)
  // and ids, and delivers a frame as the active faults allow.
  void capture(render::Renderer& renderer, const render::Snapshot& snapshot, const Pose& X_WC, double t);

  // The frame delivered last, the pose and time it was rendered at, and when it was delivered.
  const render::Frame& frame() const { return frame_; }
  friend void capture_set(render::Renderer&, const render::Snapshot&, std::span<Camera* const>, std::span<const Pose>,
                          double);
  const Pose& last_pose() const { return X_WC_; }
  double stamp() const { return stamp_; }          // render time of frame() (-1 before the first)
  double last_time() const { return last_time_; }  // delivery time of frame() (= stamp() without faults)
  long long frame_count() const { return frames_; }  // frames delivered (resent frozen ones included)
  // Whether frame() carries a new image: false after a frozen tick resent the last one.
  bool fresh() const { return fresh_; }
  // Pixels of frame() with a measurement: finite depth > 0.
  long long valid_pixels() const { return valid_pixels_; }
  // Pixels of this camera's frames so far through the noise model's cache and through the
  // full model (see DepthNoiseCache; both caches: the nominal noise and a faulted level).
  long long noise_cached_pixels() const { return noise_cache_.fast + fault_noise_cache_.fast; }
  long long noise_full_pixels() const { return noise_cache_.full + fault_noise_cache_.full; }

  // Faults: one more for the schedule (tg::Error as validate(); a latency fault sizes the ring
  // of past frames here, never in the frame loop), the schedule, and the counters.
  void add_fault(const Fault& fault);
  std::span<const Fault> faults() const { return spec_.faults; }
  const FaultCounts& fault_counts() const { return counts_; }

 private:
  enum class Tick { Render, Skip };
  // The tick's bookkeeping before rendering: Skip when nothing is to be rendered (dropout,
  // frozen); else the buffer to read the rendered frame into is target().
  Tick begin_tick(double t, const Pose& X_WC);
  render::Frame& target() { return ring_.empty() ? frame_ : ring_[ring_head_].frame; }
  // After the read: noise, NaN blocks, then the delivery (through the ring when it exists).
  void finish_tick();
  void deliver(double stamp, const Pose& X_WC);
  void size_ring();

  CameraSpec spec_;
  std::mt19937_64 rng_;        // the noise model's stream
  std::mt19937_64 fault_rng_;  // the faults' stream (NaN blocks)
  render::Frame frame_;
  DepthNoiseCache noise_cache_;        // the nominal noise parameters
  DepthNoiseCache fault_noise_cache_;  // a noise fault's (keyed by its own parameters)
  NanBurst nan_burst_;
  // Frames rendered recently (only when a latency fault is scheduled): the frame a late
  // delivery hands out; rendered into directly, copied into frame_ when delivered.
  struct Past {
    render::Frame frame;
    Pose X_WC = Pose::Identity();
    double t = -1.0;
  };
  std::vector<Past> ring_;
  std::size_t ring_head_ = 0, ring_count_ = 0;
  // The tick in progress.
  ActiveFaults tick_faults_;
  double tick_t_ = 0.0;
  Pose tick_X_WC_ = Pose::Identity();
  FaultCounts counts_;
  Pose X_WC_ = Pose::Identity();
  double stamp_ = -1.0;
  double last_time_ = -1.0;
  long long last_tick_ = -1;
  long long frames_ = 0;
  long long valid_pixels_ = 0;
  bool fresh_ = false;
};

// Renders several cameras of one snapshot at time t; each camera's noise pass runs while the next
// one rasterizes. X_WC[i] is the pose of cameras[i]. Cameras whose faults deliver no new image
// (dropout, frozen) render nothing.
void capture_set(render::Renderer& renderer, const render::Snapshot& snapshot, std::span<Camera* const> cameras,
                 std::span<const Pose> X_WC, double t);

}  // namespace tg::sensors
