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

}  // namespace
}  // namespace tg
