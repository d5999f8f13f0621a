#pragma once
// Synthetic recordings shared by the recorded-data tests: a depth camera's frames and clouds.
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "core/types.h"

namespace tg::test {

inline const char* kInfo320 = R"({"width": 320, "height": 240, "fx": 300, "fy": 300, "cx": 159.5, "cy": 119.5,
  "depth_scale": 1000, "camera_to_world": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})";

// A wall 3 m away; with `box`, a 0.4 x 0.6 m board 2 m away in the middle of the view.
inline std::vector<std::uint16_t> synthetic_depth(bool box) {
  std::vector<std::uint16_t> mm(320 * 240, 3000);
  if (box)
    for (int v = 0; v < 240; ++v)
      for (int u = 0; u < 320; ++u) {
        const double x = (u - 159.5) / 300 * 2.0, y = (v - 119.5) / 300 * 2.0;
        if (std::fabs(x) < 0.2 && std::fabs(y) < 0.3) mm[static_cast<std::size_t>(v) * 320 + static_cast<std::size_t>(u)] = 2000;
      }
  for (int u = 0; u < 320; ++u) mm[static_cast<std::size_t>(u)] = 0;  // a row without measurements
  return mm;
}

// Points on a grid of `step` filling the box lo..hi, appended to `out`.
inline void add_grid(std::vector<Vec3>& out, const Vec3& lo, const Vec3& hi, double step) {
  const auto n = [&](int k) { return static_cast<int>(std::floor((hi[k] - lo[k]) / step + 1e-9)) + 1; };
  for (int i = 0; i < n(0); ++i)
    for (int j = 0; j < n(1); ++j)
      for (int k = 0; k < n(2); ++k) out.emplace_back(lo + step * Vec3(i, j, k));
}

// A solid cube of points, edge 2 * half, on a 2 cm grid.
inline std::vector<Vec3> cube(const Vec3& centre, double half) {
  std::vector<Vec3> out;
  add_grid(out, centre - Vec3::Constant(half), centre + Vec3::Constant(half), 0.02);
  return out;
}

inline std::vector<Vec3> joined(std::initializer_list<std::vector<Vec3>> parts) {
  std::vector<Vec3> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// A floor 1 m below the sensor (z up) with two boxes on it, the smaller one first in the file.
inline std::vector<Vec3> floor_and_boxes(std::size_t* small_box, std::size_t* large_box) {
  std::vector<Vec3> pts;
  add_grid(pts, Vec3(-1.5, -1.5, -1), Vec3(1.5, 1.5, -1), 0.02);
  const std::size_t before = pts.size();
  add_grid(pts, Vec3(-0.8, 0.3, -1), Vec3(-0.5, 0.6, -0.6), 0.02);
  *small_box = pts.size() - before;
  add_grid(pts, Vec3(0.4, -0.2, -1), Vec3(0.8, 0.2, -0.2), 0.02);
  *large_box = pts.size() - before - *small_box;
  return pts;
}

// An ASCII PCD of x, y, z with the VIEWPOINT given (tx ty tz qw qx qy qz).
inline std::string pcd_text(const std::vector<Vec3>& points, const std::string& viewpoint = "0 0 0 1 0 0 0") {
  std::ostringstream s;
  s << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
    << points.size() << "\nHEIGHT 1\nVIEWPOINT " << viewpoint << "\nPOINTS " << points.size() << "\nDATA ascii\n";
  s.precision(9);
  for (const Vec3& p : points) s << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  return s.str();
}

}  // namespace tg::test
