#include <gtest/gtest.h>

#include <algorithm>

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
  // An empty path (an unset shell variable) is not the default folder.
  EXPECT_EQ(usage_error({"run", "--out", ""}), "--out: needs a path, not an empty one");
  EXPECT_EQ(usage_error({"optimize", "s.lua", "--out", ""}), "--out: needs a path, not an empty one");
  EXPECT_EQ(usage_error({"run", "--video", ""}), "--video: needs a path, not an empty one");
}

TEST(Cli, EveryCommandRejectsUnknownOptions) {
  for (const char* command : {"run", "optimize", "sweep", "repl", "plot", "perceive"})
    EXPECT_EQ(usage_error({command, "x.lua", "--frobnicate"}), "unknown option '--frobnicate' (see twinguard --help)") << command;
  EXPECT_EQ(usage_error({"run", "--bogus=3"}), "unknown option '--bogus=3' (see twinguard --help)");
  EXPECT_EQ(usage_error({"run", "-x"}), "unknown option '-x' (see twinguard --help)");
  // Options of one command are unknown to the others.
  EXPECT_EQ(usage_error({"optimize", "x.lua", "--video", "v.mp4"}), "unknown option '--video' (see twinguard --help)");
  EXPECT_EQ(usage_error({"repl", "x.lua", "--set", "a=1"}), "unknown option '--set' (see twinguard --help)");
  EXPECT_EQ(usage_error({"run", "--version"}), "unknown option '--version' (see twinguard --help)");
}

TEST(Cli, SetWithEqualsSignOnEveryCommandThatTakesIt) {
  const Command run = parse_command_line({"run", "--set=a=1", "--set", "b=2"});
  EXPECT_EQ(run.sets, (std::vector<std::string>{"a=1", "b=2"}));
  const Command opt = parse_command_line({"optimize", "s.lua", "--set=duration=1", "--generations=3"});
  EXPECT_EQ(opt.kind, Command::Kind::Optimize);
  EXPECT_EQ(opt.sets, (std::vector<std::string>{"duration=1"}));
  EXPECT_EQ(opt.generations, 3);
  const Command sweep = parse_command_line({"sweep", "s.lua", "--grid=a=0:1:3", "--set=b=x", "--out=o"});
  EXPECT_EQ(sweep.sets, (std::vector<std::string>{"b=x"}));
  ASSERT_EQ(sweep.grids.size(), 1u);
  EXPECT_EQ(sweep.out_dir, "o");
  const Command perceive = parse_command_line({"perceive", "f.png", "--out", "o", "--set=voxel=0", "--set", "tolerance=0.1"});
  EXPECT_EQ(perceive.sets, (std::vector<std::string>{"voxel=0", "tolerance=0.1"}));
  EXPECT_EQ(usage_error({"optimize", "s.lua", "--set=novalue"}), "--set novalue: expected NAME=VALUE");
  EXPECT_EQ(usage_error({"perceive", "f.png", "--out", "o", "--set", "=1"}), "--set =1: expected NAME=VALUE");
}

TEST(Cli, OptimizeSweepAndPerceiveOptions) {
  const Command o = parse_command_line({"optimize", "s.lua", "--generations", "2", "--population", "6", "--threads", "3",
                                        "--seed", "7", "--resume", "--out", "ga"});
  EXPECT_EQ(o.generations, 2);
  EXPECT_EQ(o.population, 6);
  EXPECT_EQ(o.threads, 3);
  EXPECT_EQ(o.seed, 7u);
  EXPECT_TRUE(o.resume);
  const Command s = parse_command_line({"sweep", "s.lua", "--grid", "kp=0.001:2:9", "--grid", "d0=0.05:1:4", "--log", "kp",
                                        "--random", "5", "--out", "o"});
  ASSERT_EQ(s.grids.size(), 2u);
  EXPECT_EQ(s.grids[0].name, "kp");
  EXPECT_EQ(s.grids[0].lo, 0.001);
  EXPECT_EQ(s.grids[0].hi, 2.0);
  EXPECT_EQ(s.grids[0].n, 9);
  EXPECT_TRUE(s.grids[0].log);
  EXPECT_FALSE(s.grids[1].log);
  EXPECT_EQ(s.random, 5);
  const Command p = parse_command_line({"perceive", "a.png", "b.png", "--out", "o", "--cameras", "2", "--depth-scale", "5000",
                                        "--background", "bg1.png", "--background=bg2.png", "--independent", "-q"});
  EXPECT_EQ(p.inputs, (std::vector<std::string>{"a.png", "b.png"}));
  EXPECT_EQ(p.background, (std::vector<std::string>{"bg1.png", "bg2.png"}));
  EXPECT_EQ(p.cameras, 2);
  EXPECT_EQ(p.depth_scale, 5000.0);
  EXPECT_TRUE(p.independent);
  EXPECT_TRUE(p.quiet);
  const Command plot = parse_command_line({"plot", "t.csv", "--x", "time", "--y", "a,b", "--right=c", "--out", "t.png", "--markers"});
  EXPECT_EQ(plot.y_columns, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(plot.right_columns, (std::vector<std::string>{"c"}));
  EXPECT_TRUE(plot.markers);
  const Command r = parse_command_line({"run", "--frames", "f"});
  EXPECT_EQ(r.every, 100);  // the default with --frames
}

// Recorded clouds: the crop box, plane removal and top view, and the options that do not apply.
TEST(Cli, PerceiveCropPlanesAndTopView) {
  const Command p = parse_command_line({"perceive", "a.pcd", "--out", "o", "--crop", "-1:1,-2:2.5,0:3.5", "--crop-frame", "world",
                                        "--remove-plane", "0.02", "--planes", "2", "--plane-min-points", "500", "--top-view", "cloud"});
  ASSERT_TRUE(p.crop);
  EXPECT_EQ(p.crop->lo, Vec3(-1, -2, 0));
  EXPECT_EQ(p.crop->hi, Vec3(1, 2.5, 3.5));
  EXPECT_EQ(p.crop_frame, recorded::Frame::World);
  EXPECT_EQ(p.top_view, recorded::Frame::Cloud);
  EXPECT_EQ(p.plane_tolerance, 0.02);
  EXPECT_EQ(p.planes, 2);
  EXPECT_EQ(p.plane_min_points, 500);
  const recorded::PerceiveOptions o = perceive_options(p);
  EXPECT_EQ(o.crop->hi, Vec3(1, 2.5, 3.5));
  EXPECT_EQ(o.plane_min_points, 500);
  EXPECT_FALSE(parse_command_line({"perceive", "a.pcd", "--out", "o"}).crop_frame) << "the default frame is left to perceive";
  EXPECT_TRUE(parse_command_line({"perceive", "a.pcd", "--out", "o", "--crop=-1:1,-1:1,-1:1"}).crop);
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"--crop", "1:2,3:4"}, "--crop expects XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX (six numbers, metres), got '1:2,3:4'"},
      {{"--crop", "0:1,0:1,0:1,"}, "--crop expects XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX (six numbers, metres), got '0:1,0:1,0:1,'"},
      {{"--crop", "0:1,0:1,0:nan"}, "--crop expects XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX (six numbers, metres), got '0:1,0:1,0:nan'"},
      {{"--crop", "0:1,0:1,0-1"}, "--crop expects XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX (six numbers, metres), got '0:1,0:1,0-1'"},
      {{"--crop", "0:1,2:1,0:1"}, "--crop: y min 2 must be below y max 1"},
      {{"--crop", "0:1,0:1,1:1"}, "--crop: z min 1 must be below z max 1"},
      {{"--crop-frame", "sky"}, "--crop-frame must be cloud or world, got 'sky'"},
      {{"--crop-frame", "world"}, "perceive: --crop-frame needs --crop (the box it is the frame of)"},
      {{"--remove-plane", "abc"}, "--remove-plane expects a distance in metres (e.g. 0.02), got 'abc'"},
      {{"--remove-plane", "0"}, "perceive: --remove-plane is the planes' inlier distance, in (0, 1] m (e.g. 0.02), got 0"},
      {{"--planes", "2"}, "perceive: --planes needs --remove-plane TOL"},
      {{"--remove-plane", "0.02", "--planes", "x"}, "--planes expects an integer, got 'x'"},
      {{"--remove-plane", "0.02", "--planes", "0"}, "perceive: --planes must be 1..20, got 0"},
      {{"--plane-min-points", "100"}, "perceive: --plane-min-points needs --remove-plane TOL"},
      {{"--top-view", "up"}, "--top-view must be cloud or world, got 'up'"},
      {{"--background", "bg.png"}, "perceive: --background applies to depth .png frames, and every input is a .pcd cloud (a cloud "
                                   "has no background subtraction: --crop and --remove-plane take the room out of it)"},
      {{"--intrinsics", "k.json"}, "perceive: --intrinsics applies to depth .png frames, and every input is a .pcd cloud"},
      {{"--depth-scale", "5000"}, "perceive: --depth-scale applies to depth .png frames, and every input is a .pcd cloud"},
      {{"--trajectory", "t.log"}, "perceive: --trajectory applies to depth .png frames, and every input is a .pcd cloud (a cloud's "
                                  "pose is its VIEWPOINT)"},
      {{"--cameras", "2"}, "a.pcd: a frame set of 2 cameras takes depth .png files only"},
      // Parameters the run would not use: an error, not a silent no-op.
      {{"--set", "bg_threshold=0.5"}, "perceive: --set bg_threshold applies to background subtraction, and no --background is "
                                      "given (a cloud has none)"},
      {{"--set", "self_margin=0.1"}, "perceive: --set self_margin belongs to the robot self-filter, and recorded data has no "
                                     "robot to filter"},
      {{"--independent", "--set", "match_distance=5"}, "perceive: --set match_distance belongs to the tracker, and "
                                                       "--independent frames are not tracked"},
  };
  for (const auto& [extra, message] : bad) {
    std::vector<std::string> args = {"perceive", "a.pcd", "--out", "o"};
    args.insert(args.end(), extra.begin(), extra.end());
    EXPECT_EQ(usage_error(args), message) << extra[0];
  }
  // With a background, its thresholds apply; without --independent, the tracker's parameters do.
  EXPECT_EQ(parse_command_line({"perceive", "f.png", "--background", "b.png", "--out", "o", "--set", "bg_threshold=0.05",
                                "--set", "match_distance=0.3"})
                .sets.size(),
            2u);
  EXPECT_EQ(usage_error({"perceive", "f.png", "--out", "o", "--top-view", "world"}),
            "perceive: --top-view applies to .pcd clouds (a depth frame's overlay is its camera's image)");
  EXPECT_EQ(usage_error({"perceive", "a.png", "b.png", "--out", "o", "--cameras", "2", "--crop", "0:1,0:1,0:1"}),
            "perceive: a crop box in the cloud frame needs one camera (each of a frame set of 2 has its own frame): give "
            "--crop-frame world");
  // Depth frames take them all; a mix of frames and clouds takes the depth frames' options.
  EXPECT_EQ(usage_error({"perceive", "f.png", "--out", "o", "--crop", "0:1,0:1,0:1", "--remove-plane", "0.02", "--background", "b.png",
                         "--intrinsics", "k.json", "--depth-scale", "5000", "--trajectory", "t.log"}),
            "");
  EXPECT_EQ(usage_error({"perceive", "f.png", "a.pcd", "--out", "o", "--background", "b.png", "--top-view", "world"}), "");
}

TEST(Cli, NumbersGoThroughOneParserWithTheOldMessages) {
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=0:1:2", "--grid", "a=0:2:3", "--out", "o"}),
            "--grid a is given twice (one --grid per parameter: its points are LOW:HIGH:N)");
  EXPECT_EQ(usage_error({"run", "--time-limit", "-1"}), "--time-limit expects seconds >= 0 (0: no limit), got '-1'");
  EXPECT_EQ(usage_error({"optimize", "s.lua", "--memory-limit", "lots"}), "--memory-limit expects MiB >= 1 (0: no limit), got 'lots'");
  EXPECT_EQ(usage_error({"run", "--seed", "x"}), "--seed expects a non-negative integer, got 'x'");
  EXPECT_EQ(usage_error({"run", "--seed=1.5"}), "--seed expects a non-negative integer, got '1.5'");
  EXPECT_EQ(usage_error({"run", "--frames", "f", "--every", "0"}), "--every expects an integer from 1 to 100000000, got '0'");
  EXPECT_EQ(usage_error({"optimize", "s.lua", "--generations", "ten"}), "--generations expects an integer from 0 to 100000, got 'ten'");
  EXPECT_EQ(usage_error({"optimize", "s.lua", "--threads", "0"}), "--threads expects an integer from 1 to 256, got '0'");
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=0:1:3", "--random", "-1", "--out", "o"}),
            "--random expects an integer from 1 to 1000000, got '-1'");
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=0:1:2.5", "--out", "o"}),
            "--grid a=0:1:2.5: expected NAME=LOW:HIGH:N (N points from LOW to HIGH)");
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=0:inf:2", "--out", "o"}),
            "--grid a=0:inf:2: expected NAME=LOW:HIGH:N (N points from LOW to HIGH)");
  // One point spans nothing, and N points of one value repeat one episode.
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=0.5:2:1", "--out", "o"}),
            "--grid a=0.5:2:1: one point (N = 1) cannot span 0.5:2; give LOW:LOW:1 for one value, or N >= 2");
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=1:1:3", "--out", "o"}),
            "--grid a=1:1:3: LOW = HIGH is one value, so N must be 1 (N points of it would run the same episode)");
  EXPECT_EQ(parse_command_line({"sweep", "s.lua", "--grid", "a=1:1:1", "--out", "o"}).grids.at(0).n, 1);
  // perceive's ranges are recorded::validate's, in the words tg.perceive uses too.
  EXPECT_EQ(usage_error({"perceive", "f.png", "--out", "o", "--cameras", "17"}), "perceive: cameras must be 1..16, got 17");
  EXPECT_EQ(usage_error({"perceive", "f.png", "--out", "o", "--cameras", "two"}), "--cameras expects an integer, got 'two'");
  EXPECT_EQ(usage_error({"perceive", "f.png", "--out", "o", "--depth-scale", "-1"}),
            "perceive: depth_scale must be a number > 0 (units per metre, 1000 for millimetres), got -1");
  EXPECT_EQ(usage_error({"perceive", "f.png", "--out", "o", "--depth-scale", "mm"}), "--depth-scale expects a number, got 'mm'");
  EXPECT_EQ(parse_number<double>("2.5e-3"), 2.5e-3);
  EXPECT_EQ(parse_number<int>("-7"), -7);
  EXPECT_EQ(parse_number<std::uint64_t>("18446744073709551615"), 18446744073709551615ull);
  for (const char* bad : {"", " 1", "1 ", "+1", "1x", "nan", "inf", "1e999"}) EXPECT_FALSE(parse_number<double>(bad)) << bad;
  EXPECT_FALSE(parse_number<int>("1.0"));
  EXPECT_FALSE(parse_number<std::uint64_t>("-1"));
}

TEST(Cli, MissingValuesAndRequirements) {
  EXPECT_EQ(usage_error({"run", "--out"}), "--out needs a value");
  EXPECT_EQ(usage_error({"run", "--set"}), "--set needs a value");
  EXPECT_EQ(usage_error({"plot", "t.csv", "--x"}), "--x needs a value");
  EXPECT_EQ(usage_error({"optimize"}), "optimize needs a scene (e.g. scenes/step_pole.lua)");
  EXPECT_EQ(usage_error({"optimize", "s.lua", "--resume"}), "--resume needs the --out folder of the run to continue");
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--out", "o"}), "sweep needs at least one --grid NAME=LOW:HIGH:N");
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=0:1:3"}), "sweep needs --out DIR");
  EXPECT_EQ(usage_error({"sweep", "s.lua", "--grid", "a=0:1:3", "--log", "b", "--out", "o"}), "--log b: no --grid for that parameter");
  EXPECT_EQ(usage_error({"plot", "t.csv", "--x", "t", "--out", "t.png"}), "plot needs --y COLUMN[,COLUMN...]");
  EXPECT_EQ(usage_error({"plot", "t.csv", "--x", "t", "--y", "a"}), "plot needs --out FILE.png");
  EXPECT_EQ(usage_error({"plot", "a.csv", "b.csv"}), "unexpected argument 'b.csv' (one table per plot)");
  EXPECT_EQ(usage_error({"perceive", "--out", "o"}), "perceive needs recorded frames (depth .png or .pcd files)");
  EXPECT_EQ(usage_error({"run", "--every", "5"}), "--every needs --frames DIR");
  EXPECT_EQ(usage_error({"repl", "a.lua", "b.lua"}), "unexpected argument 'b.lua' (one scene)");
}

TEST(Cli, HelpIsGeneratedFromTheOptionTables) {
  EXPECT_EQ(parse_command_line({"run", "--help"}).help_topic, "run");
  EXPECT_EQ(parse_command_line({"perceive", "-h"}).help_topic, "perceive");
  EXPECT_EQ(parse_command_line({"help", "sweep"}).help_topic, "sweep");
  EXPECT_EQ(parse_command_line({"--help"}).help_topic, "");
  const std::string all = usage_text();
  for (const char* line : {"  twinguard run [SCENE.lua] [--set NAME=VALUE ...] [--seed N] [--out DIR] [--quiet]",
                           "  twinguard optimize SCENE.lua [--generations N]", "  twinguard sweep SCENE.lua --grid NAME=LOW:HIGH:N ...",
                           "  twinguard repl [SCENE.lua]\n", "  twinguard plot TABLE.csv --x COLUMN --y COLUMN[,COLUMN...] --out FILE.png",
                           "  twinguard perceive FRAME.png|CLOUD.pcd ... --out DIR", "Exit status: 0 success"})
    EXPECT_NE(all.find(line), std::string::npos) << line << "\n" << all;
  const std::string run = usage_text("run");
  EXPECT_EQ(run.rfind("twinguard run - ", 0), 0u) << run;
  for (const char* option : {"--screenshot FILE.png", "--frames DIR", "--every N", "--video FILE.mp4", "-q,--quiet", "--set NAME=VALUE"})
    EXPECT_NE(run.find(option), std::string::npos) << option << "\n" << run;
  EXPECT_EQ(run.find("--generations"), std::string::npos) << run;
  std::size_t longest = 0, start = 0;
  while (start < run.size()) {
    const std::size_t end = std::min(run.find('\n', start), run.size());
    longest = std::max(longest, end - start);
    start = end + 1;
  }
  EXPECT_LE(longest, 100u) << run;
  EXPECT_NE(usage_text("optimize").find("--generations N"), std::string::npos);
}

}  // namespace
}  // namespace tg::app
