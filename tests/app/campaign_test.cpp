// twinguard campaign as a user runs it: its files, its bad options, resuming, and the command
// that repeats a run.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/json.h"
#include "test_support.h"

namespace tg::app {
namespace {

using Result = test::CliResult;

// Campaign runs render (Mesa's llvmpipe, whose driver keeps allocations LeakSanitizer reports
// at exit): leak checks off in the sanitizer build, as for every rendering command test.
Result twinguard(const std::string& args) { return test::run_twinguard(args, "ASAN_OPTIONS=detect_leaks=0"); }

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::vector<std::string> cells_of(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) out.push_back(std::exchange(cell, {}));
    else cell += c;
  }
  out.push_back(cell);
  return out;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

std::string scene() { return test::root_path("scenes/coexistence.lua"); }
// Short kinematic runs: what the test needs is the files, not the figures.
const std::string kQuick = " --set mode=kinematic --set duration=7";

TEST(Campaign, BadOptionsExitTwoWithAMessage) {
  test::TempDir d;
  const std::string s = scene();
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"campaign --runs 3 --out " + d.path("a"), "campaign needs a scene"},
      {"campaign " + s + " --out " + d.path("a"), "campaign needs --runs N"},
      {"campaign " + s + " --runs 3", "campaign needs --out DIR"},
      {"campaign " + s + " --runs 0 --out " + d.path("a"), "--runs"},
      {"campaign " + s + " --runs many --out " + d.path("a"), "--runs"},
      {"campaign " + s + " --runs 3 --threads 0 --out " + d.path("a"), "--threads"},
      {"campaign " + s + " --runs 3 --seed -4 --out " + d.path("a"), "--seed"},
      {"campaign " + s + " --runs 3 --resume --out " + d.path("none"), "holds no campaign to continue"},
      {"campaign " + s + " --runs 3 --set nonsense --out " + d.path("a"), "expected NAME=VALUE"},
      {"campaign " + s + " --runs 3 --bogus --out " + d.path("a"), "unknown option '--bogus'"},
      // What the campaign sets itself, and what its runs do not read (the scripted intrusion's):
      // campaign.csv would record one intrusion while the run did another, or nothing changed.
      {"campaign " + s + " --runs 1 --set intrusion=scripted --out " + d.path("b"),
       "campaign: --set intrusion=scripted: the campaign sets intrusion itself (intrusion=random); leave it out"},
      {"campaign " + s + " --runs 1 --set blind=true --out " + d.path("c"), "the campaign sets blind itself"},
      {"campaign " + s + " --runs 1 --set human_speed=0.3 --out " + d.path("e"),
       "campaign: --set human_speed=0.3: a campaign run does not read human_speed"},
  };
  for (const Case& c : cases) {
    const Result r = twinguard(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << "\n" << r.out;
  }
  // A folder that already holds a campaign is not overwritten without --resume.
  std::filesystem::create_directories(d.path("held"));
  d.file("held/campaign_state.json", "{}");
  const Result r = twinguard("campaign " + s + " --runs 3 --out " + d.path("held"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("already holds a campaign"), std::string::npos) << r.out;
}

TEST(Campaign, AShortCampaignWritesItsFilesResumesAndItsRunsRepeat) {
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  test::TempDir d;
  // Three runs, then resumed to six.
  Result r = twinguard("campaign " + scene() + " --runs 3 --seed 11 --threads 2 --out " + d.path("c") + kQuick);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("campaign [###"), std::string::npos) << r.out;
  const std::vector<std::string> first = lines_of(read(d.path("c/campaign.csv")));
  ASSERT_EQ(first.size(), 4u);
  r = twinguard("campaign " + scene() + " --runs 6 --seed 11 --threads 2 --resume --out " + d.path("c") + kQuick);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resuming after 3 finished runs"), std::string::npos) << r.out;
  const std::vector<std::string> rows = lines_of(read(d.path("c/campaign.csv")));
  ASSERT_EQ(rows.size(), 7u);
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(rows[i], first[i]) << "row " << i;
  // Resuming a campaign with another seed is refused.
  r = twinguard("campaign " + scene() + " --runs 6 --seed 12 --resume --out " + d.path("c") + kQuick);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("not " + scene() + " with --seed 12"), std::string::npos) << r.out;
  // ... with other --set values (the runs to come would differ from those kept), or with fewer
  // runs than it holds.
  r = twinguard("campaign " + scene() + " --runs 6 --seed 11 --resume --out " + d.path("c") + kQuick + " --set ssm=false");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("ran with --set values 'mode=kinematic duration=7', not 'mode=kinematic duration=7 ssm=false'"),
            std::string::npos)
      << r.out;
  r = twinguard("campaign " + scene() + " --runs 4 --seed 11 --resume --out " + d.path("c") + kQuick);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("has seed 15, outside this campaign's 11..14 (--seed 11 --runs 4)"), std::string::npos) << r.out;
  {
    // A state file whose drawn intrusion was edited is refused (its runs no longer are their seeds').
    test::TempDir e;
    std::filesystem::create_directories(e.path("c"));
    std::string state = read(d.path("c/campaign_state.json"));
    const std::size_t at = state.find("\"speed\": ");
    ASSERT_NE(at, std::string::npos) << state;
    const std::size_t end = state.find_first_of(",\n", at);
    state.replace(at, end - at, "\"speed\": 1.999");
    e.file("c/campaign_state.json", state);
    r = twinguard("campaign " + scene() + " --runs 6 --seed 11 --resume --out " + e.path("c") + kQuick);
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("holds speed = 1.999, but the seed draws"), std::string::npos) << r.out;
  }

  // campaign.csv: one row per run, seeds 11..16, every figure a number, no failures.
  const std::vector<std::string> header = cells_of(rows[0]);
  for (const char* name : {"seed", "speed", "approach", "fault", "min_true_distance_m", "contacts_while_moving",
                           "contact_speed_max_mps", "time_scaled_s", "time_stopped_s", "blind_min_true_distance_m",
                           "blind_contacts", "failure"})
    column(header, name);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const std::vector<std::string> c = cells_of(rows[i]);
    ASSERT_EQ(c.size(), header.size()) << rows[i];
    EXPECT_EQ(std::stoi(c[column(header, "seed")]), static_cast<int>(10 + i));
    EXPECT_EQ(c[column(header, "failure")], "") << rows[i];
    const double speed = std::stod(c[column(header, "speed")]);
    EXPECT_GE(speed, 0.5);
    EXPECT_LE(speed, 2.0);
    EXPECT_NO_THROW((void)std::stod(c[column(header, "min_true_distance_m")])) << rows[i];
    EXPECT_NO_THROW((void)std::stod(c[column(header, "blind_min_true_distance_m")])) << rows[i];
  }
  // summary.json parses and agrees with the rows.
  const JsonValue summary = read_json_file(d.path("c/summary.json"));
  ASSERT_TRUE(summary.find("runs"));
  EXPECT_EQ(summary.find("runs")->number(), 6.0);
  EXPECT_EQ(summary.find("failed_runs")->number(), 0.0);
  ASSERT_TRUE(summary.find("worst") && summary.find("worst")->is_array());
  ASSERT_FALSE(summary.find("worst")->array().empty());
  for (const char* f : {"report.md", "plots/min_distance_hist.png", "plots/contacts_by_speed.png"})
    EXPECT_TRUE(std::filesystem::exists(d.path(std::string("c/") + f))) << f;
  const std::string report = read(d.path("c/report.md"));
  EXPECT_NE(report.find("## The ten worst runs"), std::string::npos);
  EXPECT_NE(report.find("## Not modelled"), std::string::npos);

  // The worst run's command repeats it: same nearest true distance.
  const JsonValue& worst = summary.find("worst")->array()[0];
  std::string command = worst.find("command")->string();
  const int seed = static_cast<int>(worst.find("seed")->number());
  ASSERT_EQ(command.rfind("twinguard run ", 0), 0u) << command;
  EXPECT_NE(command.find("--seed " + std::to_string(seed)), std::string::npos) << command;
  command = command.substr(std::string("twinguard ").size());
  command.replace(command.find("--out "), std::string::npos, "--out " + d.path("again"));
  r = twinguard(command + " --set compare=false --set video=false --set screens=0");
  ASSERT_EQ(r.code, 0) << command << "\n" << r.out;
  const JsonValue again = read_json_file(d.path("again/metrics.json"));
  const JsonValue* metrics = again.find("metrics") ? again.find("metrics") : &again;
  ASSERT_TRUE(metrics->find("min_true_distance_m")) << read(d.path("again/metrics.json"));
  EXPECT_NEAR(metrics->find("min_true_distance_m")->number(), worst.find("min_true_distance_m")->number(), 1e-9);
}

// The report counts a run whose own episode finished even when only its blind twin failed
// (a contact while moving must never drop out of the count), the twins' rate over the twins
// that finished, and the runs whose worker's hand fell short of the drawn target.
TEST(Campaign, AFailedBlindTwinKeepsItsRunInTheCounts) {
  test::TempDir d;
  const std::string scene_file = d.file("write.lua", R"(
INTRUSIONS = { { name = "speed", uniform = { 0.5, 2.0 }, unit = "m/s", doc = "walking speed" } }
CAMPAIGN = {}
local campaign = require("campaign")
local function run(seed, f, blind, failure, blind_failure)
  return { seed = seed, draw = campaign.draw(INTRUSIONS, seed), figures = f, blind = blind, failure = failure,
           blind_failure = blind_failure, wall_s = 1.0 }
end
local runs = {
  run(1, { contacts = 1, contacts_while_moving = 1, min_true_distance_m = -0.01, reach_shortfall_m = 0.08 },
      { contacts = 1, min_true_distance_m = -0.05 }),
  run(2, { contacts = 1, contacts_while_moving = 1, min_true_distance_m = -0.02, reach_shortfall_m = 0.0 }, {}, nil,
      "the blind twin ran out of time"),
  run(3, { contacts = 0, contacts_while_moving = 0, min_true_distance_m = 0.2, reach_shortfall_m = 0.01 },
      { contacts = 0, min_true_distance_m = 0.1 }),
  run(4, {}, {}, "the run failed"),
}
campaign.write(runs, { wall_s = 10, new_runs = 4, planned = 4, interrupted = false },
               { out = tg.out_dir(), scene = "scene.lua", seed = 1, runs = 4, threads = 1, shots = false })
)");
  const Result r = twinguard("run " + scene_file + " --out " + d.path("c"));
  ASSERT_EQ(r.code, 0) << r.out;
  const JsonValue summary = read_json_file(d.path("c/summary.json"));
  const auto num = [&](const char* name) {
    const JsonValue* v = summary.find(name);
    if (!v) ADD_FAILURE() << "summary.json has no " << name;
    return v ? v->number() : -1.0;
  };
  EXPECT_EQ(num("failed_runs"), 1.0);
  EXPECT_EQ(num("failed_blind_twins"), 1.0);
  EXPECT_EQ(num("contacts_while_moving_runs"), 2.0) << "the run whose twin failed was dropped";
  EXPECT_EQ(num("blind_contact_runs"), 1.0);
  EXPECT_DOUBLE_EQ(num("blind_contact_rate"), 0.5);
  EXPECT_EQ(num("reach_short_runs"), 1.0);
  const std::string report = read(d.path("c/report.md"));
  EXPECT_NE(report.find("of 3 finished runs"), std::string::npos) << report;
  EXPECT_NE(report.find("of 2 whose twin finished"), std::string::npos) << report;
  EXPECT_NE(report.find("finished runs whose blind twin failed: 1"), std::string::npos) << report;
}

// Blind twins that rarely touch the worker are a generator too tame, unless the runs ended
// before their reach was due (a short --set duration): the report says which.
TEST(Campaign, RunsThatEndBeforeTheReachAreNotCalledTame) {
  test::TempDir d;
  const auto scene_of = [&](const std::string& name, double ended) {
    return d.file(name, R"(
INTRUSIONS = { { name = "speed", uniform = { 0.5, 2.0 }, unit = "m/s", doc = "walking speed" } }
CAMPAIGN = {}
local campaign = require("campaign")
local runs = {}
for seed = 1, 4 do
  runs[seed] = { seed = seed, draw = campaign.draw(INTRUSIONS, seed), wall_s = 1.0,
                 figures = { contacts = 0, min_true_distance_m = 2.5, reach_at_s = 5.0, sim_time_s = )" +
                               std::to_string(ended) + R"( },
                 blind = { contacts = 0, min_true_distance_m = 2.4 } }
end
campaign.write(runs, { wall_s = 10, new_runs = 4, planned = 4, interrupted = false },
               { out = tg.out_dir(), scene = "scene.lua", seed = 1, runs = 4, threads = 1, shots = false })
)");
  };
  Result r = twinguard("run " + scene_of("short.lua", 2.0) + " --out " + d.path("short"));
  ASSERT_EQ(r.code, 0) << r.out;
  std::string report = read(d.path("short/report.md"));
  EXPECT_NE(report.find("but 4 of the 4 runs ended before their reach was due: the runs are too short to show much"),
            std::string::npos)
      << report;
  EXPECT_EQ(report.find("widen the INTRUSIONS"), std::string::npos) << report;
  EXPECT_NE(read(d.path("short/summary.json")).find("\"generator_too_tame\": false"), std::string::npos);
  r = twinguard("run " + scene_of("tame.lua", 12.0) + " --out " + d.path("tame"));
  ASSERT_EQ(r.code, 0) << r.out;
  report = read(d.path("tame/report.md"));
  EXPECT_NE(report.find("the intrusions are too tame to show much; widen the INTRUSIONS distributions"), std::string::npos)
      << report;
  EXPECT_NE(read(d.path("tame/summary.json")).find("\"generator_too_tame\": true"), std::string::npos);
}

}  // namespace
}  // namespace tg::app
