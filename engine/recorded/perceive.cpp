#include "recorded/perceive.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "core/error.h"
#include "core/json.h"
#include "recorded/recorded.h"
#include "report/png.h"

namespace tg::recorded {
namespace fs = std::filesystem;

namespace {

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

cv::Scalar colour_of(int label) {
  unsigned char rgb[3];
  label_colour(label, rgb);
  return cv::Scalar(rgb[2], rgb[1], rgb[0]);  // OpenCV draws BGR
}

// The outline of a volume in an image: the 2-D convex hull of its support points' circles.
// `project` maps a world point to (pixel x, pixel y, pixels per metre there); false behind the camera.
template <class Project>
std::vector<cv::Point> outline(const geometry::Volume& v, Project project) {
  std::vector<cv::Point2f> ring;
  for (const Vec3& p : v.points) {
    double x = 0, y = 0, scale = 0;
    if (!project(p, x, y, scale)) continue;
    const double r = std::max(1.0, v.radius * scale);
    for (int k = 0; k < 24; ++k) {
      const double a = 2.0 * M_PI * k / 24.0;
      ring.emplace_back(static_cast<float>(x + r * std::cos(a)), static_cast<float>(y + r * std::sin(a)));
    }
  }
  std::vector<cv::Point2f> hull;
  if (ring.size() >= 3) cv::convexHull(ring, hull);
  std::vector<cv::Point> out;
  for (const auto& q : hull) out.emplace_back(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
  return out;
}

// Where a volume's label goes: just above its outline's top point, kept inside the image.
cv::Point top_of(const std::vector<cv::Point>& poly) {
  cv::Point top = poly[0];
  for (const cv::Point& q : poly)
    if (q.y < top.y) top = q;
  return {std::max(2, top.x - 8), std::max(30, top.y - 4)};
}

void caption(cv::Mat& img, const std::string& text, cv::Point at) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

void save_bgr(const cv::Mat& bgr, const std::string& path) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  report::write_png_rgb(path, rgb.cols, rgb.rows, rgb.data);
}

// The depth frame in grey (near is light), cluster points in their colours, volume outlines.
void depth_overlay(const DepthFrame& f, const perception::Perception& perc, const std::string& path) {
  const perception::DepthCamera& K = f.camera;
  cv::Mat img(K.height, K.width, CV_8UC3, cv::Scalar(0, 0, 0));
  float zmax = 0.0f;
  for (float z : f.depth) zmax = std::max(zmax, z);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const float z = f.depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(K.width) + static_cast<std::size_t>(u)];
      const int g = z > 0.0f ? static_cast<int>(60 + 170 * (1.0f - z / std::max(zmax, 1e-3f))) : 0;
      img.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uchar>(g), static_cast<uchar>(g), static_cast<uchar>(g));
    }
  const Pose X_CW = K.X_WC.inverse();
  auto project = [&](const Vec3& w, double& x, double& y, double& scale) {
    const Vec3 c = X_CW * w;
    if (c.z() < 0.05) return false;
    x = K.fx * c.x() / c.z() + K.cx;
    y = K.fy * c.y() / c.z() + K.cy;
    scale = K.fx / c.z();
    return true;
  };
  // Cluster points on a layer blended half over the depth, so that the depth stays readable.
  const auto& cl = perc.clusters();
  cv::Mat layer = img.clone();
  for (int k = 0; k < cl.cluster_count(); ++k) {
    const cv::Scalar c = colour_of(k + 1);
    for (int i : cl.cluster(k)) {
      double x = 0, y = 0, s = 0;
      if (!project(perc.cloud()[static_cast<std::size_t>(i)], x, y, s)) continue;
      const int r = std::max(1, static_cast<int>(0.5 * perc.params().voxel * s));
      cv::circle(layer, {static_cast<int>(x), static_cast<int>(y)}, r, c, cv::FILLED);
    }
  }
  cv::addWeighted(img, 0.45, layer, 0.55, 0.0, img);
  for (std::size_t k = 0; k < perc.obstacles().size(); ++k) {
    const auto& track = perc.tracks()[k];
    const auto poly = outline(perc.obstacles()[k], project);
    if (poly.size() < 3) continue;
    const cv::Scalar c = track.cluster >= 0 ? colour_of(track.cluster + 1) : cv::Scalar(160, 160, 160);
    cv::polylines(img, poly, true, cv::Scalar(255, 255, 255), 3, cv::LINE_AA);
    cv::polylines(img, poly, true, c, 1, cv::LINE_AA);
    caption(img, "#" + std::to_string(track.id), top_of(poly));
  }
  caption(img, fs::path(f.path).filename().string() + ": " + std::to_string(cl.cluster_count()) + " clusters, " +
                   std::to_string(perc.obstacles().size()) + " volumes",
          {6, 16});
  save_bgr(img, path);
}

// A cloud without a depth frame: a top view (x right, y up) at equal scale.
void top_view(const std::string& name, const perception::Perception& perc, const std::string& path) {
  const int W = 800, H = 800, margin = 40;
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (const Vec3& p : perc.cloud())
    for (int a = 0; a < 2; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  for (const auto& v : perc.obstacles())
    for (const Vec3& p : v.points)
      for (int a = 0; a < 2; ++a) {
        lo[a] = std::min(lo[a], p[a] - v.radius);
        hi[a] = std::max(hi[a], p[a] + v.radius);
      }
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(30, 30, 30));
  if (hi[0] >= lo[0]) {
    const double span = std::max({hi[0] - lo[0], hi[1] - lo[1], 1e-6});
    const double scale = (W - 2 * margin) / span;
    auto project = [&](const Vec3& w, double& x, double& y, double& s) {
      x = margin + (w.x() - lo[0]) * scale;
      y = H - margin - (w.y() - lo[1]) * scale;
      s = scale;
      return true;
    };
    std::vector<int> label(perc.cloud().size(), 0);
    for (int k = 0; k < perc.clusters().cluster_count(); ++k)
      for (int i : perc.clusters().cluster(k)) label[static_cast<std::size_t>(i)] = k + 1;
    for (std::size_t i = 0; i < perc.cloud().size(); ++i) {
      double x = 0, y = 0, s = 0;
      project(perc.cloud()[i], x, y, s);
      const cv::Scalar c = label[i] ? colour_of(label[i]) : cv::Scalar(110, 110, 110);
      cv::circle(img, {static_cast<int>(x), static_cast<int>(y)}, 1, c, cv::FILLED);
    }
    for (std::size_t k = 0; k < perc.obstacles().size(); ++k) {
      const auto poly = outline(perc.obstacles()[k], project);
      if (poly.size() < 3) continue;
      cv::polylines(img, poly, true, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      caption(img, "#" + std::to_string(perc.tracks()[k].id), top_of(poly));
    }
    // A scale bar of a round length.
    const double bar = std::pow(10.0, std::floor(std::log10(span / 4)));
    cv::line(img, {margin, H - 15}, {margin + static_cast<int>(bar * scale), H - 15}, cv::Scalar(255, 255, 255), 2);
    char t[32];
    std::snprintf(t, sizeof t, "%g m", bar);
    caption(img, t, {margin + static_cast<int>(bar * scale) + 8, H - 10});
  }
  caption(img, name + " (top view, x right, y up): " + std::to_string(perc.clusters().cluster_count()) + " clusters, " +
                   std::to_string(perc.obstacles().size()) + " volumes",
          {6, 16});
  save_bgr(img, path);
}

void write_stage(JsonWriter& j, const char* name, const StageStats& s) {
  j.key(name).begin_object();
  j.key("mean_ms").value(s.mean_s() * 1e3);
  j.key("std_ms").value(s.stddev_s() * 1e3);
  j.key("max_ms").value(s.max_s * 1e3);
  j.key("count").value(static_cast<long long>(s.count));
  j.end_object();
}

void write_point(JsonWriter& j, const Vec3& p) {
  j.begin_array().value(p.x()).value(p.y()).value(p.z()).end_array();
}

class InfoCache {
 public:
  InfoCache(const PerceiveOptions& o) : o_(o) {}
  const CameraInfo& for_png(const std::string& png) {
    std::string path = o_.intrinsics;
    if (path.empty()) {
      const auto beside = info_beside(png);
      if (!beside)
        throw Error(png + ": no camera intrinsics: give --intrinsics FILE.json (or put " +
                    fs::path(png).replace_extension(".json").filename().string() + " beside it)");
      path = *beside;
    }
    auto it = cache_.find(path);
    if (it == cache_.end()) {
      CameraInfo info = read_camera_info(path);
      if (o_.depth_scale) info.depth_scale = *o_.depth_scale;
      it = cache_.emplace(path, std::move(info)).first;
    }
    return it->second;
  }

 private:
  const PerceiveOptions& o_;
  std::map<std::string, CameraInfo> cache_;
};

}  // namespace

void validate(const PerceiveOptions& o) {
  if (o.inputs.empty()) throw Error("perceive: no input files (depth .png or .pcd)");
  if (o.out_dir.empty()) throw Error("perceive: needs an output folder");
  if (o.cameras < 1 || o.cameras > 16) throw Error("perceive: cameras must be 1..16, got " + std::to_string(o.cameras));
  if (o.depth_scale && !(std::isfinite(*o.depth_scale) && *o.depth_scale > 0)) {
    char got[32];
    std::snprintf(got, sizeof got, "%g", *o.depth_scale);
    throw Error(std::string("perceive: depth_scale must be a number > 0 (units per metre, 1000 for millimetres), got ") + got);
  }
  perception::validate(o.params);
}

PerceiveResult perceive(const PerceiveOptions& o, std::ostream* log) {
  validate(o);
  for (const std::string& in : o.inputs) {
    const std::string e = lower_extension(in);
    if (e != ".png" && e != ".pcd") throw Error(in + ": unknown input type '" + e + "' (give depth .png or .pcd files)");
    if (!fs::exists(in)) throw Error(in + ": cannot open (missing file?)");
  }
  // Background frames: files, or folders of them (every .png inside, by name).
  std::vector<std::string> background;
  for (const std::string& b : o.background) {
    if (fs::is_directory(b)) {
      std::vector<std::string> found;
      for (const auto& e : fs::directory_iterator(b))
        if (e.is_regular_file() && lower_extension(e.path().string()) == ".png") found.push_back(e.path().string());
      if (found.empty()) throw Error(b + ": a background folder without .png frames");
      std::sort(found.begin(), found.end());
      background.insert(background.end(), found.begin(), found.end());
      continue;
    }
    if (lower_extension(b) != ".png") throw Error(b + ": a background frame must be a depth .png (or a folder of them)");
    background.push_back(b);
  }
  const int N = o.cameras;
  const std::size_t n = static_cast<std::size_t>(N);
  if (N > 1) {
    for (const std::string& in : o.inputs)
      if (lower_extension(in) == ".pcd") throw Error(in + ": a frame set of " + std::to_string(N) + " cameras takes depth .png files only");
    if (o.inputs.size() % n != 0)
      throw Error("perceive: " + std::to_string(o.inputs.size()) + " depth frames do not make whole sets of " + std::to_string(N) +
                  " cameras (give them set by set, camera 1 first)");
    if (background.size() % n != 0)
      throw Error("perceive: " + std::to_string(background.size()) + " background frames do not make whole sets of " +
                  std::to_string(N) + " cameras");
    if (!o.trajectory.empty())
      throw Error("perceive: a trajectory gives one camera's poses; with several cameras each frame's pose comes from its JSON");
  }
  std::vector<Pose> trajectory;
  if (!o.trajectory.empty()) trajectory = read_trajectory_log(o.trajectory);

  InfoCache infos(o);
  perception::Perception perc(o.params);
  perc.begin_background(N);
  std::vector<int> cam_w(n, 0), cam_h(n, 0);  // each camera's image size, from its first frame
  auto check_size = [&](std::size_t c, const DepthFrame& f) {
    if (cam_w[c] == 0) {
      cam_w[c] = f.camera.width;
      cam_h[c] = f.camera.height;
      return;
    }
    if (f.camera.width != cam_w[c] || f.camera.height != cam_h[c])
      throw Error(f.path + ": is " + std::to_string(f.camera.width) + " x " + std::to_string(f.camera.height) +
                  " but the frames before it (and the background) " + (N > 1 ? "of camera " + std::to_string(c + 1) + " " : "") +
                  "are " + std::to_string(cam_w[c]) + " x " + std::to_string(cam_h[c]));
  };
  for (std::size_t k = 0; k < background.size(); ++k) {
    const DepthFrame f = read_depth_frame(background[k], infos.for_png(background[k]));
    check_size(k % n, f);
    perc.learn_background(static_cast<int>(k % n), f.view());
  }

  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec || !fs::is_directory(o.out_dir)) throw Error(o.out_dir + ": cannot create the output folder");

  PerceiveResult result;
  std::set<std::string> stems;
  int depth_index = 0;
  std::vector<DepthFrame> frames(n);
  std::vector<perception::DepthView> views(n);
  bool background_set = !background.empty();
  for (std::size_t first = 0; first < o.inputs.size();) {
    const bool cloud_file = lower_extension(o.inputs[first]) == ".pcd";
    const std::size_t count = cloud_file ? 1 : n;
    const std::string& in = o.inputs[first];
    FrameResult r;
    r.input = in;
    r.inputs.assign(o.inputs.begin() + static_cast<long>(first), o.inputs.begin() + static_cast<long>(first + count));
    first += count;
    r.stem = fs::path(in).stem().string();
    for (int k = 2; stems.count(r.stem); ++k) r.stem = fs::path(in).stem().string() + "_" + std::to_string(k);
    stems.insert(r.stem);
    r.cloud_file = cloud_file;
    if (o.independent) perc.reset_tracks();
    const double before = perc.timings().total.total_s;
    if (r.cloud_file) {
      const Cloud c = read_pcd(in);
      r.dropped = c.dropped;
      perc.update_points(c.points, {});
    } else {
      for (std::size_t c = 0; c < n; ++c) {
        const std::string& file = r.inputs[c];
        frames[c] = read_depth_frame(file, infos.for_png(file));
        if (!trajectory.empty()) {
          if (depth_index >= static_cast<int>(trajectory.size()))
            throw Error(o.trajectory + ": has " + std::to_string(trajectory.size()) + " poses, too few for depth frame " +
                        std::to_string(depth_index + 1) + " (" + file + ")");
          frames[c].camera.X_WC = trajectory[static_cast<std::size_t>(depth_index)];
        }
        ++depth_index;
        check_size(c, frames[c]);
        if (!background_set) perc.no_background(static_cast<int>(c), cam_w[c], cam_h[c]);
        views[c] = frames[c].view();
        r.valid_pixels += frames[c].valid;
      }
      background_set = true;
      perc.update(views, {});
      r.foreground = perc.foreground_pixels();
    }
    r.total_ms = (perc.timings().total.total_s - before) * 1e3;
    r.points = static_cast<long long>(perc.cloud().size());
    const auto& cl = perc.clusters();
    std::vector<Vec3> pts;
    std::vector<int> labels;
    for (int k = 0; k < cl.cluster_count(); ++k) {
      r.cluster_sizes.push_back(static_cast<int>(cl.cluster(k).size()));
      for (int i : cl.cluster(k)) {
        pts.push_back(perc.cloud()[static_cast<std::size_t>(i)]);
        labels.push_back(k + 1);
      }
    }
    r.volumes = perc.obstacles();
    for (const auto& t : perc.tracks()) r.track_ids.push_back(t.id);

    const fs::path base = fs::path(o.out_dir) / r.stem;
    if (!pts.empty()) {
      write_labelled_cloud(base.string() + "_clusters.pcd", pts, labels);
      write_labelled_cloud(base.string() + "_clusters.ply", pts, labels);
    }
    JsonWriter j;
    j.begin_object();
    j.key("input").value(in);
    j.key("inputs").begin_array();
    for (const std::string& f : r.inputs) j.value(f);
    j.end_array();
    j.key("points").value(r.points);
    j.key("clusters").begin_array();
    for (int k = 0; k < cl.cluster_count(); ++k) {
      Vec3 c = Vec3::Zero();
      for (int i : cl.cluster(k)) c += perc.cloud()[static_cast<std::size_t>(i)];
      c /= static_cast<double>(std::max<std::size_t>(1, cl.cluster(k).size()));
      j.begin_object().key("label").value(static_cast<long long>(k + 1));
      j.key("points").value(static_cast<long long>(cl.cluster(k).size()));
      j.key("centroid");
      write_point(j, c);
      j.end_object();
    }
    j.end_array();
    j.key("volumes").begin_array();
    for (std::size_t k = 0; k < r.volumes.size(); ++k) {
      const auto& t = perc.tracks()[k];
      j.begin_object().key("track").value(static_cast<long long>(t.id));
      j.key("cluster_label").value(static_cast<long long>(t.cluster >= 0 ? t.cluster + 1 : 0));
      j.key("radius").value(r.volumes[k].radius);
      j.key("points").begin_array();
      for (const Vec3& p : r.volumes[k].points) write_point(j, p);
      j.end_array().end_object();
    }
    j.end_array();
    j.key("total_ms").value(r.total_ms);
    j.end_object();
    write_text_file(base.string() + "_volumes.json", j.str());
    if (r.cloud_file) top_view(fs::path(in).filename().string(), perc, base.string() + "_overlay.png");
    else
      for (std::size_t c = 0; c < n; ++c) {
        // One image per camera of the set: X_overlay.png, or X_cam1_overlay.png ... for a set.
        depth_overlay(frames[c], perc,
                      base.string() + (N > 1 ? "_cam" + std::to_string(c + 1) : std::string()) + "_overlay.png");
      }
    if (log) {
      *log << in;
      for (std::size_t c = 1; c < r.inputs.size(); ++c) *log << " + " << fs::path(r.inputs[c]).filename().string();
      *log << ": ";
      if (r.cloud_file) *log << r.points << " points" << (r.dropped ? " (" + std::to_string(r.dropped) + " non-finite left out)" : "");
      else
        *log << frames[0].camera.width << " x " << frames[0].camera.height << (N > 1 ? " x " + std::to_string(N) + " cameras" : "")
             << ", " << r.foreground << " foreground pixels, " << r.points << " points";
      char ms[32];
      std::snprintf(ms, sizeof ms, "%.2f", r.total_ms);
      *log << ", " << cl.cluster_count() << " clusters, " << r.volumes.size() << " volumes, " << ms << " ms\n";
    }
    result.frames.push_back(std::move(r));
  }
  result.timings = perc.timings();

  JsonWriter j;
  j.begin_object();
  j.key("frames").begin_array();
  for (const FrameResult& r : result.frames) {
    j.begin_object().key("input").value(r.input).key("stem").value(r.stem);
    j.key("points").value(r.points);
    if (!r.cloud_file) j.key("foreground_pixels").value(r.foreground).key("valid_pixels").value(r.valid_pixels);
    else j.key("dropped_points").value(r.dropped);
    j.key("clusters").value(static_cast<long long>(r.cluster_sizes.size()));
    j.key("volumes").value(static_cast<long long>(r.volumes.size()));
    j.key("total_ms").value(r.total_ms);
    j.end_object();
  }
  j.end_array();
  j.key("timings").begin_object();
  const auto& t = result.timings;
  write_stage(j, "background", t.background);
  write_stage(j, "cloud", t.cloud);
  write_stage(j, "self_filter", t.self_filter);
  write_stage(j, "clustering", t.clustering);
  write_stage(j, "volumes", t.volumes);
  write_stage(j, "total", t.total);
  j.end_object();
  j.end_object();
  write_text_file((fs::path(o.out_dir) / "perceive.json").string(), j.str());
  return result;
}

}  // namespace tg::recorded
