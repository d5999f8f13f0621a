// Plots of degenerate and extreme data ranges draw, in bounded time, instead of looping over
// ticks the values cannot resolve.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "report/plot.h"
#include "test_support.h"

namespace tg::report {
namespace {

void draw(const std::vector<double>& x, const std::vector<double>& y) {
  test::TempDir d;
  Plot p;
  p.title = "range";
  p.series.push_back({"s", x, y});
  const std::string file = d.path("p.png");
  write_png(p, file);
  EXPECT_TRUE(std::filesystem::exists(file));
}

TEST(Plot, AnyFiniteRangeDraws) {
  draw({1e6, 1e6 + 2.3e-10}, {1, 2});                  // one ulp wide
  draw({1765000000, 1765000100, 1765000200}, {1, 2, 3});  // epoch seconds
  draw({-1e300, 1e300}, {1, 2});                       // the widest
  draw({1e-300, 2e-300}, {1, 2});                      // the narrowest
  draw({5, 5, 5}, {7, 7, 7});                          // a single point
}

TEST(Plot, NothingFiniteIsAnError) {
  test::TempDir d;
  Plot p;
  p.series.push_back({"s", {NAN, INFINITY}, {1, 2}});
  EXPECT_THROW(write_png(p, d.path("p.png")), Error);
}

// A heatmap's axes place its cells and markers: axes that are not finite and strictly increasing,
// and markers outside the cells, are errors (equal end values divided by zero, a NaN marker
// became an undefined pixel); a marker on a log-spaced axis sits where its cells are.
std::string heatmap_error(std::vector<double> x, std::vector<double> y, std::vector<Marker> markers) {
  test::TempDir d;
  Heatmap h;
  h.title = "h";
  h.x = std::move(x);
  h.y = std::move(y);
  h.values.assign(h.y.size(), std::vector<double>(h.x.size(), 1.0));
  h.values[0][0] = 2.0;
  h.markers = std::move(markers);
  try {
    write_png(h, d.path("h.png"));
  } catch (const Error& e) {
    return e.what();
  }
  return std::filesystem::exists(d.path("h.png")) ? "" : "no file";
}

TEST(Heatmap, AxesAndMarkersAreChecked) {
  EXPECT_EQ(heatmap_error({1, 2, 3}, {0.001, 0.01, 0.1, 1}, {{2.5, 0.05, "log"}, {3.5, 1.4, "edge"}}), "");
  EXPECT_EQ(heatmap_error({1}, {4}, {{1, 4, "one"}}), "");
  EXPECT_NE(heatmap_error({1, 1}, {1, 2}, {}).find("x must be strictly increasing (x[2] is not above x[1])"), std::string::npos);
  EXPECT_NE(heatmap_error({1, 2}, {2, 1}, {}).find("y must be strictly increasing"), std::string::npos);
  EXPECT_NE(heatmap_error({1, NAN}, {1, 2}, {}).find("x[2] is not a finite number"), std::string::npos);
  EXPECT_NE(heatmap_error({1, 2}, {1, 2}, {{NAN, 1, "m"}}).find("marker 1 ('m')"), std::string::npos);
  EXPECT_NE(heatmap_error({1, 2}, {1, 2}, {{1, 9, "far"}}).find("is not a finite point within the cells"), std::string::npos);
}

}  // namespace
}  // namespace tg::report
