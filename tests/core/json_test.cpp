#include <gtest/gtest.h>

#include <cmath>

#include "core/json.h"

namespace tg {
namespace {

TEST(Json, WritesNestedValuesAndEscapes) {
  JsonWriter w;
  w.begin_object();
  w.key("a").value(1.5);
  w.key("s").value("quote \" and \\ and \n");
  w.key("list").begin_array().value(1ll).value(true).null().end_array();
  w.key("empty").begin_object().end_object();
  w.end_object();
  EXPECT_EQ(w.str(),
            "{\n  \"a\": 1.5,\n  \"s\": \"quote \\\" and \\\\ and \\n\",\n  \"list\": [\n    1,\n    true,\n    null\n  ],\n"
            "  \"empty\": {}\n}\n");
}

TEST(Json, NonFiniteNumbersBecomeNull) {
  JsonWriter w;
  w.begin_array().value(std::nan("")).value(INFINITY).value(0.1).end_array();
  EXPECT_EQ(w.str(), "[\n  null,\n  null,\n  0.1\n]");
}

TEST(Json, ControlCharactersAreEscaped) { EXPECT_EQ(json_escape(std::string("\x01", 1)), "\"\\u0001\""); }

TEST(Json, WholeNumbersAreWrittenWithoutAFraction) {
  JsonWriter w;
  w.begin_array().value(1000.0).value(-3.0).value(100000.0).value(1e15).value(2.5e-7).value(-0.0).end_array();
  EXPECT_EQ(w.str(), "[\n  1000,\n  -3,\n  100000,\n  1e+15,\n  2.5e-07,\n  -0.0\n]");
}

TEST(Json, WrittenTextReadsBack) {
  JsonWriter w;
  w.begin_object().key("z").value(0.1).key("a").begin_array().begin_object().key("k").value("v\u00e9").end_object().end_array();
  w.key("e").begin_array().end_array().end_object();
  const JsonValue v = parse_json(w.str(), "w");
  ASSERT_EQ(v.members().size(), 3u);
  EXPECT_EQ(v.members()[0].first, "z");  // file order, not sorted
  EXPECT_EQ(v.members()[0].second.number(), 0.1);
  EXPECT_EQ(v.find("a")->array()[0].find("k")->string(), "v\u00e9");
  EXPECT_TRUE(v.find("e")->is_array());
}

TEST(Json, ReaderDecodesEscapesAndSurrogatePairs) {
  const JsonValue v = parse_json(R"(["\u00e9\ud83d\ude00", "a\/b\tc", 18446744073709551615, -0.5])", "t");
  EXPECT_EQ(v.array()[0].string(), "\u00e9\U0001F600");
  EXPECT_EQ(v.array()[1].string(), "a/b\tc");
  EXPECT_EQ(v.array()[2].number(), 18446744073709551615.0);
  EXPECT_EQ(v.array()[3].number(), -0.5);
}

}  // namespace
}  // namespace tg
