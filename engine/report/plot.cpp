#include "report/plot.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <limits>

#include "core/error.h"
#include "report/png.h"

namespace tg::report {
namespace {

const cv::Scalar kColors[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214},
                              {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127}};

struct Range {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool valid() const { return lo <= hi; }
  // A range too narrow to tell its ends apart in ticks (empty, or within about a million ulps
  // of its values, e.g. x = 1e6 and 1e6 + 2.3e-10) is widened around its middle.
  void pad() {
    const double mag = std::max(std::abs(lo), std::abs(hi));
    if (hi - lo < std::max(1e-12, 1e-9 * mag)) {
      const double mid = 0.5 * (lo + hi), d = std::max(1e-3, mag * 0.1);
      lo = mid - d;
      hi = mid + d;
    }
  }
};

// Calls f(v) at every multiple of step in [lo, hi] (by count, so that a step below the values'
// resolution cannot loop for ever; at most 1000 ticks).
template <class F>
void for_ticks(double lo, double hi, double step, F&& f) {
  const double k0 = std::ceil(lo / step), k1 = std::floor(hi / step + 1e-12);
  if (!(std::isfinite(k0) && std::isfinite(k1))) return;
  for (double k = k0, n = 0; k <= k1 && n < 1000; k += 1.0, n += 1.0) f(k * step);
}

// "Nice" tick step (1, 2 or 5 times a power of ten) for about n ticks.
double tick_step(double span, int n) {
  const double raw = span / n;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag;
  return (r < 1.5 ? 1.0 : r < 3.5 ? 2.0 : r < 7.5 ? 5.0 : 10.0) * mag;
}

std::string label(double v, double step) {
  char buf[32];
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(buf, sizeof buf, "%.*f", std::min(decimals, 6), std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

void text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.5, int thick = 1) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(30, 30, 30), thick, cv::LINE_AA);
}

// A vertical axis label: drawn into a horizontal strip, rotated, copied to x0 beside the area.
void vertical_label(cv::Mat& img, const std::string& label, const cv::Rect& area, int x0, bool clockwise) {
  cv::Mat strip(30, area.height, CV_8UC3, cv::Scalar(255, 255, 255));
  text(strip, label, {10, 20}, 0.55);
  cv::Mat rot;
  cv::rotate(strip, rot, clockwise ? cv::ROTATE_90_CLOCKWISE : cv::ROTATE_90_COUNTERCLOCKWISE);
  rot.copyTo(img(cv::Rect(x0, area.y, 30, area.height)));
}

void check_size(const char* what, int width, int height) {
  if (width < 200 || height < 200 || width > 8192 || height > 8192)
    throw Error(std::string(what) + ": width and height must be 200..8192 px, got " + std::to_string(width) + " x " +
                std::to_string(height));
}

}  // namespace

void write_png(const Plot& plot, const std::string& path) {
  check_size("plot", plot.width, plot.height);
  Range xr, yl, yr;
  bool any_right = false;
  for (const Series& s : plot.series) {
    if (s.x.size() != s.y.size())
      throw Error("plot '" + plot.title + "': series '" + s.name + "' has " + std::to_string(s.x.size()) + " x and " +
                  std::to_string(s.y.size()) + " y values");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      xr.add(s.x[i]);
      (s.right_axis ? yr : yl).add(s.y[i]);
    }
    any_right = any_right || s.right_axis;
  }
  if (!xr.valid() || (!yl.valid() && !yr.valid())) throw Error("plot '" + plot.title + "': no finite data to draw");
  if (!yl.valid()) yl = yr;
  xr.pad();
  yl.pad();
  if (any_right) yr.pad();

  cv::Mat img(plot.height, plot.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 100, right = any_right ? 80 : 30, top = 50, bottom = 60;
  const cv::Rect area(left, top, plot.width - left - right, plot.height - top - bottom);
  auto px = [&](double x) { return area.x + static_cast<int>(std::lround((x - xr.lo) / (xr.hi - xr.lo) * area.width)); };
  auto py = [&](double y, const Range& r) {
    return area.y + area.height - static_cast<int>(std::lround((y - r.lo) / (r.hi - r.lo) * area.height));
  };
  // Grid and ticks.
  const double xs = tick_step(xr.hi - xr.lo, 8), ys = tick_step(yl.hi - yl.lo, 6);
  for_ticks(xr.lo, xr.hi, xs, [&](double x) {
    cv::line(img, {px(x), area.y}, {px(x), area.y + area.height}, cv::Scalar(232, 232, 232));
    text(img, label(x, xs), {px(x) - 14, area.y + area.height + 20}, 0.45);
  });
  for_ticks(yl.lo, yl.hi, ys, [&](double y) {
    cv::line(img, {area.x, py(y, yl)}, {area.x + area.width, py(y, yl)}, cv::Scalar(232, 232, 232));
    const std::string t = label(y, ys);
    int base = 0;
    const cv::Size sz = cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
    text(img, t, {area.x - 8 - sz.width, py(y, yl) + 5}, 0.45);
  });
  if (any_right) {
    const double rs = tick_step(yr.hi - yr.lo, 6);
    for_ticks(yr.lo, yr.hi, rs, [&](double y) { text(img, label(y, rs), {area.x + area.width + 8, py(y, yr) + 5}, 0.45); });
  }
  cv::rectangle(img, area, cv::Scalar(90, 90, 90));
  // Data, then a faded box with the legend over it.
  int k = 0;
  for (const Series& s : plot.series) {
    const cv::Scalar c = kColors[k++ % 8];
    const Range& r = s.right_axis ? yr : yl;
    std::vector<cv::Point> run;
    auto flush = [&] {
      if (run.size() > 1) cv::polylines(img, run, false, c, 2, cv::LINE_AA);
      run.clear();
    };
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        flush();
        continue;
      }
      const cv::Point p(px(s.x[i]), py(s.y[i], r));
      if (s.markers) cv::circle(img, p, s.line ? 4 : 2, c, cv::FILLED, cv::LINE_AA);
      if (s.line) run.push_back(p);
    }
    flush();
  }
  int widest = 0;
  for (const Series& s : plot.series) {
    int base = 0;
    widest = std::max(widest, cv::getTextSize(s.name + (s.right_axis ? " (right axis)" : ""), cv::FONT_HERSHEY_SIMPLEX,
                                              0.5, 1, &base).width);
  }
  const cv::Rect box = cv::Rect(area.x + 6, area.y + 4, widest + 50, 20 * static_cast<int>(plot.series.size()) + 6) &
                       cv::Rect(0, 0, img.cols, img.rows);
  cv::Mat roi = img(box);
  roi.convertTo(roi, -1, 0.2, 204.0);  // fade what is under the legend
  k = 0;
  for (const Series& s : plot.series) {
    const int ly = area.y + 18 + 20 * k;
    cv::line(img, {area.x + 12, ly - 5}, {area.x + 40, ly - 5}, kColors[k % 8], 3);
    text(img, s.name + (s.right_axis ? " (right axis)" : ""), {area.x + 46, ly}, 0.5);
    ++k;
  }
  text(img, plot.title, {left, 32}, 0.7, 2);
  text(img, plot.xlabel, {area.x + area.width / 2 - 40, plot.height - 15}, 0.55);
  if (!plot.ylabel.empty()) vertical_label(img, plot.ylabel, area, 4, false);
  if (any_right && !plot.ylabel_right.empty()) vertical_label(img, plot.ylabel_right, area, plot.width - 32, true);
  cv::Mat rgb;
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  write_png_rgb(path, rgb.cols, rgb.rows, rgb.ptr<std::uint8_t>(0));
}

namespace {

// A perceptually ordered blue-to-yellow ramp (viridis-like), t in [0, 1], as BGR.
cv::Scalar ramp(double t) {
  static const double stops[5][3] = {{84, 1, 68}, {139, 82, 59}, {141, 145, 33}, {98, 201, 94}, {37, 231, 253}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  const double f = t - i;
  return {stops[i][0] + f * (stops[i + 1][0] - stops[i][0]), stops[i][1] + f * (stops[i + 1][1] - stops[i][1]),
          stops[i][2] + f * (stops[i + 1][2] - stops[i][2])};
}

}  // namespace

void write_png(const Heatmap& map, const std::string& path) {
  check_size("heatmap", map.width, map.height);
  const std::size_t nx = map.x.size(), ny = map.y.size();
  if (nx == 0 || ny == 0 || map.values.size() != ny)
    throw Error("heatmap '" + map.title + "': needs " + std::to_string(ny) + " rows of " + std::to_string(nx) + " values");
  for (const auto& row : map.values)
    if (row.size() != nx) throw Error("heatmap '" + map.title + "': every row needs " + std::to_string(nx) + " values");
  // The axes place the cells and the markers: finite and strictly increasing.
  auto check_axis = [&](const std::vector<double>& a, const char* name) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!std::isfinite(a[i]) || std::fabs(a[i]) > 1e300)
        throw Error("heatmap '" + map.title + "': " + name + "[" + std::to_string(i + 1) + "] is not a finite number within +-1e300");
      if (i > 0 && !(a[i] > a[i - 1]))
        throw Error("heatmap '" + map.title + "': " + name + " must be strictly increasing (" + name + "[" +
                    std::to_string(i + 1) + "] is not above " + name + "[" + std::to_string(i) + "])");
    }
  };
  check_axis(map.x, "x");
  check_axis(map.y, "y");
  // A marker lies within the cells: from half a cell before the first centre to half a cell after
  // the last.
  auto within = [](const std::vector<double>& a, double v) {
    if (!std::isfinite(v)) return false;
    if (a.size() == 1) return true;  // one cell: drawn at its centre
    const std::size_t n = a.size();
    return v >= a[0] - 0.5 * (a[1] - a[0]) && v <= a[n - 1] + 0.5 * (a[n - 1] - a[n - 2]);
  };
  for (std::size_t k = 0; k < map.markers.size(); ++k) {
    const Marker& m = map.markers[k];
    if (!within(map.x, m.x) || !within(map.y, m.y))
      throw Error("heatmap '" + map.title + "': marker " + std::to_string(k + 1) + " ('" + m.label + "') at (" +
                  number_text(m.x) + ", " + number_text(m.y) + ") is not a finite point within the cells");
  }
  Range vr;
  for (const auto& row : map.values)
    for (double v : row) vr.add(v);
  if (!vr.valid()) throw Error("heatmap '" + map.title + "': no finite values");
  vr.pad();
  cv::Mat img(map.height, map.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 100, right = 130, top = 50, bottom = 70;
  const cv::Rect area(left, top, map.width - left - right, map.height - top - bottom);
  const double cw = static_cast<double>(area.width) / static_cast<double>(nx);
  const double ch = static_cast<double>(area.height) / static_cast<double>(ny);
  for (std::size_t iy = 0; iy < ny; ++iy)
    for (std::size_t ix = 0; ix < nx; ++ix) {
      const double v = map.values[iy][ix];
      const cv::Point a(area.x + static_cast<int>(std::lround(ix * cw)), area.y + area.height - static_cast<int>(std::lround((iy + 1) * ch)));
      const cv::Point b(area.x + static_cast<int>(std::lround((ix + 1) * cw)), area.y + area.height - static_cast<int>(std::lround(iy * ch)));
      cv::rectangle(img, a, b, std::isfinite(v) ? ramp((v - vr.lo) / (vr.hi - vr.lo)) : cv::Scalar(190, 190, 190), cv::FILLED);
    }
  cv::rectangle(img, area, cv::Scalar(90, 90, 90));
  // Axis labels at a few cells.
  auto tick = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return std::string(buf);
  };
  const std::size_t xstep = std::max<std::size_t>(1, nx / 8), ystep = std::max<std::size_t>(1, ny / 8);
  for (std::size_t ix = 0; ix < nx; ix += xstep)
    text(img, tick(map.x[ix]), {area.x + static_cast<int>((ix + 0.5) * cw) - 14, area.y + area.height + 20}, 0.45);
  for (std::size_t iy = 0; iy < ny; iy += ystep) {
    const std::string t = tick(map.y[iy]);
    int base = 0;
    const cv::Size sz = cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
    text(img, t, {area.x - 8 - sz.width, area.y + area.height - static_cast<int>((iy + 0.5) * ch) + 5}, 0.45);
  }
  // Markers at their position between the cell centres: the cell index interpolated over the
  // axis values, so that a log-spaced axis places them as its cells are placed.
  auto cell_index = [](const std::vector<double>& a, double v) {
    if (a.size() == 1) return 0.0;
    std::size_t i = 0;
    while (i + 2 < a.size() && v > a[i + 1]) ++i;
    return static_cast<double>(i) + (v - a[i]) / (a[i + 1] - a[i]);
  };
  auto mx = [&](double x) { return area.x + static_cast<int>(std::lround((0.5 + cell_index(map.x, x)) * cw)); };
  auto my = [&](double y) {
    return area.y + area.height - static_cast<int>(std::lround((0.5 + cell_index(map.y, y)) * ch));
  };
  for (const Marker& m : map.markers) {
    const cv::Point p(mx(m.x), my(m.y));
    cv::drawMarker(img, p, cv::Scalar(255, 255, 255), cv::MARKER_TILTED_CROSS, 18, 4, cv::LINE_AA);
    cv::drawMarker(img, p, cv::Scalar(20, 20, 20), cv::MARKER_TILTED_CROSS, 16, 2, cv::LINE_AA);
    cv::putText(img, m.label, {p.x + 10, p.y - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 3, cv::LINE_AA);
    text(img, m.label, {p.x + 10, p.y - 8}, 0.5);
  }
  // Colour bar.
  const cv::Rect bar(area.x + area.width + 20, area.y, 22, area.height);
  for (int r = 0; r < bar.height; ++r)
    cv::line(img, {bar.x, bar.y + r}, {bar.x + bar.width, bar.y + r}, ramp(1.0 - static_cast<double>(r) / bar.height));
  cv::rectangle(img, bar, cv::Scalar(90, 90, 90));
  for (int k = 0; k <= 4; ++k) {
    const double v = vr.lo + (vr.hi - vr.lo) * k / 4.0;
    text(img, tick(v), {bar.x + bar.width + 6, bar.y + bar.height - k * bar.height / 4 + 5}, 0.45);
  }
  text(img, map.value_label, {bar.x - 10, bar.y - 10}, 0.5);
  text(img, map.title, {left, 32}, 0.7, 2);
  text(img, map.xlabel, {area.x + area.width / 2 - 40, map.height - 20}, 0.55);
  if (!map.ylabel.empty()) vertical_label(img, map.ylabel, area, 4, false);
  cv::Mat rgb;
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  write_png_rgb(path, rgb.cols, rgb.rows, rgb.ptr<std::uint8_t>(0));
}

void overlay_text(unsigned char* rgb, int width, int height, int line, const std::string& text) {
  cv::Mat img(height, width, CV_8UC3, rgb);
  const double scale = std::max(0.4, width / 1600.0);
  const int step = static_cast<int>(std::lround(28 * scale / 0.6));
  const cv::Point p(10, 10 + step * (line + 1) - step / 4);
  cv::putText(img, text, p, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(20, 20, 20), 4, cv::LINE_AA);
  cv::putText(img, text, p, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

}  // namespace tg::report
