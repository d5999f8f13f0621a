#pragma once
// Command-line parsing for `twinguard`, kept apart from main() so that tests can call it.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "recorded/perceive.h"

namespace tg::app {

struct Command {
  enum class Kind { Help, Version, Run, Plot, Optimize, Sweep, Campaign, Repl, Perceive, Serve } kind = Kind::Help;
  std::string help_topic;  // Help: the command whose options to show ("" for the overview)
  std::string scene;  // empty: the default scene
  std::vector<std::string> sets;
  std::uint64_t seed = 1;
  std::string out_dir;  // empty: a new folder under out/
  bool quiet = false;
  std::string screenshot;  // run: a PNG of the last frame
  std::string video;       // run: a video of the run
  std::string frames_dir;  // run: a PNG sequence, one every `every` steps
  int every = 0;
  // Budgets of the scene (0: none): wall-clock seconds, MiB of Lua heap per state.
  double time_limit_s = 0.0;
  double memory_limit_mb = 4096.0;
  bool sandbox = false;  // run: a confined scene (tuning workers always are)
  // optimize
  int generations = 50, population = 100, threads = 2;
  bool resume = false;
  std::string method = "ga";  // optimize: ga (scripts/ga.lua) or cmaes (scripts/cmaes.lua)
  // sweep: "name", low, high, points, log scale
  struct Grid {
    std::string name;
    double lo = 0.0, hi = 0.0;
    int n = 1;
    bool log = false;
  };
  std::vector<Grid> grids;
  int random = 0;  // > 0: a random sample of that many points instead of the grid
  // campaign: runs with seeds seed .. seed + runs - 1 (resume: continue the one in out_dir)
  int runs = 0;
  // plot
  std::string csv, x_column, title, xlabel, ylabel, ylabel_right, png;
  std::vector<std::string> y_columns, right_columns;
  bool markers = false;
  // perceive: recorded frames (depth .png / .pcd) in, clusters and volumes out (--out)
  std::vector<std::string> inputs, background;
  std::string intrinsics, trajectory;
  std::optional<double> depth_scale;  // none: the intrinsics' own
  bool independent = false;
  int cameras = 1;
  std::optional<recorded::CropBox> crop;
  std::optional<recorded::Frame> crop_frame, top_view;
  std::optional<double> plane_tolerance;
  std::optional<int> planes, plane_min_points;
  // serve: the dashboard on host:port (port 0: any free one), run folders under runs_dir
  int port = 8080;
  std::string host = "127.0.0.1";
  std::string runs_dir = "out";
  double speed = 1.0;  // the live view: k x real time (0: as fast as it goes)
  bool paused = false;  // the live view starts paused
};

// Throws UsageError (exit code 2) for unknown options, missing values and bad numbers.
struct UsageError {
  std::string message;
};

Command parse_command_line(const std::vector<std::string>& args);
// The options of `twinguard perceive` (without its --set parameters), as tg.perceive takes them.
recorded::PerceiveOptions perceive_options(const Command& cmd);
// The help, generated from the option tables: the overview of all commands, or one command's
// options (`topic` = "run", "optimize", ...).
std::string usage_text(const std::string& topic = "");

// The command line's one number parser: all of `text` as a T (int, std::uint64_t or a finite
// double), or nullopt.
template <typename T>
std::optional<T> parse_number(std::string_view text);

}  // namespace tg::app
