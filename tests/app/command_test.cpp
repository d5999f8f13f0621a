// The twinguard binary as a user runs it: exit codes and the text on the terminal.
#include <gtest/gtest.h>

#include <poll.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>
#include <tuple>

#include "core/json.h"
#include "geometry/distance.h"
#include "perception/recorded_support.h"
#include "recorded/recorded.h"
#include "report/csv.h"
#include "report/png.h"
#include "test_support.h"

namespace tg::app {
namespace {

using Result = test::CliResult;

Result twinguard(const std::string& args, const std::string& env = "") { return test::run_twinguard(args, env); }

std::string tour() { return test::root_path("scenes/dual_arm_tour.lua"); }

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Command, HelpAndVersion) {
  const Result h = twinguard("--help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("twinguard run [SCENE.lua]"), std::string::npos);
  // One command's help, generated from its option table.
  const Result rh = twinguard("run --help");
  EXPECT_EQ(rh.code, 0);
  EXPECT_NE(rh.out.find("Usage:\n  twinguard run [SCENE.lua]"), std::string::npos) << rh.out;
  EXPECT_NE(rh.out.find("--video FILE.mp4"), std::string::npos) << rh.out;
  EXPECT_EQ(rh.out.find("twinguard plot"), std::string::npos) << rh.out;
  const Result ph = twinguard("perceive -h");
  EXPECT_EQ(ph.code, 0);
  EXPECT_NE(ph.out.find("--depth-scale S"), std::string::npos) << ph.out;
  // --version opens an EGL display to name the renderer: Mesa's eglInitialize leaves an
  // allocation that LeakSanitizer reports (from a driver module already unloaded, so nothing to
  // suppress by), as in the other commands that render.
  const Result v = twinguard("--version", "ASAN_OPTIONS=detect_leaks=0");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.out.find("Bullet 3.24 (double precision)"), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("Lua 5.4"), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("hot loops (rasterizer, depth noise, cloud): "), std::string::npos) << v.out;
  const Result b = twinguard("--version", "ASAN_OPTIONS=detect_leaks=0 TWINGUARD_ISA=baseline");
  EXPECT_EQ(b.code, 0);
  EXPECT_NE(b.out.find("SSE2 baseline build"), std::string::npos) << b.out;
}

TEST(Command, AnUnknownIsaIsRefused) {
  const Result r = twinguard("--version", "TWINGUARD_ISA=avx512");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out.rfind("twinguard: TWINGUARD_ISA=avx512: unknown; valid values are auto", 0), 0u) << r.out;
}

TEST(Command, UnknownOptionIsOneLineAndExitTwo) {
  const Result r = twinguard("run --frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: unknown option '--frobnicate' (see twinguard --help)\n");
  for (const char* command : {"optimize x.lua", "sweep x.lua", "repl", "plot t.csv", "perceive f.png"}) {
    const Result c = twinguard(std::string(command) + " --frobnicate=1");
    EXPECT_EQ(c.code, 2) << command;
    EXPECT_EQ(c.out, "twinguard: unknown option '--frobnicate=1' (see twinguard --help)\n") << command;
  }
}

TEST(Command, MissingSceneIsOneLineAndExitTwo) {
  const Result r = twinguard("run /nonexistent/scene.lua");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: scene file not found: /nonexistent/scene.lua\n");
}

TEST(Command, ScriptErrorPrintsFileLineAndTracebackAndExitsOne) {
  test::TempDir d;
  const std::string scene = d.file("bad.lua", "local t = nil\nprint(t.x)\n");
  const Result r = twinguard("run " + scene + " --out " + d.path("out"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(scene + ":2: attempt to index a nil value"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stack traceback"), std::string::npos) << r.out;
  EXPECT_NE(read(d.path("out/metrics.json")).find("\"status\": \"error\""), std::string::npos);
}

TEST(Command, MalformedUrdfNamesFileAndElement) {
  test::TempDir d;
  const std::string urdf = d.file("bad.urdf", R"(<?xml version="1.0"?>
<robot name="x">
  <link name="a"/>
  <link name="b"/>
  <joint name="spin" type="screw"><parent link="a"/><child link="b"/></joint>
</robot>
)");
  const std::string scene = d.file("s.lua", "tg.add_robot{ name = 'r', urdf = '" + urdf + "' }\n");
  const Result r = twinguard("run " + scene + " --out " + d.path("out"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(scene + ":1: " + urdf + ":5: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[spin]"), std::string::npos) << r.out;
}

// A --set value that does not fit its declaration is a bad command line: one line, exit 2,
// nothing written (it exited 1 with a traceback, as if the scene had failed).
TEST(Command, BadParameterValueIsABadCommandLine) {
  test::TempDir d;
  Result r = twinguard("run " + tour() + " --set speed=7 --set mode=kinematic --out " + d.path("out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out.find("--set speed=7: parameter 'speed'"), std::string("twinguard: ").size()) << r.out;
  EXPECT_NE(r.out.find("out of range [0.05, 1]"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("traceback"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(d.path("out/metrics.json")));
  r = twinguard("run " + tour() + " --set mode=fast --out " + d.path("out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("'fast' is not one of: dynamic, kinematic"), std::string::npos) << r.out;
  // The scene's own declaration errors are the scene's (exit 1).
  const std::string bad = d.file("bad.lua", "tg.param('x', { default = 5, min = 0, max = 2 })\n");
  r = twinguard("run " + bad + " --out " + d.path("b"));
  EXPECT_EQ(r.code, 1) << r.out;
}

TEST(Command, TourRunsAndWritesItsResults) {
  test::TempDir d;
  const Result r = twinguard("run " + tour() + " --set mode=kinematic --seed 3 --out " + d.path("res"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("dual_arm_tour: finished"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("results in " + d.path("res")), std::string::npos) << r.out;
  const std::string metrics = read(d.path("res/metrics.json"));
  EXPECT_NE(metrics.find("\"finished\": true"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\"seed\": 3"), std::string::npos);
  const std::string trace = read(d.path("res/trace.csv"));
  EXPECT_EQ(trace.rfind("time,left_tool_x,left_tool_y,left_tool_z,right_tool_x", 0), 0u) << trace.substr(0, 200);
  EXPECT_NE(read(d.path("res/params.json")).find("\"mode\""), std::string::npos);
}

TEST(Command, PlotDrawsCsvColumns) {
  test::TempDir d;
  const std::string csv = d.file("t.csv", "time,a,b\n0,1,2\n1,2,3\n2,0,1\n");
  Result r = twinguard("plot " + csv + " --x time --y a,b --out " + d.path("t.png"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("t.png")));
  // The lines are drawn, each against its own axis: c is 1000 times a, on the right axis, and a
  // still spans the plot's height on the left one.
  const std::string big = d.file("big.csv", "time,a,c\n0,0,3000\n1,1,1000\n2,2,0\n");
  r = twinguard("plot " + big + " --x time --y a --right c --ylabel-right c --out " + d.path("big.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  const report::RgbImage img = report::read_png_rgb(d.path("big.png"));
  auto rows_of = [&](int R, int G, int B) {
    int lo = img.height, hi = -1, n = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        const std::uint8_t* p = &img.rgb[3 * (static_cast<std::size_t>(y) * img.width + x)];
        if (std::abs(p[0] - R) < 8 && std::abs(p[1] - G) < 8 && std::abs(p[2] - B) < 8) {
          lo = std::min(lo, y);
          hi = std::max(hi, y);
          ++n;
        }
      }
    return std::array<int, 2>{n, hi - lo};
  };
  const auto a = rows_of(31, 119, 180), c = rows_of(255, 127, 14);  // the first two series colours
  EXPECT_GT(a[0], 300);
  EXPECT_GT(a[1], 300);  // a over the whole height, not flattened by c's scale
  EXPECT_GT(c[0], 300);
  EXPECT_GT(c[1], 300);
  r = twinguard("plot " + csv + " --x time --y c --out " + d.path("u.png"));
  EXPECT_EQ(r.code, 2);  // a column of the command line
  EXPECT_EQ(r.out, "twinguard: " + csv + ": no column 'c'; columns are: time, a, b\n");
  r = twinguard("plot " + csv + " --y a --out x.png");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: plot needs --x COLUMN\n");
  const std::string ragged = d.file("r.csv", "a,b\n1,2\n3\n");
  r = twinguard("plot " + ragged + " --x a --y b --out " + d.path("r.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, "twinguard: " + ragged + ":3: 1 cells, the header has 2\n");
  // A device or a folder is refused before it is read (/dev/zero filled memory without end).
  r = twinguard("plot /dev/zero --x a --y b --out " + d.path("z.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, "twinguard: /dev/zero: not a regular file (a device, pipe or socket), so it is not read as a CSV table\n");
  r = twinguard("plot " + d.path("") + " --x a --y b --out " + d.path("f.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("not a regular file (a folder)"), std::string::npos) << r.out;
}

double metric(const std::string& json, const std::string& name) {
  const std::size_t at = json.find("\"" + name + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + name.size() + 4, nullptr);
}

TEST(Command, CircleAvoidWithThePaperParameters) {
  test::TempDir d;
  const Result r = twinguard("run " + test::root_path("scenes/circle_avoid.lua") + " --set duration=24 --out " + d.path("res"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string m = read(d.path("res/metrics.json"));
  EXPECT_GT(metric(m, "min_distance_m"), 0.0) << m;            // the controller's distance stays positive
  EXPECT_GT(metric(m, "min_true_distance_m"), 0.0) << m;       // and the true one, every step: never touches
  EXPECT_NE(m.find("\"limits_ok\": true"), std::string::npos) << m;  // checked every step
  EXPECT_GE(metric(m, "recurrence"), 1.0);
  // Back on the circle after the obstacle left: the error is the P controller's lag again.
  EXPECT_LT(metric(m, "final_tracking_error_m"), 0.06) << m;
  EXPECT_TRUE(std::filesystem::exists(d.path("res/plots/trajectory.png")));
  const std::string trace = read(d.path("res/trace.csv"));
  EXPECT_EQ(trace.rfind("time,desired_x,desired_y,desired_z,actual_x,actual_y,actual_z,avoid_weight,distance", 0), 0u);
}

// The second avoidance method on the paper's circle: the field lets the flange come within
// 1.6 cm of the obstacle; the velocity dampers keep ds = 5 cm (distances at 30 Hz, so within a
// few mm), and enter d0 without the field's jump in acceleration.
TEST(Command, CircleAvoidWithVelocityDampers) {
  test::TempDir d;
  const std::string run = "run " + test::root_path("scenes/circle_avoid.lua") + " --set plots=false";
  Result r = twinguard(run + " --out " + d.path("field"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = twinguard(run + " --set avoidance=damper --set ds=0.05 --out " + d.path("damper"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string f = read(d.path("field/metrics.json")), m = read(d.path("damper/metrics.json"));
  EXPECT_LT(metric(f, "min_distance_m"), 0.04) << f;
  EXPECT_GE(metric(m, "min_distance_m"), 0.048) << m;
  EXPECT_LT(metric(m, "entry_acceleration_max_mps2"), 0.1 * metric(f, "entry_acceleration_max_mps2")) << m;
  EXPECT_NE(m.find("\"limits_ok\": true"), std::string::npos) << m;
  r = twinguard(run + " --set avoidance=qp --quiet");
  EXPECT_EQ(r.code, 2) << r.out;  // a bad command line
  EXPECT_NE(r.out.find("avoidance"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("field, damper"), std::string::npos) << r.out;
  r = twinguard(run + " --set avoidance=damper --set ds=0.5 --quiet");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("ds must be >= 0 and below d0"), std::string::npos) << r.out;
}

// Recurrence (paper 4.3): a steep potential field (kp_avoid 5 over d0 = 0.1 m) fed with distances
// 0.15 s old overshoots: the link leaves d0, the task switches off, the circle pulls it back in.
// A gentler gain under the same delay enters once and stays. Eq. 5 as printed, as in the paper.
TEST(Command, CircleAvoidRecurrenceWithASteepFieldAndLatency) {
  test::TempDir d;
  const std::string run = "run " + test::root_path("scenes/circle_avoid.lua") +
                          " --set eq5=printed --set d0=0.1 --set latency=0.15 --set duration=20 --set plots=false";
  Result r = twinguard(run + " --set kp_avoid=5 --out " + d.path("steep"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string steep = read(d.path("steep/metrics.json"));
  EXPECT_GE(metric(steep, "recurrence"), 3.0) << steep;  // measured 5
  EXPECT_GT(metric(steep, "min_distance_m"), 0.0) << steep;
  EXPECT_GT(metric(steep, "min_true_distance_m"), 0.0) << steep;
  r = twinguard(run + " --set kp_avoid=0.5 --out " + d.path("gentle"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string gentle = read(d.path("gentle/metrics.json"));
  EXPECT_EQ(metric(gentle, "recurrence"), 1.0) << gentle;
  EXPECT_GT(metric(gentle, "min_distance_m"), 0.0) << gentle;
  EXPECT_GT(metric(gentle, "min_true_distance_m"), 0.0) << gentle;
}

// Entering d0 with the paper's parameters: Eq. 7 with one delta from the smallest singular value
// switches the damping of every task on as the first avoidance row enters with a tiny weight,
// a step in the flange's velocity; damping each singular value on its own enters smoothly.
TEST(Command, CircleAvoidEntryTransientByDamping) {
  test::TempDir d;
  const std::string run = "run " + test::root_path("scenes/circle_avoid.lua") + " --set duration=12 --set plots=false";
  Result r = twinguard(run + " --out " + d.path("smallest"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string smallest = read(d.path("smallest/metrics.json"));
  r = twinguard(run + " --set damping=each --out " + d.path("each"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string each = read(d.path("each/metrics.json"));
  EXPECT_GT(metric(smallest, "entry_acceleration_max_mps2"), 5.0) << smallest;  // measured 13.9
  EXPECT_LT(metric(each, "entry_acceleration_max_mps2"), 0.5) << each;           // measured 0.04
  EXPECT_GT(metric(each, "min_distance_m"), 0.0) << each;
  EXPECT_GT(metric(each, "min_true_distance_m"), 0.0) << each;
  r = twinguard(run + " --set damping=most --out " + d.path("bad"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("damping"), std::string::npos) << r.out;
}

// The same with the obstacle seen only through the three noisy cameras and the perception chain.
TEST(Command, CircleAvoidWithAPerceivedObstacle) {
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  test::TempDir d;
  const Result r = twinguard("run " + test::root_path("scenes/circle_avoid.lua") +
                                 " --set perceive=true --set duration=12 --set plots=false --out " + d.path("res"),
                             "ASAN_OPTIONS=detect_leaks=0");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string m = read(d.path("res/metrics.json"));
  EXPECT_GT(metric(m, "avoidance_time_s"), 1.0) << m;  // the perceived obstacle drew the avoidance
  EXPECT_LT(metric(m, "min_distance_m"), 0.5) << m;
  EXPECT_NE(m.find("\"limits_ok\": true"), std::string::npos) << m;
}

TEST(Command, OptimizeWritesItsFilesAndResumes) {
  test::TempDir d;
  const std::string scene = test::root_path("scenes/step_pole.lua");
  Result r = twinguard("optimize " + scene + " --generations 2 --population 6 --threads 2 --seed 3 --set duration=1 --out " +
                       d.path("ga"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("gen   2/2  best"), std::string::npos) << r.out;
  for (const char* f : {"ga.csv", "best.json", "checkpoint.json", "table2.md", "table2.json", "plots/fitness.png",
                        "plots/weights.png", "plots/step_response.png"})
    EXPECT_TRUE(std::filesystem::exists(d.path(std::string("ga/") + f))) << f;
  const std::string csv = read(d.path("ga/ga.csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);  // header + generations 0, 1, 2
  {
    // best.json: the last generation run, and the first whose batch scored the best (the first
    // row of ga.csv with the final best_f: the best changes only for a higher f).
    const JsonValue best = read_json_file(d.path("ga/best.json"));
    EXPECT_EQ(best.find("generation")->number(), 2.0);
    ASSERT_NE(best.find("found_at_generation"), nullptr);
    const auto records = report::parse_csv(csv, "ga.csv");
    ASSERT_EQ(records.size(), 4u);
    const std::size_t col = static_cast<std::size_t>(
        std::find(records[0].begin(), records[0].end(), "best_f") - records[0].begin());
    ASSERT_LT(col, records[0].size());
    std::size_t first = 1;
    while (records[first][col] != records.back()[col]) ++first;
    EXPECT_EQ(best.find("found_at_generation")->number(), std::stod(records[first][0])) << csv;
  }
  // --generations counts the generations after the first batch: its help says so.
  EXPECT_NE(twinguard("optimize --help").out.find("Generations after the first batch"), std::string::npos);
  // Continue to 4 generations from the checkpoint: the first rows stay as they were.
  r = twinguard("optimize " + scene + " --generations 4 --population 6 --threads 2 --seed 3 --set duration=1 --resume --out " +
                d.path("ga"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resuming at generation 2 of 4"), std::string::npos) << r.out;
  const std::string csv2 = read(d.path("ga/ga.csv"));
  EXPECT_EQ(std::count(csv2.begin(), csv2.end(), '\n'), 6);
  EXPECT_EQ(csv2.substr(0, csv.size()), csv);
  // The same seed from scratch gives the same history as the resumed run.
  r = twinguard("optimize " + scene + " --generations 4 --population 6 --threads 1 --seed 3 --set duration=1 --out " +
                d.path("ga2"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read(d.path("ga2/ga.csv")), csv2);
}

// Two tunable parameters and an episode that takes 30 ms, so that Ctrl-C lands in one.
const char* const kToyScene = R"(
tg.param("a", { default = 0.5, min = 0, max = 1, tune = true })
tg.param("b", { default = 0.5, min = 0, max = 1, tune = true })
require("dual_arm").build{ mode = "kinematic" }
local model = tg.compile()
tg.episode(function(p)
  local sim = model:new_state()
  sim:step(100)
  sim:close()
  local t0 = tg.wall_time()
  while tg.wall_time() - t0 < 0.03 do end  -- an episode that takes time, so that Ctrl-C lands in one
  return { f = 1 - (p.a - 0.3) ^ 2 - (p.b - 0.6) ^ 2, subtasks = { a = 1 - math.abs(p.a - 0.3) } }
end)
)";

// Runs twinguard with `args` (output into `log`) and sends it SIGINT, as Ctrl-C does, `ms` ms
// after its start; false when the shell could not be started.
bool run_then_ctrl_c(const std::string& args, const std::string& log, int ms) {
  const std::string command = "bash -c '" + std::string(TWINGUARD_BINARY) + " " + args + " > " + log + " 2>&1 & p=$!; sleep " +
                              std::to_string(ms / 1000.0) + "; kill -INT $p 2>/dev/null; wait $p'";
  return std::system(command.c_str()) != -1;
}

// Exact resume: Ctrl-C at a random moment, then --resume (again until done), gives ga.csv and
// best.json byte for byte equal to the uninterrupted run's, five times over; the same for
// CMA-ES (cmaes.csv), whose checkpoint holds its mean, step size, paths and covariance.
void expect_exact_resume(const std::string& method, const std::string& csv_name) {
  test::TempDir d;
  const std::string scene = d.file("toy_ga.lua", kToyScene);
  const std::string args = "optimize " + scene + " --method " + method + " --generations 6 --population 8 --threads 2 --seed 5 --out ";
  Result r = twinguard(args + d.path("ref"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string csv = read(d.path("ref/" + csv_name)), best = read(d.path("ref/best.json"));
  ASSERT_EQ(std::count(csv.begin(), csv.end(), '\n'), 8) << csv;
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> when(50, 800);  // ms after the start (the run takes about 0.8 s)
  for (int trial = 0; trial < 5; ++trial) {
    const std::string out = d.path("t" + std::to_string(trial));
    const int ms = when(rng);
    ASSERT_TRUE(run_then_ctrl_c(args + out, out + ".log", ms));
    for (int k = 0; k < 10; ++k) {
      if (read(out + "/" + csv_name).find("\n6,") != std::string::npos && read(out + ".log").find("interrupted") == std::string::npos &&
          std::filesystem::exists(out + "/table2.json"))
        break;
      const bool has_checkpoint = std::filesystem::exists(out + "/checkpoint.json");
      r = twinguard(args + out + (has_checkpoint ? " --resume" : ""));
      ASSERT_EQ(r.code, 0) << "trial " << trial << " (interrupted at " << ms << " ms):\n" << r.out;
      std::ofstream(out + ".log") << r.out;
    }
    EXPECT_EQ(read(out + "/" + csv_name), csv) << "trial " << trial << ", interrupted at " << ms << " ms";
    EXPECT_EQ(read(out + "/best.json"), best) << "trial " << trial << ", interrupted at " << ms << " ms";
  }
}

TEST(Command, OptimizeResumesExactlyAfterCtrlC) { expect_exact_resume("ga", "ga.csv"); }

TEST(Command, OptimizeWithCmaEsResumesExactlyAfterCtrlC) {
  expect_exact_resume("cmaes", "cmaes.csv");
  // A checkpoint of one method does not resume the other.
  test::TempDir d;
  const std::string scene = d.file("toy.lua", kToyScene);
  Result r = twinguard("optimize " + scene + " --method cmaes --generations 1 --population 4 --seed 5 --out " + d.path("o"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = twinguard("optimize " + scene + " --generations 2 --population 4 --seed 5 --resume --out " + d.path("o"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("the checkpoint in " + d.path("o") + " is of --method cmaes --population 4 --seed 5 over a, b"),
            std::string::npos)
      << r.out;
}

// A sweep cut short by Ctrl-C at a random moment and continued with --resume writes the same
// sweep.csv as an uninterrupted one (5 times); --resume refuses other options.
TEST(Command, SweepResumesExactlyAfterCtrlC) {
  test::TempDir d;
  const std::string scene = d.file("toy_sweep.lua", kToyScene);
  const std::string args = "sweep " + scene + " --grid a=0:1:5 --grid b=0:1:4 --threads 2 --seed 3 --out ";
  Result r = twinguard(args + d.path("ref"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string csv = read(d.path("ref/sweep.csv"));
  ASSERT_EQ(std::count(csv.begin(), csv.end(), '\n'), 21) << csv;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> when(30, 400);  // ms after the start (the sweep takes about 0.4 s)
  for (int trial = 0; trial < 5; ++trial) {
    const std::string out = d.path("t" + std::to_string(trial));
    const int ms = when(rng);
    ASSERT_TRUE(run_then_ctrl_c(args + out, out + ".log", ms));
    if (std::filesystem::exists(out + "/sweep_state.json")) {
      r = twinguard(args + out + " --resume");
      ASSERT_EQ(r.code, 0) << "trial " << trial << " (interrupted at " << ms << " ms):\n" << r.out;
    } else {
      r = twinguard(args + out);  // interrupted before its first chunk: nothing to resume
      ASSERT_EQ(r.code, 0) << r.out;
    }
    EXPECT_EQ(read(out + "/sweep.csv"), csv) << "trial " << trial << ", interrupted at " << ms << " ms";
  }
  r = twinguard("sweep " + scene + " --grid a=0:1:3 --threads 2 --seed 3 --resume --out " + d.path("ref"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("has another scene or other --grid, --log, --random, --seed or --set options"), std::string::npos) << r.out;
  // Other --set values are named, both lists.
  const std::string one = "sweep " + scene + " --grid a=0:1:3 --threads 2 --quiet --out " + d.path("sets");
  r = twinguard(one + " --set b=0.1");
  ASSERT_EQ(r.code, 0) << r.out;
  r = twinguard(one + " --resume --set b=0.2");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: sweep: --resume: the sweep in " + d.path("sets") + "/sweep_state.json ran with --set b=0.1, "
                   "not --set b=0.2; resume with the same ones, or drop --resume to start again\n");
  r = twinguard(one + " --resume");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("ran with --set b=0.1, not no --set;"), std::string::npos) << r.out;
  r = twinguard(args + d.path("none") + " --resume");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("no sweep to continue"), std::string::npos) << r.out;
}

// A damaged or edited checkpoint is refused with what is wrong in it, never resumed from
// (genes of the wrong count or out of bounds, a fitness that is text, a generation past the run's
// or not whole).
TEST(Command, OptimizeRefusesADamagedCheckpoint) {
  test::TempDir d;
  const std::string scene = d.file("toy.lua", "tg.param('a', { default = 0.5, min = 0, max = 1, tune = true })\n"
                                              "tg.param('b', { default = 0.5, min = 0, max = 1, tune = true })\n"
                                              "tg.physics{ mode = 'kinematic' }\ntg.compile()\n"
                                              "tg.episode(function(p) return { f = 1 - (p.a - 0.3) ^ 2 - p.b ^ 2 } end)\n");
  Result r = twinguard("optimize " + scene + " --generations 1 --population 4 --quiet --out " + d.path("o"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string good = read(d.path("o/checkpoint.json"));
  r = twinguard("optimize " + scene + " --generations 2 --population 4 --resume --quiet --out " + d.path("o"));
  ASSERT_EQ(r.code, 0) << r.out;  // the file as written resumes
  struct Case {
    std::string from, to, message;
  };
  // Each edit applies to the first match: the state's evaluations, the hall's genes, the first
  // individual's genes and fitness.
  const std::size_t hall = good.find("\"hall\"");
  ASSERT_NE(hall, std::string::npos);
  const Case cases[] = {
      {"\"generation\": 1", "\"generation\": 1.5", "the generation is 1.5, not a whole number >= 0"},
      {"\"population\": [", "\"population\": [7, ", "its population has 5 individuals, not --population 4"},
      {"\"genes\": [", "\"genes\": [\"x\", ", "has 3 genes, the scene tunes 2"},
      {"\"f\": ", "\"f\": \"abc\", \"was\": ", "fitness f is abc, not a number"},
  };
  // Resumes from `text` as the checkpoint of a fresh folder (kept in `e`).
  auto resume_from = [&](const std::string& text, test::TempDir& e) {
    std::filesystem::create_directories(e.path("o"));
    e.file("o/checkpoint.json", text);
    return twinguard("optimize " + scene + " --generations 2 --population 4 --resume --quiet --out " + e.path("o"));
  };
  for (const Case& c : cases) {
    std::string text = good;
    const std::size_t at = text.find(c.from, c.from.starts_with("\"genes") || c.from.starts_with("\"f\"") ? hall : 0);
    ASSERT_NE(at, std::string::npos) << c.from;
    text.replace(at, c.from.size(), c.to);
    test::TempDir e;
    r = resume_from(text, e);
    EXPECT_EQ(r.code, 1) << c.to << "\n" << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.to << "\n" << r.out;
    EXPECT_NE(r.out.find("the checkpoint is damaged or was edited"), std::string::npos) << r.out;
  }
  {
    // A checkpoint past --generations is a bad command line, not a damaged file: one line, exit 2.
    std::string text = good;
    const std::size_t at = text.find("\"generation\": 1");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 15, "\"generation\": 10");
    test::TempDir e;
    r = resume_from(text, e);
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_EQ(r.out, "twinguard: --resume: " + e.path("o") + "/checkpoint.json is at generation 10: --generations must be 10 "
                     "or more, got 2\n");
  }
  // A gene outside its bounds.
  std::string text = good;
  const std::size_t g = text.find("\"genes\": [", hall);
  text.replace(g, 10, "\"genes\": [5, 0.1],\"old\":[");
  test::TempDir e;
  r = resume_from(text, e);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("the best (hall)'s a is 5.0, outside its bounds [0, 1]"), std::string::npos) << r.out;
}

// --resume with a smaller --generations than the checkpoint reached, or with other values of the
// parameters not tuned (another fitness function: ga.csv and cmaes.csv would join two), is a bad
// command line that says what to give; the same values resume, whichever way they are given.
TEST(Command, OptimizeResumeRefusesOtherGenerationsAndSetValues) {
  test::TempDir d;
  const std::string scene = d.file("toy.lua", "tg.param('a', { default = 0.5, min = 0, max = 1, tune = true })\n"
                                              "local reg = tg.param('regularize', { default = true })\n"
                                              "local step = tg.param('step', { default = 0.2, min = 0.01, max = 0.4 })\n"
                                              "tg.physics{ mode = 'kinematic' }\ntg.compile()\n"
                                              "tg.episode(function(p) return { f = 1 - (p.a - 0.3) ^ 2 - step - "
                                              "(reg and 0 or 0.1) } end)\n");
  for (const std::string method : {"ga", "cmaes"}) {
    const std::string out = d.path(method);
    const std::string args = "optimize " + scene + " --method " + method + " --population 4 --quiet --out " + out;
    Result r = twinguard(args + " --generations 3");
    ASSERT_EQ(r.code, 0) << r.out;
    r = twinguard(args + " --generations 2 --resume");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_EQ(r.out, "twinguard: --resume: " + out + "/checkpoint.json is at generation 3: --generations must be 3 or more, "
                     "got 2\n");
    r = twinguard(args + " --generations 4 --resume --set regularize=false --set step=0.05");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_EQ(r.out, "twinguard: --resume: the checkpoint in " + out + " was run with regularize = true, not false (--set "
                     "regularize=false); step = 0.2, not 0.05 (--set step=0.05): resume with the checkpoint's values (the "
                     "same --set), or start a new --out\n");
    r = twinguard(args + " --generations 4 --resume --set step=0.2");  // the default, given: the same function
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("resuming at generation 3 of 4"), std::string::npos) << r.out;
  }
}

TEST(Command, OptimizeUsageErrors) {
  Result r = twinguard("optimize");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: optimize needs a scene (e.g. scenes/step_pole.lua)\n");
  r = twinguard("optimize x.lua --population 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: --population expects an integer from 2 to 100000, got '1'\n");
  r = twinguard("optimize x.lua --resume");
  EXPECT_EQ(r.code, 2);
  r = twinguard("optimize x.lua --method pso");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: --method must be ga or cmaes, got 'pso'\n");
  r = twinguard("optimize x.lua --method cmaes --population 3");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: --method cmaes needs --population 4 or more (its parents are the best half), got 3\n");
  test::TempDir d;
  const std::string plain = d.file("plain.lua", "tg.param('a', { default = 1.0 })\n");
  r = twinguard("optimize " + plain + " --generations 1 --population 2 --out " + d.path("o"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("the scene declares no tunable parameters"), std::string::npos) << r.out;
  // A --set of a tuned parameter would be replaced in every episode.
  const std::string tuned = d.file("tuned.lua", "tg.param('a', { default = 0.5, min = 0, max = 1, tune = true })\n"
                                                "tg.episode(function(p) return { f = p.a } end)\n");
  r = twinguard("optimize " + tuned + " --generations 1 --population 2 --set a=0.2 --out " + d.path("t"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: optimize: --set a: a is tuned (tune = true), so the optimizer sets it in every episode; "
                   "leave it out\n");
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream s(text);
  std::string l;
  while (std::getline(s, l)) out.push_back(l);
  return out;
}

TEST(Command, SweepGridMatchesSingleEpisodes) {
  test::TempDir d;
  const std::string scene = test::root_path("scenes/step_pole.lua");
  const std::string args = "sweep " + scene + " --grid kp_s=0.5:2.5:3 --grid d0_a=0.2:0.6:3 --threads 2 --set duration=1.5";
  Result r = twinguard(args + " --out " + d.path("s1"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sweep 9/9 points"), std::string::npos) << r.out;
  const auto rows = lines_of(read(d.path("s1/sweep.csv")));
  ASSERT_EQ(rows.size(), 10u);  // header + 9
  EXPECT_EQ(rows[0].rfind("kp_s,d0_a,", 0), 0u) << rows[0];
  // Every row equals a single run with the same parameters.
  for (int k : {1, 5, 9}) {
    std::istringstream cells(rows[static_cast<std::size_t>(k)]);
    std::string kp, d0;
    std::getline(cells, kp, ',');
    std::getline(cells, d0, ',');
    const Result one = twinguard("run " + scene + " --set duration=1.5 --set kp_s=" + kp + " --set d0_a=" + d0 + " --out " +
                                 d.path("one" + std::to_string(k)));
    ASSERT_EQ(one.code, 0) << one.out;
    const std::string m = read(d.path("one" + std::to_string(k) + "/metrics.json"));
    const std::string f = rows[static_cast<std::size_t>(k)].substr(rows[static_cast<std::size_t>(k)].rfind(',', rows[static_cast<std::size_t>(k)].size() - 2) + 1);
    const std::size_t last_comma = rows[static_cast<std::size_t>(k)].find_last_of(',');
    const std::string before = rows[static_cast<std::size_t>(k)].substr(0, last_comma);
    const std::string f_cell = before.substr(before.find_last_of(',') + 1);
    EXPECT_NEAR(std::stod(f_cell), metric(m, "f"), 1e-9) << rows[static_cast<std::size_t>(k)];
    (void)f;
  }
  for (const char* f : {"summary.json", "plots/heatmap_f.png", "plots/heatmap_min_distance.png"})
    EXPECT_TRUE(std::filesystem::exists(d.path(std::string("s1/") + f))) << f;
  // Same seed, same files.
  r = twinguard(args + " --threads 1 --out " + d.path("s2"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read(d.path("s1/sweep.csv")), read(d.path("s2/sweep.csv")));
  EXPECT_EQ(read(d.path("s1/summary.json")), read(d.path("s2/summary.json")));
}

TEST(Command, SweepOneDimensionRandomAndFailures) {
  test::TempDir d;
  const std::string scene = d.file("toy.lua", R"(
tg.param("a", { default = 0.5, min = 0, max = 1 })
tg.param("b", { default = 0.5, min = 0, max = 1 })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p)
  if p.a > 0.9 then error('a is too large, "here"\nsee above') end
  return { f = 1 - (p.a - 0.3) ^ 2 - (p.b - 0.6) ^ 2, criteria = { err = math.abs(p.a - 0.3), min_distance = p.b } }
end)
)");
  // Two dimensions with failed points: their heatmap cells are missing, the sweep ends well.
  Result r = twinguard("sweep " + scene + " --grid a=0:1:3 --grid b=0:1:2 --quiet --out " + d.path("two"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("two/plots/heatmap_min_distance.png")));
  EXPECT_NE(read(d.path("two/summary.json")).find("\"failures\": 2"), std::string::npos) << read(d.path("two/summary.json"));
  r = twinguard("sweep " + scene + " --grid a=0:1:6 --out " + d.path("s"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string csv = read(d.path("s/sweep.csv"));
  // The failure holds a comma, quotes and a line break: one RFC 4180 field, read back whole.
  const auto records = report::parse_csv(csv, "sweep.csv");
  ASSERT_EQ(records.size(), 7u) << csv;
  for (const auto& rec : records) EXPECT_EQ(rec.size(), records[0].size());
  EXPECT_EQ(records.back().back(), scene + ":7: a is too large, \"here\"\nsee above") << csv;
  EXPECT_TRUE(std::filesystem::exists(d.path("s/plots/f.png")));
  EXPECT_TRUE(std::filesystem::exists(d.path("s/plots/err.png")));
  EXPECT_TRUE(std::filesystem::exists(d.path("s/plots/min_distance.png")));
  EXPECT_NE(read(d.path("s/summary.json")).find("\"failures\": 1"), std::string::npos);
  {
    // A resume reads the kept results as results: an edited f is refused, naming the file.
    std::string state = read(d.path("s/sweep_state.json"));
    const std::size_t at = state.find("\"f\": ");
    ASSERT_NE(at, std::string::npos) << state;
    state.replace(at, 5, "\"f\": \"x\", \"was\": ");
    std::filesystem::create_directories(d.path("edited"));
    d.file("edited/sweep_state.json", state);
    const Result e = twinguard("sweep " + scene + " --grid a=0:1:6 --resume --out " + d.path("edited"));
    EXPECT_EQ(e.code, 1) << e.out;
    EXPECT_NE(e.out.find("sweep_state.json: result 1 has no number f (the file is damaged or was edited)"), std::string::npos)
        << e.out;
  }
  r = twinguard("sweep " + scene + " --grid a=0:1:2 --grid b=0:1:2 --random 7 --seed 4 --out " + d.path("r"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(lines_of(read(d.path("r/sweep.csv"))).size(), 8u);
  // A criterion no point gives a number for (a short episode's tracking error, the distance to
  // no one) has no plot: said and listed, and the sweep ends well with the other plots.
  const std::string undefined = d.file("undefined.lua", R"(
tg.param("a", { default = 0.5, min = 0, max = 1 })
tg.param("b", { default = 0.5, min = 0, max = 1 })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p) return { f = p.a, criteria = { err = 0 / 0, min_distance = 0 / 0, recurrence = p.b } } end)
)");
  r = twinguard("sweep " + undefined + " --grid a=0:1:3 --quiet --out " + d.path("u1"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sweep: no plot of err, min_distance: no point gave a finite value"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("u1/plots/f.png")));
  EXPECT_TRUE(std::filesystem::exists(d.path("u1/plots/recurrence.png")));
  EXPECT_FALSE(std::filesystem::exists(d.path("u1/plots/err.png")));
  EXPECT_NE(read(d.path("u1/summary.json")).find("\"plots_skipped\": [\n    \"err\",\n    \"min_distance\"\n  ]"), std::string::npos)
      << read(d.path("u1/summary.json"));
  r = twinguard("sweep " + undefined + " --grid a=0:1:2 --grid b=0:1:2 --quiet --out " + d.path("u2"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sweep: no plot of heatmap_min_distance: no point gave a finite value"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("u2/plots/heatmap_f.png")));
  EXPECT_TRUE(std::filesystem::exists(d.path("u2/plots/heatmap_recurrence.png")));
  EXPECT_FALSE(std::filesystem::exists(d.path("u2/plots/heatmap_min_distance.png")));
  // A parameter the episode never reads (the scene takes it when it loads) would make every
  // point the same episode: a bad command line that says what the episode does read. The GA
  // says the same of such a gene, and goes on.
  const std::string loaded = d.file("loaded.lua", R"(
local scale = tg.param("scale", { default = 1.0, min = 0, max = 2, tune = true })
tg.param("a", { default = 0.5, min = 0, max = 1, tune = true })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p) return { f = p.a * scale } end)
)");
  r = twinguard("sweep " + loaded + " --grid scale=0:2:3 --out " + d.path("l1"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("sweep: the scene's episode did not read 'scale' in any of the first 3 points, so its value changes "
                       "nothing"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("The episode reads: a. Sweep one of those, or run the scene once per value (--set scale=V)"),
            std::string::npos)
      << r.out;
  r = twinguard("sweep " + loaded + " --grid a=0:1:3 --grid scale=0:2:2 --out " + d.path("l2"));
  EXPECT_EQ(r.code, 2) << r.out;
  r = twinguard("sweep " + loaded + " --grid a=0:1:3 --quiet --out " + d.path("l3"));
  EXPECT_EQ(r.code, 0) << r.out;
  r = twinguard("optimize " + loaded + " --generations 1 --population 4 --quiet --out " + d.path("l4"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("optimize: warning: the episode read scale in none of the first 4 evaluations"), std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("scored f = 0"), std::string::npos) << r.out;
  // A first batch that scores 0 throughout (nothing measured) is said too.
  const std::string unmeasured = d.file("unmeasured.lua", R"(
tg.param("a", { default = 0.5, min = 0, max = 1, tune = true })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p) return { f = 0 * p.a, criteria = { rms = 0 / 0, distance = 1 } } end)
)");
  r = twinguard("optimize " + unmeasured + " --generations 1 --population 4 --quiet --out " + d.path("l5"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("optimize: warning: every one of the first 4 evaluations scored f = 0 (not measured in any: rms; are "
                       "the episodes long enough?)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("results in " + d.path("l5") + "/ (ga.csv, best.json, checkpoint.json, table2.md, plots/, metrics.json"),
            std::string::npos)
      << r.out;
  // Errors: unknown name, out of range, malformed grid.
  r = twinguard("sweep " + scene + " --grid c=0:1:3 --out " + d.path("x"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("sweep: the scene has no parameter 'c'; it declares: a, b"), std::string::npos) << r.out;
  r = twinguard("sweep " + scene + " --grid a=0:2:3 --out " + d.path("x"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("sweep: a=0:2 is outside its declared range [0, 1]"), std::string::npos) << r.out;
  r = twinguard("sweep " + scene + " --grid a=0:1 --out " + d.path("x"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: --grid a=0:1: expected NAME=LOW:HIGH:N (N points from LOW to HIGH)\n");
  // The failed points are said; a --set of a swept parameter would be replaced by each point.
  r = twinguard("sweep " + scene + " --grid a=0:1:2 --quiet --out " + d.path("half"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sweep: 1 of 2 points failed (the first: " + scene + ":7: a is too large"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(of the points that finished)"), std::string::npos) << r.out;
  r = twinguard("sweep " + scene + " --grid a=0:1:2 --set a=0.2 --out " + d.path("x"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("sweep: --set a: a is swept (--grid), so each point sets it"), std::string::npos) << r.out;
  // A sweep of which every point failed is a failure, not a best f of 0.
  r = twinguard("sweep " + scene + " --grid a=0.95:1:2 --quiet --out " + d.path("all"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("sweep: every one of the 2 points failed (the first: " + scene + ":7: a is too large"),
            std::string::npos)
      << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("all/sweep.csv")));
}

TEST(Command, ReplRunsAScriptedSession) {
  test::TempDir d;
  const std::string input = d.file("in.txt", "params()\nset(\"kp_s\", 2.0)\nrun()\nset(\"kp_s\", 99)\nprint(1 +\n2)\n"
                                             "reload()\nprint(require('repl').values().kp_s)\nexit\n");
  const Result r = twinguard("repl " + test::root_path("scenes/step_pole.lua") + " --set duration=1 < " + input);
  // --set is not a repl option: usage error. The session itself runs without it:
  EXPECT_EQ(r.code, 2);
  const Result s = twinguard("repl " + test::root_path("scenes/step_pole.lua") + " < " + input);
  ASSERT_EQ(s.code, 0) << s.out;
  EXPECT_NE(s.out.find("kp_s          1.5"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("kp_s = 2"), std::string::npos);
  EXPECT_NE(s.out.find("criterion           value"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("min_distance"), std::string::npos);
  EXPECT_NE(s.out.find("kp_s = 99 is out of range [0.001, 5]"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("..> 2)\n3\n"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("reloading the scene"), std::string::npos);
  EXPECT_NE(s.out.find("values().kp_s)\n2\n"), std::string::npos) << s.out;
}

// What run() cannot change is refused or said, never silently ignored: a string (read once when
// the scene loads: avoidance, mode) other than the loaded value is refused by set() and run{...};
// a value of the wrong type or not one of the choices is refused; a boolean or number that the
// episode did not read (step_pole takes regularize and step when it loads) is said after the run,
// set back to the loaded value, and refused by set() from then on. params() lists the choices.
// What run() cannot change through the episode's table (a string such as avoidance, a number
// the episode does not read) is set by loading the scene again with it, as --set would: the
// next run is the dampers' (f 0.2453 against the field's 0.0326 with the paper's set; it was the
// field's, with avoidance = damper shown by params()). Every value is checked as --set checks it.
TEST(Command, ReplSetsWhatTheSceneReadsWhenItLoads) {
  test::TempDir d;
  // run{...} with a load-time value equal to the loaded one runs (the field's f).
  const std::string input = d.file("in.txt", "run{avoidance = \"field\"}\nset(\"avoidance\", \"damper\")\nrun()\nset(\"mode\", 42)\n"
                                             "set(\"mode\", \"fast\")\nset(\"record_every\", 2.5)\nset(\"regularize\", 1)\n"
                                             "set(\"kp_s\", 2.0)\nrun()\nrun{step = 0.05}\n"
                                             "set(\"step\", 0.05); run()\nrun()\nparams()\nexit\n");
  const Result s = twinguard("repl " + test::root_path("scenes/step_pole.lua") + " < " + input);
  ASSERT_EQ(s.code, 0) << s.out;
  const std::size_t field = s.out.find("f                   0.0326");
  const std::size_t reload = s.out.find("avoidance = damper: the scene reads it when it loads, so it is loaded again with --set avoidance=damper");
  const std::size_t damper = s.out.find("f                   0.2453");
  EXPECT_NE(field, std::string::npos) << s.out;
  EXPECT_NE(reload, std::string::npos) << s.out;
  EXPECT_NE(damper, std::string::npos) << s.out;
  EXPECT_TRUE(field < reload && reload < damper) << s.out;
  EXPECT_NE(s.out.find("mode expects one of: dynamic, kinematic, got 42"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("mode = 'fast' is not one of: dynamic, kinematic"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("record_every expects a whole number, got 2.5"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("regularize expects true or false, got 1"), std::string::npos) << s.out;
  EXPECT_EQ(s.out.find("kp_s = 1.5 (set"), std::string::npos) << s.out;  // kp_s is read by the episode: kept
  // step is taken when the scene loads: run{} refuses it, set() loads the scene with it, and a
  // run on the same line as that set() is refused (the scene reloads after the line).
  EXPECT_NE(s.out.find("step is read when the scene loads, not by the episode"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("step = 0.05: the scene reads it when it loads, so it is loaded again with --set step=0.05"), std::string::npos)
      << s.out;
  EXPECT_NE(s.out.find("the scene is loaded again after this line"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("max   choices"), std::string::npos) << s.out;  // params() has a choices column
}

// Runs `twinguard args` (stdin from `input`, output into `log`) and sends it `signal` once the
// file `mark` exists; a watchdog kills a process that outlives the signal by a minute. The
// shell's exit status: twinguard's.
int signal_when_marked(const std::string& args, const std::string& input, const std::string& log, const std::string& mark,
                       const char* signal) {
  const std::string command = "bash -c '" + std::string(TWINGUARD_BINARY) + " " + args + " < " + input + " > " + log +
                              " 2>&1 & p=$!; for i in $(seq 600); do [ -e " + mark + " ] && break; sleep 0.1; done; kill -" +
                              signal + " $p; ( for i in $(seq 600); do kill -0 $p || exit; sleep 0.1; done; kill -KILL $p ) " +
                              "> /dev/null 2>&1 & wait $p'";
  return std::system(command.c_str());
}

// Ctrl-C in the repl ends the statement that runs (an endless loop), not the session.
TEST(Command, ReplCtrlCStopsTheStatement) {
  test::TempDir d;
  const std::string mark = d.path("looping");
  const std::string input = d.file("in.txt", "local f = io.open('" + mark + "', 'w') f:close() while true do end\n"
                                             "print('after the loop')\nexit\n");
  const int status = signal_when_marked("repl", input, d.path("log.txt"), mark, "INT");
  const std::string out = read(d.path("log.txt"));
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << ": " << out;
  EXPECT_NE(out.find("interrupted (Ctrl-C)"), std::string::npos) << out;
  EXPECT_NE(out.find("after the loop"), std::string::npos) << out;
}

// ... and an episode that run() evaluates: the worker stops it (it ran to its 60 s timeout).
TEST(Command, ReplCtrlCStopsAnEpisode) {
  test::TempDir d;
  const std::string scene = d.file("endless.lua", R"(
tg.param("a", { default = 0.0, min = 0, max = 1, tune = true })
require("dual_arm").build{ mode = "kinematic" }
local model = tg.compile()
tg.episode(function(p)
  while p.a > 0.5 do end
  return { f = 1 }
end)
)");
  const std::string mark = d.path("running");
  // The first run() makes the worker; the second runs without end once the mark is there.
  const std::string input = d.file("in.txt", "run()\nio.open('" + mark + "', 'w'):close() run({ a = 1 })\n"
                                             "print('after the run')\nexit\n");
  const int status = signal_when_marked("repl " + scene, input, d.path("log.txt"), mark, "INT");
  const std::string out = read(d.path("log.txt"));
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << ": " << out;
  EXPECT_NE(out.find("episode failed: interrupted"), std::string::npos) << out;
  EXPECT_EQ(out.find("timed out"), std::string::npos) << out;
  EXPECT_NE(out.find("after the run"), std::string::npos) << out;
}

// The repl on a terminal (a pseudo-terminal, as a user types into it): Ctrl-C at the prompt drops
// the line typed so far and prompts again, also twice in a row and in the middle of a statement
// of several lines; the session goes on, and Ctrl-D ends it. (libedit used to go on reading
// after the first Ctrl-C, and the second ended the session.)
TEST(Command, ReplOnATerminalCtrlCAtThePromptDropsTheLine) {
  int fd = -1;
  const pid_t pid = forkpty(&fd, nullptr, nullptr, nullptr);
  ASSERT_GE(pid, 0) << std::strerror(errno);
  if (pid == 0) {
    setenv("ASAN_OPTIONS", "detect_leaks=0", 1);
    execl(TWINGUARD_BINARY, "twinguard", "repl", static_cast<char*>(nullptr));
    _exit(127);
  }
  std::string out;
  // Reads the terminal until `what` appears after `from` (false after `seconds`).
  auto wait_for = [&](const std::string& what, std::size_t from, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (out.find(what, from) == std::string::npos) {
      if (std::chrono::steady_clock::now() > end) return false;
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n <= 0) return out.find(what, from) != std::string::npos;
      out.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  };
  auto type = [&](const std::string& keys) { ASSERT_EQ(::write(fd, keys.data(), keys.size()), static_cast<ssize_t>(keys.size())); };
  // Types `keys` and waits for the terminal to show `then`.
  auto step = [&](const std::string& keys, const std::string& then) {
    const std::size_t at = out.size();
    type(keys);
    EXPECT_TRUE(wait_for(then, at, 10)) << "after " << keys << ":\n" << out;
  };
  EXPECT_TRUE(wait_for("tg> ", 0, 60)) << out;
  const std::string again = "^C\r\ntg> ";
  step("12", "12");
  step("\x03", again);
  step("\x03", again);
  step("for i = 1, 2 do\n", "..> ");
  step("\x03", again);
  step("print(6 * 7)\n", "42\r\ntg> ");
  type("\x04");
  int status = 0;
  pid_t done = 0;
  // At most a minute (a sanitizer build takes a while to exit); the terminal drained meanwhile
  // (its reads fail at once when the repl has closed it: hence the pause).
  for (int i = 0; i < 3000 && done == 0; ++i) {
    wait_for("\x01", 0, 0.02);
    done = waitpid(pid, &status, WNOHANG);
    if (done == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (done == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    ADD_FAILURE() << "the repl did not end at Ctrl-D:\n" << out;
  } else {
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << ": " << out;
  }
  close(fd);
}

// SIGTERM ends a run as Ctrl-C does, its outputs written, and the error says which it was.
TEST(Command, SigtermEndsARunAndSaysSo) {
  test::TempDir d;
  const std::string mark = d.path("looping");
  const std::string scene = d.file("loop.lua", "local f = io.open('" + mark + "', 'w') f:close() while true do end\n");
  const int status = signal_when_marked("run " + scene + " --out " + d.path("o"), "/dev/null", d.path("log.txt"), mark, "TERM");
  const std::string out = read(d.path("log.txt"));
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status << ": " << out;
  EXPECT_NE(out.find("interrupted (SIGTERM)"), std::string::npos) << out;
  EXPECT_NE(read(d.path("o/metrics.json")).find("\"status\": \"error\""), std::string::npos);
}

TEST(Command, ScreenshotAndCameraImages) {
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  test::TempDir d;
  // Mesa's llvmpipe keeps JIT allocations that LeakSanitizer (sanitizer builds) reports as leaks.
  const std::string env = "ASAN_OPTIONS=detect_leaks=0";
  Result r = twinguard("run " + tour() + " --set mode=kinematic --set timeout=1 --screenshot " + d.path("shot.png") + " --out " + d.path("o"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("shot.png")));
  // A frame sequence: 1 s at 1 kHz, every 250 steps -> frames at steps 250, 500, 750, 1000.
  r = twinguard("run " + tour() + " --set mode=kinematic --set timeout=1 --frames " + d.path("frames") + " --every 250 --out " + d.path("o2"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("frames/frame_000003.png")));
  EXPECT_FALSE(std::filesystem::exists(d.path("frames/frame_000004.png")));
  const std::string scene = d.file("cam.lua", R"(
require("dual_arm").build{ mode = "kinematic" }
tg.add_prop{ name = "box", size = { 0.2, 0.2, 0.2 }, xyz = { 0.8, 0, 0.85 } }
local sim = tg.compile():new_state()
local cam = tg.camera{ width = 320, height = 240, eye = { 2.0, 0, 1.6 }, target = { 0.6, 0, 0.9 }, noise = false }
local f = cam:capture(sim)
f:save_color(tg.output("c.png")); f:save_depth(tg.output("d.png")); f:save_info(tg.output("k.json"))
local w, h = f:size()
assert(w == 320 and h == 240)
local kind, prop = f:object(160, 155)
assert(kind == "prop" and prop == 3, kind .. " " .. tostring(prop))   -- props in order: stand 1, table 2, box 3
assert(math.abs(f:depth(160, 155) - 1.31) < 0.01, f:depth(160, 155))
local ok, err = pcall(f.depth, f, 320, 0)
assert(not ok and err:find("outside 320 x 240"), err)
-- The paper's set-ups: three 320 x 240 cameras, or one 640 x 480.
local three = require("cameras").three{ seed = 2 }
assert(#three == 3)
for _, c in ipairs(three) do local w3, h3 = c:capture(sim):size(); assert(w3 == 320 and h3 == 240) end
local w6, h6 = require("cameras").single():capture(sim):size()
assert(w6 == 640 and h6 == 480)
)");
  r = twinguard("run " + scene + " --out " + d.path("c"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"c/c.png", "c/d.png", "c/k.json"}) EXPECT_TRUE(std::filesystem::exists(d.path(f))) << f;
  EXPECT_NE(read(d.path("c/k.json")).find("\"depth_scale\": 1000"), std::string::npos);
  // The saved frame read back as recorded data: its world-frame volumes hold the box's centre,
  // so intrinsics, pose and depth scale survive the round trip.
  r = twinguard("perceive " + d.path("c/d.png") + " --intrinsics " + d.path("c/k.json") + " --out " + d.path("p"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  const JsonValue vol = read_json_file(d.path("p/d_volumes.json"));
  double nearest = 1e9;
  const Vec3 box(0.8, 0, 0.85);
  for (const JsonValue& v : vol.find("volumes")->array()) {
    geometry::Volume g;
    for (const JsonValue& q : v.find("points")->array()) g.points.emplace_back(q.array()[0].number(), q.array()[1].number(), q.array()[2].number());
    g.radius = v.find("radius")->number();
    geometry::DistanceInput in;
    in.a = std::span<const Vec3>(&box, 1);
    in.b = g.points;
    in.radius_b = g.radius;
    nearest = std::min(nearest, geometry::distance(in).distance);
  }
  EXPECT_LE(nearest, 0.0) << "the box's centre should be inside a perceived volume";
}

// Record in the twin, perceive offline: scenes/record_frames.lua writes background frame sets of
// the empty cell and the frame set of a worker reaching over the table; `twinguard perceive
// --cameras 3 --background FOLDER` finds the worker, one cluster, whose volume holds the true hand.
TEST(Command, RecordThenPerceiveTheWorker) {
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  test::TempDir d;
  const std::string env = "ASAN_OPTIONS=detect_leaks=0";
  Result r = twinguard("run " + test::root_path("scenes/record_frames.lua") + " --set background_sets=3 --out " + d.path("r"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string rec = d.path("r/rec/");
  r = twinguard("perceive " + rec + "frame_1.png " + rec + "frame_2.png " + rec + "frame_3.png --cameras 3 --background " + rec +
                "background --out " + d.path("p"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("320 x 240 x 3 cameras"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", 1 clusters, 1 volumes"), std::string::npos) << r.out;
  const JsonValue hand_json = *read_json_file(d.path("r/metrics.json")).find("metrics")->find("hand_position");
  const Vec3 hand(hand_json.array()[0].number(), hand_json.array()[1].number(), hand_json.array()[2].number());
  const JsonValue vol = *read_json_file(d.path("p/frame_1_volumes.json")).find("volumes");
  ASSERT_EQ(vol.array().size(), 1u);
  geometry::Volume g;
  for (const JsonValue& q : vol.array()[0].find("points")->array())
    g.points.emplace_back(q.array()[0].number(), q.array()[1].number(), q.array()[2].number());
  g.radius = vol.array()[0].find("radius")->number();
  geometry::DistanceInput in;
  in.a = std::span<const Vec3>(&hand, 1);
  in.b = g.points;
  in.radius_b = g.radius;
  EXPECT_LE(geometry::distance(in).distance, 0.0) << "the worker's hand should be inside the perceived volume";
  for (const char* f : {"p/frame_1_cam1_overlay.png", "p/frame_1_cam3_overlay.png", "p/frame_1_clusters.pcd"})
    EXPECT_TRUE(std::filesystem::exists(d.path(f))) << f;
}

// Recorded frames through `twinguard perceive` and tg.perceive: a board in front of a wall,
// the empty wall as background; then the bad inputs, each one line and a non-zero exit.
TEST(Command, PerceiveRecordedFrames) {
  test::TempDir d;
  std::vector<std::uint16_t> wall(160 * 120, 2500), board = wall;
  for (int v = 40; v < 80; ++v)
    for (int u = 60; u < 100; ++u) board[static_cast<std::size_t>(v) * 160 + static_cast<std::size_t>(u)] = 1500;
  report::write_png_gray16(d.path("bg.png"), 160, 120, wall.data());
  report::write_png_gray16(d.path("f.png"), 160, 120, board.data());
  const char* info = R"({"width": 160, "height": 120, "fx": 150, "fy": 150, "cx": 79.5, "cy": 59.5})";
  d.file("bg.json", info);
  d.file("f.json", info);
  Result r = twinguard("perceive " + d.path("f.png") + " --background " + d.path("bg.png") + " --out " + d.path("o"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("f.png: 160 x 120, 1600 foreground pixels"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", 1 clusters, 1 volumes"), std::string::npos) << r.out;
  for (const char* f : {"o/f_clusters.pcd", "o/f_clusters.ply", "o/f_volumes.json", "o/f_overlay.png", "o/perceive.json"})
    EXPECT_TRUE(std::filesystem::exists(d.path(f))) << f;
  // The clusters file is a cloud again (PCD in, PCD out).
  r = twinguard("perceive " + d.path("o/f_clusters.pcd") + " --out " + d.path("o2") + " --set voxel=0");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("1 clusters, 1 volumes"), std::string::npos) << r.out;
  // From Lua.
  const std::string lua = d.file("p.lua", "local r = tg.perceive{inputs = {'" + d.path("f.png") + "'}, background = '" +
                                                d.path("bg.png") + "', out = tg.output('p'), tolerance = 0.1}\n"
                                                "assert(#r.frames == 1 and #r.frames[1].clusters == 1 and #r.frames[1].volumes == 1)\n"
                                                "assert(r.timings.total.count == 1)\n"
                                                "local pts = tg.read_pcd(tg.output('p/f_clusters.pcd'))\n"
                                                "assert(#pts == r.frames[1].clusters[1], #pts)\n");
  r = twinguard("run " + lua + " --out " + d.path("l"));
  EXPECT_EQ(r.code, 0) << r.out;
  // Bad input.
  r = twinguard("perceive " + d.path("f.png"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: perceive needs --out DIR\n");
  r = twinguard("perceive --out " + d.path("x"));
  EXPECT_EQ(r.code, 2);
  r = twinguard("perceive " + d.path("nothing.png") + " --out " + d.path("x"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "twinguard: recorded frame not found: " + d.path("nothing.png") + "\n");
  std::vector<std::uint8_t> rgb(160 * 120 * 3, 9);
  report::write_png_rgb(d.path("c.png"), 160, 120, rgb.data());
  r = twinguard("perceive " + d.path("c.png") + " --intrinsics " + d.path("f.json") + " --out " + d.path("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("c.png: a depth image must be a 16-bit single-channel (grey) PNG; this one is 8-bit RGB"), std::string::npos) << r.out;
  r = twinguard("perceive " + d.file("bad.pcd", "garbage\n") + " --out " + d.path("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("bad.pcd:1: unknown header entry 'garbage'"), std::string::npos) << r.out;
  r = twinguard("perceive " + d.path("f.png") + " --out " + d.path("x") + " --set tolerance=abc");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--set tolerance=abc: the value must be a number"), std::string::npos) << r.out;
  r = twinguard("perceive " + d.path("f.png") + " --out " + d.path("x") + " --depth-scale 0");
  EXPECT_EQ(r.code, 2);
  r = twinguard("perceive " + d.path("f.png") + " --out " + d.path("x") + " --cameras 0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("perceive: cameras must be 1..16, got 0"), std::string::npos) << r.out;
}

// What the chain leaves out is said, not dropped without a word: clusters beyond max_points (a
// whole object without a volume) or under min_points, volumes carried over from earlier frames;
// pixels exactly at min_depth count as outside the range (they counted nowhere); crop bounds
// hold points written at them; --intrinsics with a frame set, a background of another camera
// and missing files named on the command line are errors.
TEST(Command, PerceiveSaysWhatItLeavesOut) {
  test::TempDir d;
  std::size_t small_box = 0, large_box = 0;
  const std::vector<Vec3> pts = test::floor_and_boxes(&small_box, &large_box);
  const std::string room = d.path("room.pcd");
  recorded::write_labelled_cloud(room, pts, std::vector<int>(pts.size(), 0));
  Result r = twinguard("perceive " + room + " --out " + d.path("a") + " --set voxel=0 --set max_points=1000");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(" (left out: 1 of more than max_points = 1000 ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" points: no volume)"), std::string::npos) << r.out;
  const JsonValue frame = read_json_file(d.path("a/perceive.json")).find("frames")->array()[0];
  EXPECT_EQ(frame.find("large_clusters_left_out")->number(), 1);
  EXPECT_GT(frame.find("large_cluster_points")->number(), 1000);
  // A cloud takes only the depth limits given: max_depth alone is not checked against the
  // depth camera's min_depth of 0.3 m.
  r = twinguard("perceive " + room + " --out " + d.path("b") + " --set max_depth=0.05");
  EXPECT_EQ(r.code, 0) << r.out;
  // A box, then nothing: its volume is carried over, and said to be.
  const std::vector<Vec3> box(pts.begin() + static_cast<std::ptrdiff_t>(small_box), pts.begin() + static_cast<std::ptrdiff_t>(small_box) + 200);
  recorded::write_labelled_cloud(d.path("s1.pcd"), box, std::vector<int>(box.size(), 0));
  const std::vector<Vec3> far = {Vec3(9, 9, 9)};
  recorded::write_labelled_cloud(d.path("s2.pcd"), far, std::vector<int>(1, 0));
  r = twinguard("perceive " + d.path("s1.pcd") + " " + d.path("s2.pcd") + " --out " + d.path("c") + " --set min_points=5");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("0 clusters (left out: 1 of fewer than min_points = 5 (1 voxels)), 1 volumes (1 carried over: its track "
                       "found no cluster in this frame)"),
            std::string::npos)
      << r.out;
  const JsonValue carried = read_json_file(d.path("c/s2_volumes.json"));
  EXPECT_EQ(carried.find("volumes")->array()[0].find("missed_frames")->number(), 1);
  EXPECT_EQ(carried.find("volumes")->array()[0].find("cluster_label")->number(), 0);
  // Crop bounds included for points written at them (0.6 as a float is 0.6000000238).
  const std::vector<Vec3> edge = {Vec3(0.6, 0.0, 1.0), Vec3(0.6, 0.01, 1.0)};
  recorded::write_labelled_cloud(d.path("edge.pcd"), edge, std::vector<int>(2, 0));
  r = twinguard("perceive " + d.path("edge.pcd") + " --out " + d.path("e") + " --set voxel=0 --crop=0:0.6,-1:1,0:2");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("2 points read, 2 points kept"), std::string::npos) << r.out;
  // Depths of exactly min_depth are outside the range: valid = foreground + outside.
  std::vector<std::uint16_t> depth(160 * 120, 300);
  for (std::size_t i = 0; i < depth.size() / 2; ++i) depth[i] = 1200;
  report::write_png_gray16(d.path("f.png"), 160, 120, depth.data());
  const char* info = R"({"width": 160, "height": 120, "fx": 150, "fy": 150, "cx": 79.5, "cy": 59.5, )"
                     R"("camera_to_world": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})";
  d.file("f.json", info);
  r = twinguard("perceive " + d.path("f.png") + " --out " + d.path("f"));
  ASSERT_EQ(r.code, 0) << r.out;
  const JsonValue pf = read_json_file(d.path("f/perceive.json")).find("frames")->array()[0];
  EXPECT_EQ(pf.find("valid_pixels")->number(), 19200);
  EXPECT_EQ(pf.find("foreground_pixels")->number(), 9600);
  EXPECT_EQ(pf.find("outside_depth")->number(), 9600);
  // A background taken by a camera 1 m away.
  report::write_png_gray16(d.path("bg.png"), 160, 120, std::vector<std::uint16_t>(160 * 120, 2500).data());
  d.file("bg.json", R"({"width": 160, "height": 120, "fx": 150, "fy": 150, "cx": 79.5, "cy": 59.5, )"
                    R"("camera_to_world": [[1,0,0,1],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})");
  r = twinguard("perceive " + d.path("f.png") + " --background " + d.path("bg.png") + " --out " + d.path("g"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("f.png: its camera's pose (" + d.path("f.json") + ") is 1.000 m and 0.0 deg from that of the background frame " +
                       d.path("bg.png") + ": a background is learned by the camera that takes the frames"),
            std::string::npos)
      << r.out;
  // Bad command lines.
  r = twinguard("perceive " + d.path("f.png") + " " + d.path("f.png") + " --cameras 2 --intrinsics " + d.path("f.json") + " --out " +
                d.path("h"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--intrinsics gives one camera's intrinsics and pose to every frame"), std::string::npos) << r.out;
  for (const char* option : {"--background", "--intrinsics", "--trajectory"}) {
    r = twinguard("perceive " + d.path("f.png") + " " + option + " " + d.path("nothere") + " --out " + d.path("i"));
    EXPECT_EQ(r.code, 2) << option << ": " << r.out;
    EXPECT_EQ(r.out, std::string("twinguard: ") + option + " " + d.path("nothere") + " not found\n");
  }
  r = twinguard("perceive " + d.path("f.png") + " --out " + d.path("j") + " --set voxel=nan");
  EXPECT_EQ(r.code, 2) << r.out;
}

// The command line and tg.perceive check perceive's camera count and depth scale in one place
// (recorded::validate) and say the same words.
TEST(Command, PerceiveRulesReadTheSameFromTheCommandLineAndLua) {
  test::TempDir d;
  const std::string f = d.file("f.png", "");
  for (const auto& [flag, key, value] : {std::tuple{"--cameras", "cameras", "17"}, std::tuple{"--cameras", "cameras", "0"},
                                          std::tuple{"--depth-scale", "depth_scale", "0"}, std::tuple{"--depth-scale", "depth_scale", "-2"}}) {
    const Result cli = twinguard("perceive " + f + " --out " + d.path("x") + " " + flag + " " + value);
    EXPECT_EQ(cli.code, 2) << cli.out;
    const std::string lua =
        d.file("p.lua", std::string("tg.perceive{ inputs = { '") + f + "' }, out = '" + d.path("y") + "', " + key + " = " + value + " }\n");
    const Result run = twinguard("run " + lua + " --quiet");
    EXPECT_EQ(run.code, 1) << run.out;
    const std::string cli_message = cli.out.substr(0, cli.out.find('\n'));
    ASSERT_EQ(cli_message.rfind("twinguard: perceive: ", 0), 0u) << cli.out;
    const std::string message = cli_message.substr(std::string("twinguard: ").size());
    EXPECT_NE(run.out.find("p.lua:1: " + message + "\n"), std::string::npos) << message << "\n" << run.out;
  }
}

// A room cloud as a user meets it: the floor joins two boxes into one cluster until
// --remove-plane takes it out; the counts are of points read and voxels; the stage times are
// those that ran; what does not apply is an error.
TEST(Command, PerceiveCloudsAsPclUsersExpect) {
  test::TempDir d;
  std::size_t small_box = 0, large_box = 0;
  const std::vector<Vec3> pts = test::floor_and_boxes(&small_box, &large_box);
  const std::string room = d.path("room.pcd");
  recorded::write_labelled_cloud(room, pts, std::vector<int>(pts.size(), 0));
  const std::string read = room + ": " + std::to_string(pts.size()) + " points read, ";
  Result r = twinguard("perceive " + room + " --out " + d.path("a"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(read), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" voxels, 1 clusters, 1 volumes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("twinguard: chain per frame, mean ms: cloud "), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("self-filter"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("background"), std::string::npos) << r.out;
  r = twinguard("perceive " + room + " --out " + d.path("b") + " --remove-plane 0.02 --crop=-1.2:1.2,-1.2:1.2,-2:0");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(" voxels (left out: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" outside the crop box), plane 1 removed "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" voxels, 2 clusters, 2 volumes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mean ms: cloud "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", crop "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", plane "), std::string::npos) << r.out;
  const JsonValue frame = read_json_file(d.path("b/perceive.json")).find("frames")->array()[0];
  const auto& sizes = frame.find("cluster_sizes")->array();
  ASSERT_EQ(sizes.size(), 2u);
  EXPECT_GT(sizes[0].number(), sizes[1].number());
  EXPECT_EQ(frame.find("points_read")->number(), static_cast<double>(pts.size()));
  EXPECT_GT(frame.find("outside_crop")->number(), 0);
  // --set min_depth and max_depth reach clouds (z of the sensor's frame: here the floor is at -1 m).
  r = twinguard("perceive " + room + " --out " + d.path("c") + " --set min_depth=0 --set max_depth=1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(read + "0 voxels (left out: " + std::to_string(pts.size()) + " outside the depth range), 0 clusters"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("mean ms: depth_range "), std::string::npos) << r.out;
  // From Lua, the same options.
  const std::string lua = d.file("p.lua", "local r = tg.perceive{inputs = {'" + room + "'}, out = tg.output('p'), remove_plane = 0.02,\n"
                                          "  crop = {-1.2, 1.2, -1.2, 1.2, -2, 0}, crop_frame = 'world', top_view = 'world'}\n"
                                          "local f = r.frames[1]\n"
                                          "assert(#f.clusters == 2 and f.clusters[1] > f.clusters[2], #f.clusters)\n"
                                          "assert(#f.planes == 1 and f.planes[1].points > 0 and math.abs(f.planes[1].coefficients[3]) > 0.99)\n"
                                          "assert(f.points_read == " + std::to_string(pts.size()) + " and f.voxels > f.clustered_points)\n"
                                          "assert(f.volumes[1].cluster >= 1 and f.outside_crop > 0)\n"
                                          "assert(r.timings.plane.count == 1 and r.timings.crop and not r.timings.self_filter)\n"
                                          "assert(not r.timings.background and not r.timings.depth_range)\n"
                                          "local pts, dropped, vp = tg.read_pcd('" + room + "')\n"
                                          "assert(#pts == " + std::to_string(pts.size()) + " and dropped == 0 and #vp == 7 and vp[4] == 1)\n");
  r = twinguard("run " + lua + " --out " + d.path("l"));
  EXPECT_EQ(r.code, 0) << r.out;
  const std::string bad_crop = d.file("c.lua", "tg.perceive{inputs = {'" + room + "'}, out = tg.output('p'), crop = {2, 1, 0, 1, 0, 1}}\n");
  r = twinguard("run " + bad_crop + " --quiet");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("c.lua:1: perceive: crop: x min 2 must be below x max 1"), std::string::npos) << r.out;
  const std::string short_crop = d.file("s.lua", "tg.perceive{inputs = {'" + room + "'}, out = tg.output('p'), crop = {0, 1, 0, 1}}\n");
  r = twinguard("run " + short_crop + " --quiet");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("tg.perceive: crop must be {xmin, xmax, ymin, ymax, zmin, zmax}, got 4 numbers"), std::string::npos) << r.out;
  // What does not apply, or is not a box: exit 2 and one line saying so.
  const std::pair<std::string, std::string> bad[] = {
      {" --background " + d.path("bg.png"), "twinguard: perceive: --background applies to depth .png frames, and every input is a .pcd cloud"},
      {" --intrinsics k.json", "twinguard: perceive: --intrinsics applies to depth .png frames"},
      {" --crop 1:2,1:2", "twinguard: --crop expects XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX (six numbers, metres), got '1:2,1:2'"},
      {" --crop 0:1,0:1,3:2", "twinguard: --crop: z min 3 must be below z max 2"},
      {" --planes 2", "twinguard: perceive: --planes needs --remove-plane TOL"},
  };
  for (const auto& [extra, message] : bad) {
    r = twinguard("perceive " + room + " --out " + d.path("x") + extra);
    EXPECT_EQ(r.code, 2) << extra << "\n" << r.out;
    EXPECT_EQ(r.out.rfind(message, 0), 0u) << extra << "\n" << r.out;
  }
}

TEST(Command, TourInDynamicModeReturnsHome) {
  test::TempDir d;
  const Result r = twinguard("run " + tour() + " --quiet --out " + d.path("res"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string metrics = read(d.path("res/metrics.json"));
  EXPECT_NE(metrics.find("\"finished\": true"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\"mode\": \"dynamic\""), std::string::npos) << metrics;
}

// The cell with another arm: by name (robots/NAME.lua) or by URDF (tool, home and mount derived).
TEST(Command, AnyArmInTheCell) {
  test::TempDir d;
  Result r = twinguard("run " + tour() + " --set robot=ur10 --out " + d.path("ur10"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("dual_arm_tour: finished"), std::string::npos) << r.out;
  const JsonValue m = *read_json_file(d.path("ur10/metrics.json")).find("metrics");
  EXPECT_LT(m.find("left_home_error_m")->number(), 0.005);
  EXPECT_LT(m.find("right_home_error_m")->number(), 0.005);
  EXPECT_EQ(m.find("contact_samples")->number(), 0.0);
  // The self-collision tables of the run, one per arm.
  const JsonValue sc = read_json_file(d.path("ur10/self_collision.json"));
  ASSERT_EQ(sc.find("robots")->array().size(), 2u);
  EXPECT_NE(sc.find("robots")->array()[0].find("urdf")->string().find("robots/ur10.urdf"), std::string::npos);
  r = twinguard("run " + tour() + " --set robot=nope --quiet");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("robot 'nope': no robots/nope.json (arms with a table: iiwa14, ur10), and not a .urdf file"),
            std::string::npos)
      << r.out;
  r = twinguard("run " + tour() + " --set robot=/nonexistent/arm.urdf --quiet");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("file not found: /nonexistent/arm.urdf"), std::string::npos) << r.out;
}

// A three-joint arm whose joint 1 may go from -0.2 to 1.5 rad (type: replaced by the tests).
const char* const kAsymmetricArm = R"(<?xml version="1.0"?>
<robot name="planar3">
  <link name="base">
    <inertial><mass value="2"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><cylinder radius="0.06" length="0.1"/></geometry><origin xyz="0 0 0.05"/></collision>
  </link>
  <link name="l1">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.05 0.05 0.3"/></geometry><origin xyz="0 0 0.15"/></collision>
  </link>
  <link name="l2">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.3 0.04 0.04"/></geometry><origin xyz="0.15 0 0"/></collision>
  </link>
  <link name="l3">
    <inertial><mass value="0.5"/><inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.2 0.03 0.03"/></geometry><origin xyz="0.1 0 0"/></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="1.5" velocity="1.5" effort="100"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="1.5" effort="100"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="1.5" effort="100"/></joint>
</robot>
)";

// The right arm's tour is the left's mirrored: where joint 1's limits are not symmetric about 0
// the mirror image (-0.3) is clamped into them, said once, and the tour finishes (it timed out
// with the right arm pressed against its limit). A tour cut short by its timeout ends well but
// is flagged: finished false, the waypoints done, a warning in metrics.json and on the console.
TEST(Command, TourClampsAMirroredTourIntoTheLimits) {
  test::TempDir d;
  const std::string urdf = d.file("arm.urdf", kAsymmetricArm);
  Result r = twinguard("run " + tour() + " --set robot=" + urdf + " --set mode=kinematic --out " + d.path("t"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("dual_arm_tour: the right arm's mirrored tour leaves its joint limits (waypoint 1 joint 1: -0.300 "
                       "outside [-0.200, 1.500]); clamped into them"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("the left arm's tour leaves"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("dual_arm_tour: finished"), std::string::npos) << r.out;
  const JsonValue m = *read_json_file(d.path("t/metrics.json")).find("metrics");
  EXPECT_TRUE(m.find("finished")->boolean());
  EXPECT_TRUE(m.find("right_tour_clamped")->boolean());
  EXPECT_FALSE(m.find("left_tour_clamped")->boolean());
  EXPECT_LT(m.find("right_home_error_m")->number(), 0.005);
  EXPECT_EQ(m.find("warning"), nullptr);
  r = twinguard("run " + tour() + " --set robot=" + urdf + " --set mode=kinematic --set timeout=1 --out " + d.path("short"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("dual_arm_tour: warning: the tour did not finish within timeout = 1 s (the left arm completed 0 of 3 "
                       "waypoints, the right arm completed 0 of 3 waypoints)"),
            std::string::npos)
      << r.out;
  const JsonValue s = *read_json_file(d.path("short/metrics.json")).find("metrics");
  EXPECT_FALSE(s.find("finished")->boolean());
  EXPECT_EQ(s.find("right_waypoints_done")->number(), 0.0);
  ASSERT_NE(s.find("warning"), nullptr);
  EXPECT_NE(s.find("warning")->string().find("did not finish within timeout = 1 s"), std::string::npos);
}

// robot_check gives joint 1's motion in its own unit: m for a prismatic joint, rad otherwise.
TEST(Command, RobotCheckUsesEachJointsUnit) {
  test::TempDir d;
  std::string prismatic = kAsymmetricArm;
  const std::string revolute = "name=\"j1\" type=\"revolute\"";
  const std::size_t at = prismatic.find(revolute);
  ASSERT_NE(at, std::string::npos);
  prismatic.replace(at, revolute.size(), "name=\"j1\" type=\"prismatic\"");
  const std::string check = "run " + test::root_path("scripts/robot_check.lua") + " --set urdf=";
  Result r = twinguard(check + d.file("p.urdf", prismatic) + " --out " + d.path("p"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("joint 1 (prismatic) moved 0.2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" m (+"), std::string::npos) << r.out;
  const JsonValue m = *read_json_file(d.path("p/metrics.json")).find("metrics");
  ASSERT_NE(m.find("joint1_type"), nullptr);
  EXPECT_EQ(m.find("joint1_type")->string(), "prismatic");
  EXPECT_NE(m.find("joint1_moved_m"), nullptr);
  EXPECT_EQ(m.find("joint1_moved_rad"), nullptr);
  r = twinguard(check + d.file("r.urdf", kAsymmetricArm) + " --out " + d.path("r"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("joint 1 (revolute) moved 0.2"), std::string::npos) << r.out;
  const JsonValue rm = *read_json_file(d.path("r/metrics.json")).find("metrics");
  EXPECT_NE(rm.find("joint1_moved_rad"), nullptr);
}

// A command beyond the velocity limits is scaled down to them: the run says so at its end (the
// speed asked for was not commanded), and names every file it wrote, self_collision.json too.
TEST(Command, ClampedCommandsAreWarnedAbout) {
  test::TempDir d;
  const std::string scene = d.file("fast.lua", R"(
tg.physics { mode = "kinematic" }
tg.add_robot { name = "left", urdf = "robots/iiwa14.urdf" }
local sim = tg.compile():new_state()
for _ = 1, 3 do
  sim:command({ 100, 0, 0, 0, 0, 0, 0 })
  sim:step()
end
sim:command({ 0.1, 0, 0, 0, 0, 0, 0 })
sim:step()
)");
  const Result r = twinguard("run " + scene + " --out " + d.path("a"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("twinguard: warning: simulation 1: 3 commands beyond a joint's velocity limit, scaled down to it"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("(metrics.json, trace.csv, params.json, self_collision.json)"), std::string::npos) << r.out;
  // Within the limits: no warning.
  const std::string calm = d.file("calm.lua", "tg.physics { mode = 'kinematic' }\nlocal sim = tg.compile():new_state()\nsim:step()\n");
  const Result c = twinguard("run " + calm + " --out " + d.path("b"));
  ASSERT_EQ(c.code, 0) << c.out;
  EXPECT_EQ(c.out.find("warning"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("(metrics.json, trace.csv, params.json)\n"), std::string::npos) << c.out;
}

// A scene changes an arm's self-collision table from Lua, and takes back a run's own file.
TEST(Command, SelfCollisionTableFromTheScene) {
  test::TempDir d;
  const std::string scene = d.file("sc.lua", R"(
local file = tg.param("file", { default = "", doc = "a self_collision.json to use" })
tg.physics { mode = "kinematic" }
tg.add_robot { name = "left", urdf = "robots/iiwa14.urdf", ignore_pairs = { { "link_0", "link_6" } },
               collide_pairs = { { "left_link_5", "link_7" } }, self_collision = file ~= "" and file or nil }
local sim = tg.compile():new_state()
local seen = {}
for _, p in ipairs(sim:link_pair_distances()) do seen[#seen + 1] = p.link_a .. "/" .. p.link_b end
print("pairs: " .. table.concat(seen, " "))
)");
  Result r = twinguard("run " + scene + " --out " + d.path("a"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("left_link_5/left_link_7"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("left_link_0/left_link_6"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("left_link_0/left_link_5"), std::string::npos) << r.out;
  const std::string json = read(d.path("a/self_collision.json"));
  EXPECT_NE(json.find("\"reason\": \"scene\""), std::string::npos) << json;
  // The file back as the table: the same pairs.
  const Result again = twinguard("run " + scene + " --set file=" + d.path("a/self_collision.json") + " --out " + d.path("b"));
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_EQ(again.out.substr(again.out.find("pairs:"), again.out.find('\n', again.out.find("pairs:")) - again.out.find("pairs:")),
            r.out.substr(r.out.find("pairs:"), r.out.find('\n', r.out.find("pairs:")) - r.out.find("pairs:")));
  const std::string bad = d.file("bad.lua", "tg.add_robot { name = \"left\", urdf = \"robots/iiwa14.urdf\", ignore_pairs = { { \"link_0\" } } }\n");
  r = twinguard("run " + bad + " --quiet");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("tg.add_robot: ignore_pairs[1] must be a pair of link names {\"link_a\", \"link_b\"}"), std::string::npos)
      << r.out;
}

// The coexistence scene runs with each published arm of ../shared/data and our UR10: its
// figures come out, and Bullet does not push the arms about.
TEST(Command, CoexistenceWithEveryArm) {
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  std::vector<std::string> arms = {"ur10"};
  const std::string root = test::shared_data("");
  if (root.empty()) std::cout << "../shared/data is absent: only robots/ur10 is run\n";
  else
    for (const auto& a : test::kSharedRobots) arms.push_back(root + a.urdf);
  for (const std::string& arm : arms) {
    test::TempDir d;
    const Result r = twinguard("run " + test::root_path("scenes/coexistence.lua") + " --set robot=" + arm +
                                   " --set duration=4 --set compare=false --set video=false --set screens=0 --out " + d.path("co"),
                               "ASAN_OPTIONS=detect_leaks=0");
    ASSERT_EQ(r.code, 0) << arm << "\n" << r.out;
    EXPECT_NE(r.out.find("coexistence (GA optimized): nearest true distance"), std::string::npos) << r.out;
    const JsonValue m = *read_json_file(d.path("co/metrics.json")).find("metrics");
    // No physics fault (a joint beyond its limit by 10 %: links pushing each other). Whether
    // the rectangle over the table is in reach, and the joint ranges kept, depends on the arm
    // (the Panda's is not: limits_ok is false there, and the run says so).
    EXPECT_LE(m.find("max_joint_speed_ratio")->number(), 1.1) << arm;
    EXPECT_EQ(m.find("contacts")->number(), 0.0) << arm;
    EXPECT_TRUE(m.find("tracking_rms_left_outside_m")->is_number()) << arm;
    EXPECT_TRUE(m.find("limits_ok")->type() == JsonValue::Type::Bool) << arm;
  }
}

TEST(Command, VideoOfARun) {
  test::TempDir d;
  const std::string env = "ASAN_OPTIONS=detect_leaks=0";
  // 1 s at 1 kHz, a real-time 30 fps video: a frame every 33 steps.
  Result r = twinguard("run " + tour() + " --set mode=kinematic --set timeout=1 --video " + d.path("tour.mp4") + " --out " + d.path("o"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("video " + d.path("tour.mp4") + " (30 frames)"), std::string::npos) << r.out;
  EXPECT_GT(std::filesystem::file_size(d.path("tour.mp4")), 1000u);
  r = twinguard("run --set mode=kinematic --video", env);
  EXPECT_EQ(r.code, 2) << r.out;
}

// Budgets: a scene that loops, allocates without end or steps for ever is stopped with its
// reason in metrics.json and exit 1; a looping episode fails alone and its batch goes on.
TEST(Command, BudgetsStopRunawayScenes) {
  test::TempDir d;
  const std::string env = "ASAN_OPTIONS=detect_leaks=0";
  struct Case {
    std::string name, code, args, message;
  };
  const std::vector<Case> cases = {
      {"loop", "while true do end\n", "--time-limit 0.5", "time limit of 0.5 s reached (--time-limit)"},
      {"callback", "require('dual_arm').build{ mode = 'kinematic' }\nlocal sim = tg.compile():new_state()\n"
                   "sim:run(10, function(s) if s:time() > 0.1 then while true do end end end)\n",
       "--time-limit 1", "time limit of 1 s reached (--time-limit)"},
      {"steps", "require('dual_arm').build{ mode = 'kinematic' }\nlocal sim = tg.compile():new_state()\n"
                "tg.limits{ time = 0.3 }\nsim:step(50000000)\n",
       "", "time limit of 0.3 s reached (tg.limits)"},
      {"maxsteps", "require('dual_arm').build{ mode = 'kinematic' }\nlocal sim = tg.compile():new_state()\n"
                   "sim:step(math.maxinteger)\n",
       "", "s of simulated time; at most one day (86400 s) per call"},
      {"memory", "local t = {}\nfor i = 1, 1e9 do t[i] = string.rep('x', 100) .. i end\n", "--memory-limit 64",
       "the scene's Lua memory reached its limit of 64 MiB (--memory-limit, tg.limits)"},
      {"scene_memory", "tg.limits{ memory_mb = 32 }\nlocal t = {}\nfor i = 1, 1e9 do t[i] = {} end\n", "",
       "reached its limit of 32 MiB"},
  };
  for (const Case& c : cases) {
    const std::string scene = d.file(c.name + ".lua", c.code);
    const Result r = twinguard("run " + scene + " " + c.args + " --out " + d.path(c.name), env);
    EXPECT_EQ(r.code, 1) << c.name << "\n" << r.out;
    const JsonValue m = read_json_file(d.path(c.name + "/metrics.json"));
    EXPECT_EQ(m.find("status")->string(), "error") << c.name;
    EXPECT_NE(m.find("error")->string().find(c.message), std::string::npos) << c.name << ": " << m.find("error")->string();
  }
  // Bad budgets are usage errors.
  Result r = twinguard("run " + tour() + " --time-limit soon");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--time-limit expects seconds >= 0 (0: no limit), got 'soon'"), std::string::npos) << r.out;
  r = twinguard("run " + tour() + " --memory-limit -5");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--memory-limit expects MiB >= 1"), std::string::npos) << r.out;
  // Below 1 MiB (a heap no scene fits in; it used to abort while the libraries opened).
  r = twinguard("run " + tour() + " --memory-limit 0.01");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--memory-limit expects MiB >= 1 (0: no limit), got '0.01'"), std::string::npos) << r.out;
  // A limit the scene outgrows at once: its error, not an abort.
  r = twinguard("run " + test::root_path("scenes/step_pole.lua") + " --memory-limit 1 --out " + d.path("small"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("reached its limit of 1 MiB"), std::string::npos) << r.out;
  // In a batch the looping episode fails with its reason; the others are scored.
  const std::string batch = d.file("batch.lua", R"(
tg.param("a", { default = 0, min = 0, max = 1 })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p)
  if p.a > 0.5 then while true do end end
  return { f = p.a }
end)
if tg.tuning() then return end
local res = tg.evaluate({ { a = 0.2 }, { a = 0.9 }, { a = 0.4 } }, { threads = 2, timeout = 0.3 })
assert(res[1].f == 0.2 and res[3].f == 0.4, "the others were not scored")
assert(res[2].f == 0 and res[2].failure:find("episode timed out"), tostring(res[2].failure))
)");
  r = twinguard("run " + batch + " --out " + d.path("batch"), env);
  EXPECT_EQ(r.code, 0) << r.out;
  // The run's time limit passing while episodes run: they are cut short, not scored 0 and kept
  // as failures of their parameters, and the run ends with exit 1 and the reason.
  const std::string slow = d.file("slow.lua", R"(
tg.param("a", { default = 0.5, min = 0, max = 1, tune = true })
tg.param("b", { default = 0.5, min = 0, max = 1, tune = true })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p)
  local t0 = tg.wall_time()
  while tg.wall_time() - t0 < 0.6 do end
  return { f = 1 - (p.a - 0.3) ^ 2 - (p.b - 0.6) ^ 2 }
end)
)");
  r = twinguard("optimize " + slow + " --population 2 --generations 3 --threads 2 --time-limit 1 --out " + d.path("slow"), env);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("time limit of 1 s reached (--time-limit): the episodes it cut short were not scored"), std::string::npos)
      << r.out;
  const JsonValue sm = read_json_file(d.path("slow/metrics.json"));
  EXPECT_EQ(sm.find("status")->string(), "error");
  // Generation 0 (0.6 s) is complete and kept, without failures; the cut one is not in ga.csv.
  const std::string ga = read(d.path("slow/ga.csv"));
  std::istringstream lines(ga);
  std::string header, row;
  std::getline(lines, header);
  int generations = 0;
  while (std::getline(lines, row)) {
    ++generations;
    EXPECT_EQ(row.rfind("0,2,", 0), 0u) << "a generation with cut episodes was kept: " << row;
    std::vector<std::string> cells;
    std::istringstream cs(row);
    for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
    ASSERT_GT(cells.size(), 5u) << row;
    EXPECT_EQ(cells[5], "0") << "failures in " << row << " (header " << header << ")";
  }
  EXPECT_EQ(generations, 1) << ga;
}

// --sandbox confines a scene: no debug, io only to the console, no os.execute or C modules,
// files only under --out; os.exit still writes the outputs, with its status and exit code.
TEST(Command, SandboxConfinesTheScene) {
  test::TempDir d;
  const std::string scene = d.file("confined.lua", R"(local checks = {
  debug = debug == nil, dofile = dofile == nil, execute = os.execute == nil, popen = io.popen == nil, open = io.open == nil,
  loadlib = package.loadlib == nil, dump = string.dump == nil,
}
for k, v in pairs(checks) do assert(v, k .. " is still there") end
local f, why = load("\27Lua"); assert(f == nil and why:find("binary"), tostring(why))
assert(load("return 1 + 1")() == 2)
local ok, e = pcall(tg.write_file, "/tmp/escape.txt", "x")
assert(not ok and e:find("outside the output folder"), e)
ok, e = pcall(tg.plot, { file = "/tmp/p.png", series = { { x = { 1, 2 }, y = { 1, 2 } } } })
assert(not ok and e:find("tg.plot: '/tmp/p.png' is outside the output folder"), e)
ok, e = pcall(tg.write_file, tg.out_dir() .. "/../escape.txt", "x")
assert(not ok, "dot-dot escaped")
tg.write_file(tg.output("inside.txt"), "fine")
require("serialize").write(tg.output("ser.json"), "{}")
io.write("console ok\n")
os.exit(3)
)");
  Result r = twinguard("run " + scene + " --sandbox --out " + d.path("o"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("console ok"), std::string::npos) << r.out;
  const JsonValue m = read_json_file(d.path("o/metrics.json"));
  EXPECT_EQ(m.find("status")->string(), "error");
  EXPECT_NE(m.find("error")->string().find("the scene called os.exit(3)"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(d.path("o/inside.txt")));
  EXPECT_FALSE(std::filesystem::exists("/tmp/escape.txt"));
  // Without --sandbox the library is whole; os.exit(0) is a normal end.
  const std::string open = d.file("open.lua", "assert(io.open and debug and os.execute)\nos.exit(0)\n");
  r = twinguard("run " + open + " --out " + d.path("p"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read_json_file(d.path("p/metrics.json")).find("status")->string(), "ok");
  // An image the command line asks for still has to come after os.exit(0): drawn from the last
  // simulation, or an error when there was none (it ended with 0 and no PNG).
  r = twinguard("run " + open + " --screenshot " + d.path("none.png") + " --out " + d.path("p0"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--screenshot: the scene ran no simulation to draw"), std::string::npos) << r.out;
  const std::string stepped = d.file("stepped.lua", "require('dual_arm').build{ mode = 'kinematic' }\n"
                                                    "tg.compile():new_state():step(10)\nos.exit(0)\n");
  r = twinguard("run " + stepped + " --screenshot " + d.path("one.png") + " --out " + d.path("p1"), "ASAN_OPTIONS=detect_leaks=0");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("one.png")));
  // Tuning workers are always confined: an episode cannot lift its time limit with debug.sethook.
  const std::string batch = d.file("hook.lua", R"(
tg.param("a", { default = 0, min = 0, max = 1 })
tg.physics{ mode = "kinematic" }
tg.compile()
tg.episode(function(p)
  debug.sethook()
  while true do end
end)
if tg.tuning() then return end
local res = tg.evaluate({ { a = 0.2 } }, { timeout = 5 })
assert(res[1].f == 0 and res[1].failure:find("global 'debug'"), tostring(res[1].failure))
)");
  r = twinguard("run " + batch + " --out " + d.path("h"));
  EXPECT_EQ(r.code, 0) << r.out;
}

// A joint whose URDF limit is 0 has no limit here: every run says so.
TEST(Command, UnlimitedJointsAreAWarning) {
  test::TempDir d;
  const std::string urdf = d.file("free.urdf", R"(<?xml version="1.0"?>
<robot name="v">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="arm"><collision><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="0" effort="0"/></joint>
</robot>
)");
  const std::string scene = d.file("free.lua", "tg.add_robot{ name = 'a', urdf = '" + urdf + "' }\ntg.compile()\n");
  const Result r = twinguard("run " + scene + " --out " + d.path("o"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("twinguard: warning: robot 'a': joints whose URDF limit is 0 or missing, taken as unlimited: a_j "
                       "(velocity, effort)"),
            std::string::npos)
      << r.out;
}

// Output the command line asks for and cannot get: exit 2 before the run when the path cannot
// take it, exit 1 with the reason (and metrics.json saying so) when the scene drew nothing.
TEST(Command, OutputOptionsThatCannotBeHonouredAreErrors) {
  test::TempDir d;
  const std::string quiet = d.file("quiet.lua", "tg.metric(\"x\", 1)\n");
  const std::string tour_args = "run " + tour() + " --set mode=kinematic --set timeout=1 ";
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {tour_args + "--video " + d.path("tour.gif"), 2, "--video " + d.path("tour.gif") + ": the file must end in .mp4 or .avi"},
      {tour_args + "--video " + d.path("out.txt"), 2, "the file must end in .mp4 or .avi"},
      {tour_args + "--video /proc/x.mp4", 2, "--video /proc/x.mp4: the folder /proc takes no new files"},
      {tour_args + "--video " + d.path("o"), 2, "the file must end in .mp4 or .avi"},
      {tour_args + "--screenshot " + d.path("s.jpg"), 2, "--screenshot " + d.path("s.jpg") + ": the file must end in .png"},
      {tour_args + "--frames /proc/frames", 2, "--frames /proc/frames: cannot create the folder /proc/frames"},
      {"run " + quiet + " --video " + d.path("q.mp4"), 1,
       "--video " + d.path("q.mp4") + ": no frame was drawn (the scene stepped no simulation), so no video was written"},
      {"run " + quiet + " --frames " + d.path("qf"), 1, "--frames " + d.path("qf") + ": no frame was drawn"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const std::string out = d.path("c" + std::to_string(k++));
    const Result r = twinguard(c.args + " --out " + out, "ASAN_OPTIONS=detect_leaks=0");
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << "\n" << r.out;
    if (c.code == 1) {
      const JsonValue m = read_json_file(out + "/metrics.json");
      EXPECT_EQ(m.find("status")->string(), "error") << c.args;
    }
  }
  EXPECT_FALSE(std::filesystem::exists(d.path("q.mp4")));
}

TEST(Command, HumanDemoWritesScreenshotDepthImagesAndVideo) {
  test::TempDir d;
  const Result r = twinguard("run " + test::root_path("scenes/human_demo.lua") + " --set mode=kinematic --set duration=4.3 --out " + d.path("demo"),
                             "ASAN_OPTIONS=detect_leaks=0");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"screenshot.png", "depth_1.png", "depth_2.png", "depth_3.png", "camera_1.json", "human_demo.mp4"})
    EXPECT_TRUE(std::filesystem::exists(d.path(std::string("demo/") + f))) << f;
  const std::string metrics = read(d.path("demo/metrics.json"));
  // The worker is seen by the side cameras while reaching, and never touches an arm.
  for (const char* key : {"\"human_pixels_camera_2\": ", "\"human_pixels_camera_3\": ", "\"min_human_distance_m\": "}) {
    const std::size_t at = metrics.find(key);
    ASSERT_NE(at, std::string::npos) << key << metrics;
    EXPECT_GT(std::stod(metrics.substr(at + std::strlen(key))), 0.0) << key;
  }
}

TEST(Command, Fig8ObjectsBecomeThreeVolumes) {
  test::TempDir d;
  const Result r = twinguard("run " + test::root_path("scenes/fig8_volumes.lua") + " --out " + d.path("f8"),
                             "ASAN_OPTIONS=detect_leaks=0");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(read(d.path("f8/metrics.json")).find("\"clusters\": 3"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(d.path("f8/fig8_side.png")));
  EXPECT_TRUE(std::filesystem::exists(d.path("f8/fig8_top.png")));
}

}  // namespace
}  // namespace tg::app

namespace tg::app {
namespace {

// The default scene, coexistence (paper 4.5), shortened: the worker comes, holds a hand in the
// left arm's path for 1.5 s and leaves; the whole chain runs every step and the controller sees
// only perceived volumes. The acceptance figures: no contact, back on the trajectory, limits kept.
TEST(Command, CoexistenceShortRunMeetsTheAcceptance) {
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  test::TempDir d;
  const Result r = twinguard("run --set duration=13 --set hold=1.5 --set compare=false --set video=false --set screens=2 --out " +
                                 d.path("co"),
                             "ASAN_OPTIONS=detect_leaks=0");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("coexistence (GA optimized): nearest true distance"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("report in " + d.path("co") + "/report.md"), std::string::npos) << r.out;
  const JsonValue m = *read_json_file(d.path("co/metrics.json")).find("metrics");
  const double d_true = m.find("min_true_distance_m")->number(), d_perc = m.find("min_perceived_distance_m")->number();
  EXPECT_GT(d_true, 0.0) << "a link touched the worker";
  EXPECT_LT(d_true, 0.5) << "the worker should come close to the arm";
  EXPECT_LT(d_perc, 0.5) << "the perceived worker should come within the avoidance zone";
  EXPECT_TRUE(m.find("perception_conservative")->boolean()) << "perceived farther than true by "
                                                            << m.find("perception_excess_max_m")->number();
  EXPECT_EQ(m.find("perception_blind_s")->number(), 0.0);
  EXPECT_TRUE(m.find("limits_ok")->boolean());
  EXPECT_LE(m.find("max_joint_speed_ratio")->number(), 1.0);
  EXPECT_GT(m.find("avoidance_time_s")->number(), 0.2);
  EXPECT_GE(m.find("recurrence")->number(), 1.0);
  ASSERT_TRUE(m.find("return_time_s")->is_number()) << "the avoidance was still on at the end";
  EXPECT_LT(m.find("return_time_s")->number(), 5.0);
  EXPECT_GT(m.find("real_time_factor")->number(), 0.0);
  EXPECT_EQ(m.find("perception_total_ms")->array().size(), 3u);  // mean, std, worst
  EXPECT_GT(m.find("camera_frames")->number(), 13 * 30 - 2);
  for (const char* f : {"co/report.md", "co/trace.csv", "co/plots/fig14b_x.png", "co/plots/fig14b_y.png", "co/plots/distances.png",
                        "co/plots/timings.png", "co/screens/screen_01.png", "co/screens/screen_02.png"})
    EXPECT_TRUE(std::filesystem::exists(d.path(f))) << f;
  const std::string trace = read(d.path("co/trace.csv"));
  EXPECT_NE(trace.substr(0, 400).find("perceived_distance"), std::string::npos);
  // One row per time, every column in it (the safety layer's columns were once a second block
  // of rows whose times started again).
  {
    std::istringstream in(trace);
    std::string line;
    std::getline(in, line);
    EXPECT_NE(line.find("ssm_scale_left"), std::string::npos) << line;
    double last = -1.0;
    int rows = 0;
    while (std::getline(in, line)) {
      const double t = std::stod(line.substr(0, line.find(',')));
      EXPECT_GT(t, last) << "row " << rows << ": " << line;
      if (!(t > last)) break;
      last = t;
      ++rows;
      EXPECT_NE(line.back(), ',') << "a row without the safety columns: " << line;
    }
    EXPECT_GT(rows, 100);
  }
  const std::string report = read(d.path("co/report.md"));
  EXPECT_NE(report.find("No link touched a person."), std::string::npos) << report;
}

// `--screenshot` draws every shipped scene, including the default one, whose episodes close
// their simulations: the last one closed is drawn at its final state.
TEST(Command, ScreenshotOfEveryShippedScene) {
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  test::TempDir d;
  const std::vector<std::pair<std::string, std::string>> scenes = {
      {"coexistence", "--set duration=2 --set compare=false --set video=false --set screens=0"},
      {"dual_arm_tour", "--set timeout=1"},
      {"circle_avoid", "--set duration=1"},
      {"step_pole", "--set duration=1"},
      {"human_demo", "--set duration=1 --set video=false"},
      {"human_perf", "--set duration=1"},
      {"fig8_volumes", ""},
      {"record_frames", ""}};
  for (const auto& [scene, sets] : scenes) {
    const std::string png = d.path(scene + ".png");
    const Result r = twinguard("run " + test::root_path("scenes/" + scene + ".lua") + " " + sets + " --screenshot " + png +
                                   " --out " + d.path(scene),
                               "ASAN_OPTIONS=detect_leaks=0");
    EXPECT_EQ(r.code, 0) << scene << ": " << r.out;
    report::RgbImage img;
    EXPECT_NO_THROW(img = report::read_png_rgb(png)) << scene;
    EXPECT_EQ(img.width, 960) << scene;
    EXPECT_EQ(img.height, 720) << scene;
  }
}

// Shipped scenes at the edges of their parameters end well and say what did not happen: a
// blind coexistence run (no frame set to time), one that ends before the worker sets off or
// the first screenshot, a human_perf run that never perceives the human, a human_demo run
// that ends before the reach.
TEST(Command, ShippedScenesSayWhatDidNotHappen) {
  test::TempDir d;
  const std::string env = "ASAN_OPTIONS=detect_leaks=0";  // Mesa's allocations (see tests/CMakeLists.txt)
  const std::string co = "run " + test::root_path("scenes/coexistence.lua") + " --set duration=2 --set compare=false --set video=false";
  Result r = twinguard(co + " --set blind=true --out " + d.path("blind"), env);
  EXPECT_EQ(r.code, 0) << r.out;
  std::string report = read(d.path("blind/report.md"));
  EXPECT_EQ(report.find("timings.png"), std::string::npos) << report;
  r = twinguard(co + " --set screens=3 --set blind_twin=false --out " + d.path("early"), env);
  EXPECT_EQ(r.code, 0) << r.out;
  report = read(d.path("early/report.md"));
  for (const char* text : {"(not walked: the run ended at 2.0 s, before the worker's start at 3.0 s)",
                           "The run ended at 2.0 s, before the worker was to set off (3.0 s)",
                           "No person was in the cell during the run, so there is no nearest distance to a person",
                           "no screenshots: the first is taken at 2.0 s, after this run's end"})
    EXPECT_NE(report.find(text), std::string::npos) << text << "\n" << report;
  for (const char* wrong : {"inf cm", "nan s", "measured peak", "screen_01.png"})
    EXPECT_EQ(report.find(wrong), std::string::npos) << wrong << "\n" << report;
  EXPECT_FALSE(std::filesystem::exists(d.path("early/screens")));
  // The avoidance never switched on, so it never switched off: no time (null), not 0 s.
  EXPECT_EQ(read_json_file(d.path("early/metrics.json")).find("metrics")->find("avoidance_off_at_s")->type(),
            JsonValue::Type::Null);
  r = twinguard(co + " --set humans=0 --set screens=0 --out " + d.path("nobody"), env);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(read(d.path("nobody/report.md")).find("0 person(s): nobody in the cell."), std::string::npos);
  r = twinguard("run " + test::root_path("scenes/human_perf.lua") + " --set duration=1 --set tolerance=0.01 --out " + d.path("perf"), env);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("The human was perceived in no frame set: there is no distance error to measure."), std::string::npos)
      << r.out;
  const JsonValue table = read_json_file(d.path("perf/table1.json"));  // JSON, no -inf
  ASSERT_NE(table.find("distance_error_m"), nullptr);
  EXPECT_EQ(table.find("distance_error_m")->find("max_over")->type(), JsonValue::Type::Null);
  EXPECT_EQ(table.find("distance_error_m")->find("frames")->number(), 0.0);
  r = twinguard("run " + test::root_path("scenes/human_demo.lua") + " --set duration=1 --set video=false --out " + d.path("demo"),
                "ASAN_OPTIONS=detect_leaks=0");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("before the reach"), std::string::npos) << r.out;
  for (const char* f : {"screenshot.png", "depth_1.png", "color_3.png", "camera_2.json"})
    EXPECT_TRUE(std::filesystem::exists(d.path(std::string("demo/") + f))) << f;
  // A --set of a parameter the scene does not declare is a bad command line: one line, exit 2.
  r = twinguard("run " + test::root_path("scenes/step_pole.lua") + " --set sped=1 --out " + d.path("typo"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_EQ(r.out.find("stack traceback"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--set sped=1: the scene declares no parameter 'sped' before tg.compile(); it declares: params_file,"),
            std::string::npos)
      << r.out;
  // A step too late to settle is not reported as settling at once.
  r = twinguard("run " + test::root_path("scenes/step_pole.lua") + " --set duration=1 --set t_step=0.9 --out " + d.path("pole"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("not settled by the run's end (0.099 s after the step)"), std::string::npos) << r.out;
}

// report.md names the avoidance method and lists the parameters it reads: the field kp_a, d0_a
// and ybar_a; the dampers d0_a, ds and xi (not kp_a or ybar_a), and, among what is not
// modelled, that their constraint takes the obstacle as still.
TEST(Command, CoexistenceReportNamesTheAvoidanceMethod) {
  test::TempDir d;
  const std::string env = "ASAN_OPTIONS=detect_leaks=0";  // Mesa's allocations (see tests/CMakeLists.txt)
  const std::string co = "run " + test::root_path("scenes/coexistence.lua") +
                         " --set duration=2 --set compare=false --set video=false --set screens=0 --set blind_twin=false";
  Result r = twinguard(co + " --out " + d.path("field"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  std::string report = read(d.path("field/report.md"));
  EXPECT_NE(report.find("avoidance by the paper's potential field (Eq. 2-4): kp_a "), std::string::npos) << report;
  EXPECT_NE(report.find(", ybar_a "), std::string::npos) << report;
  EXPECT_EQ(report.find(", ds "), std::string::npos) << report;
  EXPECT_EQ(report.find("the obstacle as still"), std::string::npos) << report;
  r = twinguard(co + " --set avoidance=damper --set ds=0.04 --set xi=0.3 --out " + d.path("damper"), env);
  ASSERT_EQ(r.code, 0) << r.out;
  report = read(d.path("damper/report.md"));
  EXPECT_NE(report.find("avoidance by velocity dampers, hard constraints of a QP (docs/controller.md): d0_a "), std::string::npos)
      << report;
  EXPECT_NE(report.find(", ds 0.040, xi 0.300)."), std::string::npos) << report;
  EXPECT_EQ(report.find("kp_a"), std::string::npos) << report;
  EXPECT_EQ(report.find("ybar_a"), std::string::npos) << report;
  EXPECT_NE(report.find("The velocity damper constraint takes the obstacle as still"), std::string::npos) << report;
  const JsonValue m = *read_json_file(d.path("damper/metrics.json")).find("metrics");
  EXPECT_EQ(m.find("avoidance")->string(), "damper");
  EXPECT_EQ(m.find("param_ds")->number(), 0.04);
  EXPECT_EQ(m.find("param_xi")->number(), 0.3);
}

TEST(Command, CoexistenceBadParameters) {
  test::TempDir d;
  Result r = twinguard("run --set humans=5 --out " + d.path("x"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("parameter 'humans'"), std::string::npos) << r.out;
  r = twinguard("run --set params_file=" + d.file("bad.json", "{\"parameters\": {\"kp_s\": 1}}") + " --out " + d.path("y"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("parameters.w_s is missing or not a number"), std::string::npos) << r.out;
  r = twinguard("run --set params_file=" + d.path("none.json") + " --out " + d.path("z"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("none.json: cannot open"), std::string::npos) << r.out;
  // A name the file should not hold (a misspelling) and a value out of range: errors naming the
  // file (the misspelt kp_A was ignored, the run went on with the set's kp_a).
  const std::string nine = R"("kp_s": 1, "w_s": 1, "ybar_s": 0.2, "kp_k": 2, "w_k": 1, "ybar_k": 0.2, "kp_a": 0.1, "d0_a": 0.5, "ybar_a": 0.5)";
  r = twinguard("run --set params_file=" + d.file("typo.json", "{\"parameters\": {" + nine + R"(, "kp_A": 0.3}})") + " --out " + d.path("t"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("typo.json: parameters.kp_A is not a parameter this scene reads from a file; it reads: d0_a, ds, kp_a,"),
            std::string::npos)
      << r.out;
  r = twinguard("run --set params_file=" + d.file("far.json", R"({"parameters": {"kp_s": 9, "w_s": 1}})") + " --out " + d.path("f"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("far.json: parameters.kp_s = 9 is outside the parameter's range [0.001, 5]"), std::string::npos) << r.out;
}

// step_pole takes the dampers' ds and xi from a parameter file too (a best.json of
// --set avoidance=damper held them, and they were dropped).
TEST(Command, StepPoleParamsFileGivesTheDampers) {
  test::TempDir d;
  const std::string file = d.file("best.json", R"({"parameters": {"kp_a": 0.2, "ds": 0.08, "xi": 0.7}})");
  Result r = twinguard("run " + test::root_path("scenes/step_pole.lua") + " --set duration=1 --set avoidance=damper --set params_file=" +
                       file + " --out " + d.path("o"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string params = read(d.path("o/params.json"));
  for (const char* v : {"\"ds\": {\n    \"value\": 0.08,", "\"xi\": {\n    \"value\": 0.7,", "\"kp_a\": {\n    \"value\": 0.2,"})
    EXPECT_NE(params.find(v), std::string::npos) << v << "\n" << params;
  r = twinguard("run " + test::root_path("scenes/step_pole.lua") + " --set params_file=" +
                d.file("list.json", R"({"parameters": [1, 2]})") + " --out " + d.path("l"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("list.json: 'parameters' must be an object of names, not a list"), std::string::npos) << r.out;
  // A null (a NaN as JSON writers write it) is not a name left out: the default was used.
  r = twinguard("run " + test::root_path("scenes/step_pole.lua") + " --set params_file=" +
                d.file("null.json", R"({"parameters": {"kp_a": null}})") + " --out " + d.path("n"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("null.json: parameters.kp_a is not a finite number (it is null)"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace tg::app
