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

}  // namespace
}  // namespace tg::report
