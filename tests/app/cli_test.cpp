#include <gtest/gtest.h>

#include "cli.h"

namespace tg::app {
namespace {

std::string usage_error(const std::vector<std::string>& args) {
  try {
    parse_command_line(args);
  } catch (const UsageError& e) {
    return e.message;
  }
  return "";
}

TEST(Cli, RunWithAllOptions) {
  const Command c = parse_command_line({"run", "s.lua", "--set", "a=1", "--set=b=x", "--seed", "42", "--out", "o"});
  EXPECT_EQ(c.kind, Command::Kind::Run);
  EXPECT_EQ(c.scene, "s.lua");
  EXPECT_EQ(c.sets, (std::vector<std::string>{"a=1", "b=x"}));
  EXPECT_EQ(c.seed, 42u);
  EXPECT_EQ(c.out_dir, "o");
}

TEST(Cli, RunWithoutSceneUsesTheDefault) {
  const Command c = parse_command_line({"run"});
  EXPECT_EQ(c.kind, Command::Kind::Run);
  EXPECT_EQ(c.scene, "");
}

TEST(Cli, HelpAndVersion) {
  EXPECT_EQ(parse_command_line({}).kind, Command::Kind::Help);
  EXPECT_EQ(parse_command_line({"--help"}).kind, Command::Kind::Help);
  EXPECT_EQ(parse_command_line({"run", "-h"}).kind, Command::Kind::Help);
  EXPECT_EQ(parse_command_line({"--version"}).kind, Command::Kind::Version);
}

TEST(Cli, Errors) {
  EXPECT_EQ(usage_error({"--frobnicate"}), "unknown option '--frobnicate' (see twinguard --help)");
  EXPECT_EQ(usage_error({"fly"}), "unknown command 'fly' (see twinguard --help)");
  EXPECT_EQ(usage_error({"run", "--bogus"}), "unknown option '--bogus' (see twinguard --help)");
  EXPECT_EQ(usage_error({"run", "--seed"}), "--seed needs a value");
  EXPECT_EQ(usage_error({"run", "--seed", "-3"}), "--seed expects a non-negative integer, got '-3'");
  EXPECT_EQ(usage_error({"run", "--set", "novalue"}), "--set novalue: expected NAME=VALUE");
  EXPECT_EQ(usage_error({"run", "a.lua", "b.lua"}), "unexpected argument 'b.lua' (one scene per run)");
}

}  // namespace
}  // namespace tg::app
