#include <gtest/gtest.h>

#include "report/record.h"

#include "report/csv.h"
#include "report/markdown.h"
#include "core/error.h"
#include "test_support.h"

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

// Column names with a comma, a quote or a line break are quoted (RFC 4180): the header still has
// one field per column, and a strict reader gets the names back.
TEST(Trace, ColumnNamesAreQuotedAsRfc4180Says) {
  Trace t;
  const std::vector<std::string> names = {"a,b", "q\"x", "two\nlines", "plain", "cr\r"};
  for (std::size_t i = 0; i < names.size(); ++i) t.log(0.0, names[i], static_cast<double>(i));
  t.finish();
  EXPECT_EQ(t.csv().find("time,\"a,b\",\"q\"\"x\",\"two\nlines\",plain,\"cr\r\"\n"), 0u) << t.csv();
  const auto records = parse_csv(t.csv(), "trace.csv");
  ASSERT_EQ(records.size(), 2u);
  ASSERT_EQ(records[0].size(), names.size() + 1);
  for (std::size_t i = 0; i < names.size(); ++i) EXPECT_EQ(records[0][i + 1], names[i]);
  EXPECT_EQ(records[1].size(), names.size() + 1);
}

TEST(Csv, FieldsRoundTripAndMalformedTextIsAnError) {
  for (const std::string f : {"", "x", "1.5", ",", "\"", "\"\"", "a\r\nb", " spaced ", "\xff\x01"}) {
    const auto r = parse_csv(csv_field(f) + "," + csv_field(f) + "\n", "t.csv");
    ASSERT_EQ(r.size(), 1u) << f;
    ASSERT_EQ(r[0].size(), 2u) << f;
    EXPECT_EQ(r[0][0], f);
  }
  // CRLF and LF records, a blank line, no final line break.
  const auto r = parse_csv("a,b\r\n1,2\n\n3,\"4\"", "t.csv");
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[2][1], "4");
  EXPECT_EQ(test::error_of([] { parse_csv("a,b\n1,x\"y\n", "t.csv"); }),
            "t.csv:2: a double quote inside a field that does not begin with one (RFC 4180: quote the field, double the quote)");
  EXPECT_EQ(test::error_of([] { parse_csv("a\n\"x\"y\n", "t.csv"); }), "t.csv:2: text after the closing quote of a field");
  EXPECT_EQ(test::error_of([] { parse_csv("a\n\"open,\n\n", "t.csv"); }), "t.csv:2: a quoted field is never closed");
}

TEST(Metrics, LaterValueReplacesEarlierOne) {
  Metrics m;
  m.set("x", 1.0);
  m.set("y", std::string("s"));
  m.set("x", 2.0);
  ASSERT_EQ(m.items().size(), 2u);
  EXPECT_EQ(std::get<double>(m.items()[0].second), 2.0);
}

// A table cell with '|' or a line break stays one cell; a heading stays one line.
TEST(Markdown, CellsAndHeadingsStayWhole) {
  Markdown m;
  m.heading(2, "two\nlines");
  m.table({"a|b", "c"}, {{"x | y", "1\n2"}});
  EXPECT_EQ(m.text(), "## two lines\n\n| a\\|b | c |\n|---|---|\n| x \\| y | 1<br>2 |\n");
  EXPECT_THROW(m.table({"a"}, {{"1", "2"}}), Error);
}

}  // namespace
}  // namespace tg::report
