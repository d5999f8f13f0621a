#include "recorded/overlay.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "report/png.h"

namespace tg::recorded {
namespace fs = std::filesystem;

namespace {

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

// The colour of a track's volume: its cluster's, grey for a coasting track (no cluster).
cv::Scalar track_colour(const geometry::Track& track, const std::vector<int>& labels) {
  return track.cluster >= 0 ? colour_of(labels[static_cast<std::size_t>(track.cluster)]) : cv::Scalar(160, 160, 160);
}

std::string counts(const perception::Perception& perc) {
  return std::to_string(perc.clusters().cluster_count()) + " clusters, " + std::to_string(perc.obstacles().size()) + " volumes";
}

}  // namespace

void depth_overlay(const DepthFrame& f, const perception::Perception& perc, const std::vector<int>& labels,
                   const std::string& path) {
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
    const cv::Scalar c = colour_of(labels[static_cast<std::size_t>(k)]);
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
    cv::polylines(img, poly, true, cv::Scalar(255, 255, 255), 3, cv::LINE_AA);
    cv::polylines(img, poly, true, track_colour(track, labels), 1, cv::LINE_AA);
    caption(img, "#" + std::to_string(track.id), top_of(poly));
  }
  caption(img, fs::path(f.path).filename().string() + ": " + counts(perc), {6, 16});
  save_bgr(img, path);
}

void top_view(const std::string& name, const perception::Perception& perc, const std::vector<int>& labels,
              const TopView& view, const std::string& path) {
  const int W = 800, H = 800, margin = 40;
  // The view's two image axes of a world point: right, up.
  auto plane = [&](const Vec3& w) {
    const Vec3 q = view.X_VW * w;
    return Eigen::Vector2d(q.x(), view.up_is_z ? q.z() : q.y());
  };
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const Vec3& p : perc.cloud()) {
    lo = lo.cwiseMin(plane(p));
    hi = hi.cwiseMax(plane(p));
  }
  for (const auto& v : perc.obstacles())
    for (const Vec3& p : v.points) {
      lo = lo.cwiseMin(plane(p) - Eigen::Vector2d::Constant(v.radius));
      hi = hi.cwiseMax(plane(p) + Eigen::Vector2d::Constant(v.radius));
    }
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(30, 30, 30));
  if (hi[0] >= lo[0]) {
    const double span = std::max({hi[0] - lo[0], hi[1] - lo[1], 1e-6});
    const double scale = (W - 2 * margin) / span;
    auto project = [&](const Vec3& w, double& x, double& y, double& s) {
      const Eigen::Vector2d a = plane(w);
      x = margin + (a[0] - lo[0]) * scale;
      y = H - margin - (a[1] - lo[1]) * scale;
      s = scale;
      return true;
    };
    std::vector<int> label(perc.cloud().size(), 0);
    for (int k = 0; k < perc.clusters().cluster_count(); ++k)
      for (int i : perc.clusters().cluster(k)) label[static_cast<std::size_t>(i)] = labels[static_cast<std::size_t>(k)];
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
  caption(img, name + " (" + view.what + "): " + counts(perc), {6, 16});
  save_bgr(img, path);
}

}  // namespace tg::recorded
