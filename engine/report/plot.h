#pragma once
// Line and scatter plots written as PNG (OpenCV drawing): what runs and benchmarks use for
// their figures (paper Fig. 10, 11, 13, 14). Axes get ticks from the data range.
#include <string>
#include <vector>

namespace tg::report {

struct Series {
  std::string name;
  std::vector<double> x, y;
  bool markers = false;  // draw a dot at every point
  bool line = true;      // join the points (false with markers: a scatter plot)
  bool right_axis = false;  // plot against the right-hand y axis
};

struct Plot {
  std::string title, xlabel, ylabel, ylabel_right;
  std::vector<Series> series;
  int width = 900, height = 540;
};

// tg::Error when the file cannot be written, the size is outside 200..8192 px, a series has x
// and y of different lengths, or there is nothing finite to draw.
void write_png(const Plot& plot, const std::string& path);

// A heatmap of values[iy][ix] over the grid x[ix], y[iy], with a colour bar and labelled
// markers (e.g. known parameter sets). NaN cells are grey.
struct Marker {
  double x = 0.0, y = 0.0;
  std::string label;
};
struct Heatmap {
  std::string title, xlabel, ylabel, value_label;
  std::vector<double> x, y;
  std::vector<std::vector<double>> values;
  std::vector<Marker> markers;
  int width = 900, height = 640;
};
void write_png(const Heatmap& map, const std::string& path);

// Writes a line of text into an RGB image (row-major, 3 bytes per pixel) at the top left,
// line 0 first: white with a dark outline, readable on any background.
void overlay_text(unsigned char* rgb, int width, int height, int line, const std::string& text);

}  // namespace tg::report
