#include <gtest/gtest.h>

#include "report/record.h"

namespace tg::report {
namespace {

TEST(Trace, RowsPerTimeWithHeaderAndEmptyCells) {
  Trace t;
  t.log(0.0, "a", 1.0);
  t.log(0.0, "b", 2.0);
  t.log(0.001, "a", 3.0);
  t.log(0.002, "c", 0.5);
  t.finish();
  EXPECT_EQ(t.rows(), 3u);
  EXPECT_EQ(t.csv(), "time,a,b,c\n0,1,2,\n0.001,3,,\n0.002,,,0.5\n");
}

TEST(Trace, EmptyTraceHasOnlyTheTimeColumn) {
  Trace t;
  EXPECT_TRUE(t.empty());
  EXPECT_EQ(t.csv(), "time\n");
}

TEST(Metrics, LaterValueReplacesEarlierOne) {
  Metrics m;
  m.set("x", 1.0);
  m.set("y", std::string("s"));
  m.set("x", 2.0);
  ASSERT_EQ(m.items().size(), 2u);
  EXPECT_EQ(std::get<double>(m.items()[0].second), 2.0);
}

}  // namespace
}  // namespace tg::report
