#include <gtest/gtest.h>

#include "core/error.h"
#include "script/params.h"
#include "test_support.h"

namespace tg::script {
namespace {

ParamDecl number(const std::string& name, double def, double lo, double hi) {
  ParamDecl d;
  d.name = name;
  d.type = ParamType::Number;
  d.default_value = def;
  d.min = lo;
  d.max = hi;
  d.where = "scene.lua:3";
  return d;
}

ParamDecl integer(const std::string& name, long long def) {
  ParamDecl d;
  d.name = name;
  d.type = ParamType::Integer;
  d.default_value = def;
  d.where = "s.lua:1";
  return d;
}

using test::error_of;

TEST(Params, DefaultAndOverride) {
  ParamSet p;
  p.add_override("speed=1.25");
  EXPECT_EQ(std::get<double>(p.declare(number("speed", 0.5, 0.0, 2.0))), 1.25);
  EXPECT_EQ(std::get<double>(p.declare(number("other", 0.5, 0.0, 2.0))), 0.5);
  EXPECT_TRUE(p.find("speed")->overridden);
  EXPECT_FALSE(p.find("other")->overridden);
  EXPECT_NO_THROW(p.check_all_overrides_used());
}

TEST(Params, OutOfRangeOverrideNamesTheDeclaration) {
  ParamSet p;
  p.add_override("speed=5");
  EXPECT_EQ(error_of([&] { p.declare(number("speed", 0.5, 0.0, 2.0)); }),
            "--set speed=5: parameter 'speed' (declared at scene.lua:3): value 5 is out of range [0, 2]");
}

TEST(Params, WrongTypes) {
  ParamSet p;
  p.add_override("speed=fast");
  p.add_override("n=2.5");
  p.add_override("flag=maybe");
  EXPECT_EQ(error_of([&] { p.declare(number("speed", 0.5, 0.0, 2.0)); }),
            "--set speed=fast: parameter 'speed' expects a number, got 'fast'");
  EXPECT_EQ(error_of([&] { p.declare(integer("n", 3)); }), "--set n=2.5: parameter 'n' expects an integer, got '2.5'");
  ParamDecl f;
  f.name = "flag";
  f.type = ParamType::Boolean;
  f.default_value = false;
  f.where = "s.lua:2";
  EXPECT_EQ(error_of([&] { p.declare(f); }), "--set flag=maybe: parameter 'flag' expects true or false, got 'maybe'");
}

// Numbers beyond a double and integers written as whole numbers in other forms: a message that
// says what is wrong (1e400 'expected a number'; 1e6 for an integer 'expected an integer').
TEST(Params, NumbersAtTheirLimits) {
  ParamSet p;
  p.add_override("speed=1e400");
  p.add_override("n=1e6");
  p.add_override("m=1e300");
  EXPECT_EQ(error_of([&] { p.declare(number("speed", 0.5, 0.0, 2.0)); }),
            "--set speed=1e400: parameter 'speed': 1e400 is beyond what a double holds (magnitudes from about 2.2e-308 to "
            "1.8e308, or 0)");
  EXPECT_EQ(std::get<long long>(p.declare(integer("n", 3))), 1000000);
  EXPECT_EQ(error_of([&] { p.declare(integer("m", 3)); }),
            "--set m=1e300: parameter 'm': 1e300 is beyond the integers it can take (+-2^53)");
}

// A name is what --set NAME=VALUE names: an identifier.
TEST(Params, NamesAreIdentifiers) {
  for (const char* bad : {"", "a=b", "1x", "two words", "kp-a"}) {
    ParamSet p;
    EXPECT_NE(error_of([&] { p.declare(number(bad, 0.5, 0.0, 1.0)); }).find("must be 1 to 64 letters, digits or underscores"),
              std::string::npos)
        << "'" << bad << "'";
  }
  ParamSet p;
  EXPECT_NO_THROW(p.declare(number("kp_a2", 0.5, 0.0, 1.0)));
  EXPECT_NO_THROW(p.declare(number("_x", 0.5, 0.0, 1.0)));
}

TEST(Params, ChoicesAreChecked) {
  ParamSet p;
  p.add_override("mode=fast");
  ParamDecl d;
  d.name = "mode";
  d.type = ParamType::String;
  d.default_value = std::string("dynamic");
  d.choices = {"dynamic", "kinematic"};
  d.where = "s.lua:4";
  EXPECT_EQ(error_of([&] { p.declare(d); }),
            "--set mode=fast: parameter 'mode' (declared at s.lua:4): 'fast' is not one of: dynamic, kinematic");
}

TEST(Params, UnknownOverrideListsDeclaredNames) {
  ParamSet p;
  p.add_override("sped=1");
  p.declare(number("speed", 0.5, 0.0, 2.0));
  EXPECT_EQ(error_of([&] { p.check_all_overrides_used(); }),
            "--set sped=1: the scene declares no parameter 'sped'; it declares: speed");
}

TEST(Params, BadDeclarations) {
  ParamSet p;
  EXPECT_NE(error_of([&] { p.declare(number("x", 5.0, 0.0, 2.0)); }).find("out of range"), std::string::npos);
  p.declare(number("y", 1.0, 0.0, 2.0));
  EXPECT_NE(error_of([&] { p.declare(number("y", 1.0, 0.0, 2.0)); }).find("already declared"), std::string::npos);
  EXPECT_NE(error_of([&] { p.declare(number("z", 1.0, 3.0, 2.0)); }).find("min is greater than max"), std::string::npos);
  EXPECT_NE(error_of([&] { p.add_override("novalue"); }).find("expected name=value"), std::string::npos);
  p.add_override("a=1");
  EXPECT_NE(error_of([&] { p.add_override("a=2"); }).find("given twice"), std::string::npos);
}

}  // namespace
}  // namespace tg::script
