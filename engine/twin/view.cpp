// The view of a run: screenshots, --frames PNG sequences and --video / tg.video videos, with
// the time and the true distance to the nearest human written over the image.
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "report/plot.h"
#include "report/png.h"
#include "report/video.h"
#include "twin/twin.h"

namespace tg::twin {

Pose look_at(const Vec3& eye, const Vec3& target) {
  const Vec3 z = (target - eye).normalized();
  Vec3 up = Vec3::UnitZ();
  if (std::abs(z.dot(up)) > 0.999) up = Vec3::UnitX();
  const Vec3 x = z.cross(up).normalized();
  const Vec3 y = z.cross(x);
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return make_pose(eye, R);
}

render::Intrinsics default_view_intrinsics() {
  render::Intrinsics K;
  K.width = 960;
  K.height = 720;
  K.fx = K.fy = 0.5 * K.width / std::tan(0.5 * 50.0 * M_PI / 180.0);
  K.cx = 0.5 * (K.width - 1);
  K.cy = 0.5 * (K.height - 1);
  K.far_m = 20.0;
  return K;
}

const Pose& default_view_pose() {
  static const Pose X = look_at(Vec3(2.4, -1.9, 2.1), Vec3(0.55, 0.0, 0.95));
  return X;
}

struct ViewRecorder::Video {
  report::VideoWriter writer;
  std::vector<std::uint8_t> even;  // the frame cropped to even sizes
  Video(const std::string& path, int w, int h, double fps) : writer(path, w, h, fps) {}
};

ViewRecorder::ViewRecorder() : K_(default_view_intrinsics()), X_WC_(default_view_pose()) {}

void ViewRecorder::set_view(const render::Intrinsics& K, const Pose& X_WC) {
  K_ = K;
  X_WC_ = X_WC;
}

void ViewRecorder::frames(const std::string& dir, int every) {
  if (every < 1) throw Error("frames: every must be a number of steps >= 1");
  dir_ = dir;
  every_ = every;
}

void ViewRecorder::video(const std::string& path, int every) {
  if (every < 0) throw Error("video: every must be a number of steps >= 1 (0: a real-time 30 fps video)");
  if (writer_) throw Error("video: a video is already being written ('" + writer_->writer.path() + "')");
  // One asked for and not yet begun would be replaced without a frame (tg.video_stop() ends it).
  if (!video_forced_ && !video_done_ && !video_path_.empty() && video_path_ != path)
    throw Error("video: '" + video_path_ + "' is already asked for; call tg.video_stop() before another video");
  if (video_path_.empty() || !video_forced_) video_path_ = path;
  video_every_ = every;
  video_done_ = false;
}

void ViewRecorder::force_video(const std::string& path) {
  video_path_ = path;
  video_forced_ = true;
}

std::string ViewRecorder::stop_video() {
  if (writer_) {
    video_note_ = writer_->writer.path() + " (" + std::to_string(writer_->writer.frames()) + " frames)";
    writer_.reset();
  }
  video_done_ = true;
  return video_note_;
}

long long ViewRecorder::video_frames() const { return writer_ ? writer_->writer.frames() : 0; }

void ViewRecorder::overlay(const world::State& s, render::Frame& f) {
  char line[160];
  std::snprintf(line, sizeof line, "t = %.2f s", s.time());
  report::overlay_text(f.rgb.data(), f.width, f.height, 0, line);
  if (s.human_count() == 0) return;
  if (!proximity_ || proximity_model_ != &s.model()) {
    proximity_ = std::make_unique<world::Proximity>(s.model_ptr());
    proximity_model_ = &s.model();
  }
  const world::HumanDistance near = world::nearest_human(*proximity_, s);
  if (near.link < 0) {
    report::overlay_text(f.rgb.data(), f.width, f.height, 1, "no human in the cell");
    return;
  }
  std::snprintf(line, sizeof line, "nearest human: %.3f m", near.distance);
  report::overlay_text(f.rgb.data(), f.width, f.height, 1, line);
}

void ViewRecorder::draw(RenderDevice& device, const std::shared_ptr<const world::Model>& model, const world::State& s,
                        const render::Intrinsics& K, const Pose& X_WC, bool with_overlay, render::Frame& frame) {
  device.renderer().render(device.snapshot(model).posed(s), K, X_WC, frame);
  if (with_overlay) overlay(s, frame);
}

void ViewRecorder::screenshot(RenderDevice& device, const std::shared_ptr<const world::Model>& model, const world::State& s,
                              const std::string& path, bool with_overlay) {
  draw(device, model, s, K_, X_WC_, with_overlay, frame_);
  report::write_png_rgb(path, frame_.width, frame_.height, frame_.rgb.data());
}

void ViewRecorder::record(RenderDevice& device, const std::shared_ptr<const world::Model>& model, const world::State& s) {
  if (every_ > 0 && !dir_.empty() && s.steps() % every_ == 0) {
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%06lld.png", frames_written_++);
    screenshot(device, model, s, dir_ + name, true);
  }
  if (video_path_.empty() || video_done_) return;
  const int every = video_every_ > 0 ? video_every_ : std::max(1, static_cast<int>(std::lround(s.model().settings.rate_hz / 30.0)));
  if (s.steps() % every != 0) return;
  // Codecs want even sizes: the last row / column of an odd view is cropped.
  const int w = K_.width & ~1, h = K_.height & ~1;
  if (!writer_) writer_ = std::make_shared<Video>(video_path_, w, h, s.model().settings.rate_hz / every);
  draw(device, model, s, K_, X_WC_, true, frame_);
  if (w == frame_.width && h == frame_.height) {
    writer_->writer.write(frame_.rgb.data());
    return;
  }
  writer_->even.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  for (int r = 0; r < h; ++r)
    std::copy_n(frame_.rgb.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(frame_.width) * 3,
                static_cast<std::size_t>(w) * 3, writer_->even.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(w) * 3);
  writer_->writer.write(writer_->even.data());
}

std::string ViewRecorder::finish() {
  if (!writer_) return video_note_;
  return stop_video();
}

}  // namespace tg::twin
