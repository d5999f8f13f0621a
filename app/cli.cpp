#include "cli.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>

#include "core/error.h"

namespace tg::app {

template <typename T>
std::optional<T> parse_number(std::string_view text) {
  T v{};
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (text.empty() || r.ec != std::errc() || r.ptr != end) return std::nullopt;
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(v)) return std::nullopt;
  return v;
}

recorded::PerceiveOptions perceive_options(const Command& cmd) {
  recorded::PerceiveOptions o;
  o.inputs = cmd.inputs;
  o.background = cmd.background;
  o.intrinsics = cmd.intrinsics;
  o.trajectory = cmd.trajectory;
  o.depth_scale = cmd.depth_scale;
  o.independent = cmd.independent;
  o.cameras = cmd.cameras;
  o.crop = cmd.crop;
  o.crop_frame = cmd.crop_frame;
  o.top_view = cmd.top_view;
  o.plane_tolerance = cmd.plane_tolerance;
  o.planes = cmd.planes;
  o.plane_min_points = cmd.plane_min_points;
  o.out_dir = cmd.out_dir;
  // The parameters --set gives, with their values (tg::Error for an unknown name or a value that
  // is not a number; the chain's checks come with recorded::validate).
  for (const std::string& set : cmd.sets) {
    const std::size_t eq = set.find('=');
    const std::string name = set.substr(0, eq);
    o.params_given.push_back(name);
    if (eq == std::string::npos) continue;  // a usage error of its own (check())
    const std::optional<double> x = parse_number<double>(std::string_view(set).substr(eq + 1));
    if (!x) throw Error("--set " + set + ": the value must be a number");
    perception::set_param(o.params, name, *x);
    o.min_depth_given = o.min_depth_given || name == "min_depth";
    o.max_depth_given = o.max_depth_given || name == "max_depth";
  }
  return o;
}

template std::optional<int> parse_number<int>(std::string_view);
template std::optional<std::uint64_t> parse_number<std::uint64_t>(std::string_view);
template std::optional<double> parse_number<double>(std::string_view);

namespace {

[[noreturn]] void usage_error(std::string message) { throw UsageError{std::move(message)}; }

int integer_in(const std::string& opt, const std::string& v, int lo, int hi) {
  const std::optional<int> n = parse_number<int>(v);
  const bool any = lo == std::numeric_limits<int>::min() && hi == std::numeric_limits<int>::max();
  if (!n || *n < lo || *n > hi)
    usage_error(opt + " expects an integer" + (any ? "" : " from " + std::to_string(lo) + " to " + std::to_string(hi)) + ", got '" + v +
                "'");
  return *n;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t comma = s.find(',', start);
    const std::string item = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// NAME=LOW:HIGH:N, N points from LOW to HIGH.
Command::Grid parse_grid(const std::string& g) {
  const std::size_t eq = g.find('=');
  const std::size_t c1 = g.find(':', eq == std::string::npos ? 0 : eq);
  const std::size_t c2 = c1 == std::string::npos ? std::string::npos : g.find(':', c1 + 1);
  Command::Grid grid;
  bool ok = eq != std::string::npos && eq > 0 && c2 != std::string::npos;
  if (ok) {
    grid.name = g.substr(0, eq);
    const auto lo = parse_number<double>(std::string_view(g).substr(eq + 1, c1 - eq - 1));
    const auto hi = parse_number<double>(std::string_view(g).substr(c1 + 1, c2 - c1 - 1));
    const auto n = parse_number<double>(std::string_view(g).substr(c2 + 1));
    ok = lo && hi && n && *n >= 1 && *n <= 10000 && *n == std::floor(*n);
    if (ok) {
      grid.lo = *lo;
      grid.hi = *hi;
      grid.n = static_cast<int>(*n);
    }
  }
  for (char ch : grid.name) ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_');
  if (!ok) usage_error("--grid " + g + ": expected NAME=LOW:HIGH:N (N points from LOW to HIGH)");
  // One point is LOW:LOW:1; N points of one value would run the same episode N times.
  if (grid.n == 1 && grid.lo != grid.hi)
    usage_error("--grid " + g + ": one point (N = 1) cannot span " + std::string(g.substr(eq + 1, c2 - eq - 1)) +
                "; give LOW:LOW:1 for one value, or N >= 2");
  if (grid.n > 1 && grid.lo == grid.hi)
    usage_error("--grid " + g + ": LOW = HIGH is one value, so N must be 1 (N points of it would run the same episode)");
  return grid;
}

// XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX, a box in metres (recorded::check_crop holds its rule).
recorded::CropBox parse_crop(const std::string& v) {
  const std::vector<std::string> axes = split_list(v);
  recorded::CropBox box;
  bool ok = axes.size() == 3 && std::count(v.begin(), v.end(), ',') == 2;
  for (std::size_t k = 0; ok && k < 3; ++k) {
    const std::size_t colon = axes[k].find(':');
    ok = colon != std::string::npos;
    if (!ok) break;
    const auto lo = parse_number<double>(std::string_view(axes[k]).substr(0, colon));
    const auto hi = parse_number<double>(std::string_view(axes[k]).substr(colon + 1));
    ok = lo && hi;
    if (ok) {
      box.lo[static_cast<int>(k)] = *lo;
      box.hi[static_cast<int>(k)] = *hi;
    }
  }
  if (!ok) usage_error("--crop expects XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX (six numbers, metres), got '" + v + "'");
  try {
    recorded::check_crop(box, "--crop");
  } catch (const Error& e) {
    usage_error(e.what());
  }
  return box;
}

// An option (or one of several) that a command cannot do without, and the message saying so.
struct Need {
  std::vector<std::string> any_of;  // option names as CLI11 gives them: "--out", "scene"
  std::string message;
};

// One command's option table: the CLI11 subcommand, what it needs, and what an extra
// positional argument is told ("one scene per run").
struct Table {
  Command::Kind kind = Command::Kind::Help;
  CLI::App* app = nullptr;
  std::vector<Need> needs;
  std::string one_positional;
};

constexpr const char* kTitle = "twinguard - digital twin for human-robot collision avoidance";
constexpr std::size_t kWidth = 100, kColumn = 26;

const char* kFooter = R"(Environment:
  TWINGUARD_ROOT    Folder holding robots/, scenes/ and scripts/ (default: the
                    source tree the binary was built from).

Exit status: 0 success, 1 the scene failed, 2 bad command line or missing file.
)";

bool needed(const Table& t, const CLI::Option* o) {
  return std::any_of(t.needs.begin(), t.needs.end(),
                     [&](const Need& n) { return !n.any_of.empty() && n.any_of.front() == o->get_name(); });
}

bool repeatable(const CLI::Option* o) {
  return o->get_multi_option_policy() == CLI::MultiOptionPolicy::TakeAll || o->get_expected_max() > 1;
}

// "twinguard run [SCENE.lua] [--set NAME=VALUE ...] ...", wrapped under the command's name.
std::string usage_line(const Table& t) {
  const std::string head = "  twinguard " + t.app->get_name();
  std::vector<std::string> words;
  for (const CLI::Option* o : t.app->get_options()) {
    if (o == t.app->get_help_ptr()) continue;
    // A positional shows its value's name (SCENE.lua), an option its name and value (--seed N).
    std::string w = o->get_positional() ? o->get_type_name() : o->get_name();
    if (!o->get_positional() && !o->get_type_name().empty()) w += " " + o->get_type_name();
    if (repeatable(o)) w += " ...";
    words.push_back(needed(t, o) ? w : "[" + w + "]");
  }
  std::string out = head, line = head;
  for (const std::string& w : words) {
    if (line.size() + 1 + w.size() > kWidth) {
      out += "\n" + std::string(head.size(), ' ');
      line = std::string(head.size(), ' ');
    }
    out += " " + w;
    line += " " + w;
  }
  return out + "\n";
}

// The help of `twinguard --help` and `twinguard COMMAND --help`, from the option tables.
class HelpFormatter : public CLI::Formatter {
 public:
  explicit HelpFormatter(const std::vector<Table>* tables) : tables_(tables) { column_width(kColumn); }

  // The description wrapped at kWidth; CLI11 indents the lines after a newline to the column.
  std::string make_option_desc(const CLI::Option* o) const override {
    std::string out, line;
    std::size_t start = 0;
    const std::string& d = o->get_description();
    while (start < d.size()) {
      std::size_t end = d.find(' ', start);
      if (end == std::string::npos) end = d.size();
      const std::string word = d.substr(start, end - start);
      if (!line.empty() && kColumn + line.size() + 1 + word.size() > kWidth) {
        out += line + "\n";
        line.clear();
      }
      line += (line.empty() ? "" : " ") + word;
      start = end + 1;
    }
    return out + line;
  }

  std::string make_help(const CLI::App* app, std::string, CLI::AppFormatMode mode) const override {
    for (const Table& t : *tables_)
      if (t.app == app) {
        std::string out = "twinguard " + app->get_name() + " - " + app->get_description() + "\n\nUsage:\n" + usage_line(t);
        out += make_positionals(app) + make_groups(app, mode);
        if (!app->get_footer().empty()) out += "\n" + app->get_footer() + "\n";
        return out;
      }
    std::string out = std::string(kTitle) + "\n\nUsage:\n";
    for (const Table& t : *tables_) out += usage_line(t);
    out += "  twinguard COMMAND --help\n  twinguard --help\n  twinguard --version\n\nCommands:\n";
    for (const Table& t : *tables_) {
      std::string name = "  " + t.app->get_name();
      name.resize(15, ' ');
      out += name + t.app->get_description() + "\n";
    }
    return out + "\n'twinguard COMMAND --help' lists the options of a command.\n\n" + kFooter;
  }

 private:
  const std::vector<Table>* tables_;
};

// The whole command line: the global options and one option table per command, writing into
// `cmd` as CLI11 parses.
class Cli {
 public:
  explicit Cli(Command& cmd) : cmd_(cmd) {
    app_.formatter(std::make_shared<HelpFormatter>(&tables_));
    app_.set_help_flag("-h,--help", "Show this help.");
    app_.add_flag("--version", version_, "Show the version and the libraries in use.");
    app_.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    app_.allow_extras();
    app_.require_subcommand(0, 1);
    add_run();
    add_optimize();
    add_sweep();
    add_campaign();
    add_repl();
    add_plot();
    add_perceive();
    add_serve();
  }

  Command parse(const std::vector<std::string>& args) {
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    try {
      app_.parse(reversed);
    } catch (const CLI::CallForHelp&) {
      Command help;
      if (const Table* t = parsed()) help.help_topic = t->app->get_name();
      return help;
    } catch (const CLI::ArgumentMismatch& e) {
      // CLI11: "--seed: 1 required N missing"; ours: "--seed needs a value".
      const std::string what = e.what();
      const std::size_t colon = what.find(": ");
      if (colon != std::string::npos && what.find(" missing", colon) != std::string::npos)
        usage_error(what.substr(0, colon) + " needs a value");
      usage_error(what);
    } catch (const CLI::ParseError& e) {
      usage_error(e.what());
    }
    const Table* t = parsed();
    if (!t) {
      for (const std::string& a : app_.remaining()) {
        if (a.size() > 1 && a[0] == '-') usage_error("unknown option '" + a + "' (see twinguard --help)");
        usage_error("unknown command '" + a + "' (see twinguard --help)");
      }
      cmd_.kind = version_ ? Command::Kind::Version : Command::Kind::Help;
      return cmd_;
    }
    for (const std::string& a : t->app->remaining()) {
      if (a == "--") continue;
      if (a.size() > 1 && a[0] == '-') usage_error("unknown option '" + a + "' (see twinguard --help)");
      usage_error("unexpected argument '" + a + "' " + t->one_positional);
    }
    for (const Need& n : t->needs)
      if (std::none_of(n.any_of.begin(), n.any_of.end(), [&](const std::string& o) { return t->app->count(o) > 0; }))
        usage_error(n.message);
    cmd_.kind = t->kind;
    check(*t);
    return cmd_;
  }

  std::string help(const std::string& topic) const {
    for (const Table& t : tables_)
      if (t.app->get_name() == topic) return t.app->help();
    return app_.help();
  }

 private:
  const Table* parsed() const {
    for (const Table& t : tables_)
      if (t.app->parsed()) return &t;
    return nullptr;
  }

  Table& table(Command::Kind kind, const std::string& name, const std::string& description, const std::string& one_positional) {
    Table& t = tables_.emplace_back();
    t.kind = kind;
    t.app = app_.add_subcommand(name, description);
    t.app->allow_extras();
    t.one_positional = one_positional;
    return t;
  }

  // Options several commands share, spelt and checked the same way in each.
  static CLI::Option* repeated(CLI::Option* o) {
    return o->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)->allow_extra_args(false);
  }
  void add_scene(CLI::App& a, const std::string& help) { a.add_option("scene", cmd_.scene, help)->type_name("SCENE.lua"); }
  void add_sets(CLI::App& a, const std::string& help) {
    repeated(a.add_option("--set", cmd_.sets, help)->type_name("NAME=VALUE"));
  }
  void add_seed(CLI::App& a) {
    a.add_option_function<std::string>(
         "--seed",
         [this](const std::string& v) {
           const std::optional<std::uint64_t> seed = parse_number<std::uint64_t>(v);
           if (!seed) usage_error("--seed expects a non-negative integer, got '" + v + "'");
           cmd_.seed = *seed;
         },
         "Seed for the scene's random numbers (default 1).")
        ->type_name("N");
  }
  // A path option given as "" (an unset shell variable, say) is a usage error: it would fall back
  // to the default as if the option were absent.
  static CLI::Option* a_path(CLI::Option* o) {
    return o->check(CLI::Validator(
        [](std::string& v) { return v.empty() ? std::string("needs a path, not an empty one") : std::string(); }, ""));
  }
  void add_out(CLI::App& a, const std::string& help) { a_path(a.add_option("--out", cmd_.out_dir, help))->type_name("DIR"); }
  void add_quiet(CLI::App& a) { a.add_flag("-q,--quiet", cmd_.quiet, "Print only errors and the output folder."); }
  void add_integer(CLI::App& a, const std::string& name, int& target, int lo, int hi, const std::string& help) {
    a.add_option_function<std::string>(
         name, [&target, name, lo, hi](const std::string& v) { target = integer_in(name, v, lo, hi); }, help)
        ->type_name("N");
  }

  void add_limit(CLI::App& a, const std::string& name, double& target, const std::string& unit, const std::string& help) {
    a.add_option_function<std::string>(
         name,
         [&target, name, unit](const std::string& v) {
           const std::optional<double> x = parse_number<double>(v);
           // A heap below 1 MiB cannot hold a scene (tg.limits refuses it too).
           const double least = unit == "seconds" ? 0.0 : 1.0;
           if (!x || !std::isfinite(*x) || *x < 0.0 || *x > 1e9 || (*x > 0.0 && *x < least))
             usage_error(name + " expects " + unit + (least > 0.0 ? " >= 1" : " >= 0") + " (0: no limit), got '" + v + "'");
           target = *x;
         },
         help)
        ->type_name(unit == "seconds" ? "S" : "MB");
  }
  // The budgets of a command's scene (docs/reliability.md).
  void add_budgets(CLI::App& a, const std::string& time_help) {
    add_limit(a, "--time-limit", cmd_.time_limit_s, "seconds", time_help);
    add_limit(a, "--memory-limit", cmd_.memory_limit_mb, "MiB",
              "MiB the scene's Lua heap may hold (each worker's too; default 4096, 0: no limit).");
  }

  static constexpr const char* kSetHelp =
      "Override a parameter that the scene declares with tg.param (type and range checked; repeatable).";

  void add_run() {
    CLI::App& a = *table(Command::Kind::Run, "run", "Run a scene script (default: scenes/coexistence.lua, paper 4.5).",
                         "(one scene per run)")
                       .app;
    add_scene(a, "The scene script (default: scenes/coexistence.lua).");
    add_sets(a, kSetHelp);
    add_seed(a);
    add_out(a, "Write metrics.json, trace.csv, params.json (and self_collision.json with a robot) into DIR (created "
               "if missing; existing files are "
               "replaced). Default: a new folder out/<scene>-<date>-<time>.");
    add_quiet(a);
    a_path(a.add_option("--screenshot", cmd_.screenshot,
                        "Write a PNG of the scene's last simulation at its final state (the last one still open, else the "
                        "one closed last) from the scene's view (tg.view; a three-quarter view of the cell by default)."))
        ->type_name("FILE.png");
    a_path(a.add_option("--frames", cmd_.frames_dir, "Write frame_000000.png ... into DIR every N steps (--every N, default 100)."))
        ->type_name("DIR");
    add_integer(a, "--every", cmd_.every, 1, 100000000, "With --frames: a frame every N steps.");
    a_path(a.add_option("--video", cmd_.video,
                        "Write a video (.mp4 or .avi) of the run in real time (30 fps) from the same view, with the time "
                        "and the nearest human overlaid."))
        ->type_name("FILE.mp4");
    add_budgets(a, "Wall-clock seconds the scene may run (default 0: no limit); past it the run stops with exit 1 and "
                   "its outputs say why.");
    a.add_flag("--sandbox", cmd_.sandbox,
               "Run the scene confined: no debug library, io only to the console, no os.execute/remove/rename, no C "
               "modules, files written only under --out (as tuning workers always run).");
  }

  void add_threads(CLI::App& a) { add_integer(a, "--threads", cmd_.threads, 1, 256, "Worker threads (default 2)."); }

  void add_optimize() {
    Table& t = table(Command::Kind::Optimize, "optimize",
                     "Tune the scene's tunable parameters with the genetic algorithm (scripts/ga.lua) or CMA-ES (scripts/cmaes.lua).",
                     "(one scene per run)");
    t.needs.push_back({{"scene"}, "optimize needs a scene (e.g. scenes/step_pole.lua)"});
    CLI::App& a = *t.app;
    add_scene(a, "The scene, with tunable parameters and a tg.episode.");
    add_integer(a, "--generations", cmd_.generations, 0, 100000, "Generations after the first batch (default 50): generation 0, the initial population, and N more, so N+1 "
                "batches in all.");
    add_integer(a, "--population", cmd_.population, 2, 100000, "Individuals per generation (default 100; CMA-ES: at least 4).");
    a.add_option_function<std::string>(
         "--method",
         [this](const std::string& v) {
           if (v != "ga" && v != "cmaes") usage_error("--method must be ga or cmaes, got '" + v + "'");
           cmd_.method = v;
         },
         "ga (default: the paper's genetic algorithm) or cmaes (CMA-ES, the same fitness, batches and checkpoint).")
        ->type_name("ga|cmaes");
    add_threads(a);
    add_seed(a);
    add_out(a, "Write ga.csv (cmaes.csv with --method cmaes), best.json, checkpoint.json, table2.md and plots into DIR. "
               "Default: a new folder under out/.");
    a.add_flag("--resume", cmd_.resume, "Continue from the checkpoint in the --out folder.");
    add_sets(a, kSetHelp);
    add_budgets(a, "Wall-clock seconds the whole optimization may run (default 0: none; each episode has its own "
                   "60 s limit); past it, what is done is kept and the run stops with exit 1.");
    add_quiet(a);
  }

  void add_sweep() {
    Table& t = table(Command::Kind::Sweep, "sweep", "Run the scene's episode over a grid (or a random sample) of parameters.",
                     "(one scene per run)");
    t.needs = {{{"scene"}, "sweep needs a scene (e.g. scenes/step_pole.lua)"},
               {{"--grid"}, "sweep needs at least one --grid NAME=LOW:HIGH:N"},
               {{"--out"}, "sweep needs --out DIR"}};
    CLI::App& a = *t.app;
    a.footer("Writes sweep.csv, summary.json, sweep_state.json and plots (none for --random, whose points are not on a grid). "
             "Ctrl-C keeps what is done; --resume goes on.");
    add_scene(a, "The scene, with a tg.episode.");
    repeated(a.add_option_function<std::vector<std::string>>(
                  "--grid",
                  [this](const std::vector<std::string>& gs) {
                    for (const std::string& g : gs) cmd_.grids.push_back(parse_grid(g));
                  },
                  "N points of a parameter from LOW to HIGH (repeatable: the grid is their product).")
                 ->type_name("NAME=LOW:HIGH:N"));
    repeated(a.add_option("--log", log_names_, "Space that --grid's points evenly in log scale (repeatable).")
                 ->type_name("NAME"));
    add_integer(a, "--random", cmd_.random, 1, 1000000, "A random sample of N points of the grid's box instead of the grid.");
    add_threads(a);
    add_seed(a);
    add_sets(a, kSetHelp);
    add_out(a, "Write sweep.csv, summary.json and plots/ into DIR.");
    a.add_flag("--resume", cmd_.resume, "Continue the sweep in --out DIR (same scene and options): only the points not yet done are run.");
    add_budgets(a, "Wall-clock seconds the whole sweep may run (default 0: none; each episode has its own 60 s limit).");
    add_quiet(a);
  }

  void add_campaign() {
    Table& t = table(Command::Kind::Campaign, "campaign",
                     "Run N seeded random intrusions of the scene, each with its blind twin (nothing perceived).",
                     "(one scene per campaign)");
    t.needs = {{{"scene"}, "campaign needs a scene (e.g. scenes/coexistence.lua)"},
               {{"--runs"}, "campaign needs --runs N"},
               {{"--out"}, "campaign needs --out DIR"}};
    CLI::App& a = *t.app;
    a.footer("Writes campaign.csv, summary.json, report.md, plots/ and worst/ (the ten worst runs, each with the\n"
             "twinguard run command that repeats it). Ctrl-C keeps the runs finished so far; --resume goes on.");
    add_scene(a, "The scene, with INTRUSIONS, a CAMPAIGN table and a tg.episode (see docs/safety.md).");
    add_integer(a, "--runs", cmd_.runs, 1, 1000000, "Random intrusions to run (seeds S .. S + N - 1).");
    add_seed(a);
    add_threads(a);
    add_out(a, "Write the campaign into DIR.");
    a.add_flag("--resume", cmd_.resume, "Continue the campaign in --out DIR (same scene and --seed).");
    add_sets(a, kSetHelp);
    add_budgets(a, "Wall-clock seconds the whole campaign may run (default 0: none; each episode has its own 60 s "
                   "limit); past it, the runs finished are kept (--resume goes on).");
    add_quiet(a);
  }

  void add_repl() {
    CLI::App& a = *table(Command::Kind::Repl, "repl", "A Lua prompt with the engine and the scene loaded: help() lists what it does.",
                         "(one scene)")
                       .app;
    add_scene(a, "The scene to load (none: the engine only).");
  }

  void add_serve() {
    Table& t = table(Command::Kind::Serve, "serve",
                     "A local dashboard in the browser: the live run, parameter sliders, sweeps and the run folders.",
                     "(one scene)");
    CLI::App& a = *t.app;
    a.footer("Open http://HOST:PORT/ in a browser (docs/dashboard.md). Every client sees the same live run and\n"
             "the last change wins. Ctrl-C stops the server; a sweep in progress keeps what it computed.");
    add_scene(a, "The scene, with a tg.episode (default: scenes/coexistence.lua).");
    add_integer(a, "--port", cmd_.port, 0, 65535, "TCP port (default 8080; 0: any free port, printed at start).");
    a.add_option("--host", cmd_.host,
                 "Address to listen on (default 127.0.0.1, this machine only; another address lets other machines in, "
                 "with a warning).")
        ->type_name("ADDRESS");
    a_path(a.add_option("--runs", cmd_.runs_dir, "The folder of run folders shown in the Runs tab and where sweeps go (default out)."))
        ->type_name("DIR");
    a.add_option_function<std::string>(
         "--speed",
         [this](const std::string& v) {
           const std::optional<double> x = parse_number<double>(v);
           if (!x || *x < 0.0 || *x > 1000.0) usage_error("--speed expects a factor from 0 to 1000 (0: as fast as it goes), got '" + v + "'");
           cmd_.speed = *x;
         },
         "The live run at K x real time (default 1; 0: as fast as it goes).")
        ->type_name("K");
    a.add_flag("--paused", cmd_.paused, "Start the live run paused.");
    add_threads(a);
    add_seed(a);
    add_sets(a, kSetHelp);
  }

  void add_plot() {
    Table& t = table(Command::Kind::Plot, "plot", "Draw columns of a CSV file (trace.csv, benchmark tables) as a PNG line plot.",
                     "(one table per plot)");
    t.needs = {{{"table"}, "plot needs a CSV file"},
               {{"--x"}, "plot needs --x COLUMN"},
               {{"--y", "--right"}, "plot needs --y COLUMN[,COLUMN...]"},
               {{"--out"}, "plot needs --out FILE.png"}};
    CLI::App& a = *t.app;
    a.footer("A column named that the file does not have is a bad command line (2); a file that cannot be read as CSV, "
             "1.");
    a.add_option("table", cmd_.csv, "The table, a CSV file with a header line.")->type_name("TABLE.csv");
    a.add_option("--x", cmd_.x_column, "The column along the x axis.")->type_name("COLUMN");
    a.add_option_function<std::string>(
         "--y", [this](const std::string& v) { cmd_.y_columns = split_list(v); }, "Columns drawn against the left axis.")
        ->type_name("COLUMN[,COLUMN...]");
    a_path(a.add_option("--out", cmd_.png, "The PNG to write."))->type_name("FILE.png");
    a.add_option_function<std::string>(
         "--right", [this](const std::string& v) { cmd_.right_columns = split_list(v); },
         "Columns drawn against a right axis of their own.")
        ->type_name("COLUMN[,...]");
    a.add_option("--title", cmd_.title, "Title (default: the file name).")->type_name("T");
    a.add_option("--xlabel", cmd_.xlabel, "Label of the x axis (default: the column).")->type_name("T");
    a.add_option("--ylabel", cmd_.ylabel, "Label of the left axis.")->type_name("T");
    a.add_option("--ylabel-right", cmd_.ylabel_right, "Label of the right axis.")->type_name("T");
    a.add_flag("--markers", cmd_.markers, "Mark each point.");
  }

  void add_perceive() {
    Table& t = table(Command::Kind::Perceive, "perceive", "Run the perception chain on recorded data (depth PNGs, PCD clouds).", "");
    t.needs = {{{"frames"}, "perceive needs recorded frames (depth .png or .pcd files)"},
               {{"--out"}, "perceive needs --out DIR"}};
    CLI::App& a = *t.app;
    a.footer(
        "Depth PNGs are 16-bit, with X.json beside X.png or --intrinsics, as frame:save_info and Open3D\n"
        "write them; depth in 1/S m, S = 1000 by default. PCD clouds go into the world through their\n"
        "VIEWPOINT; --set min_depth/max_depth, when given, limit them along z of the cloud frame. The\n"
        "chain: depth range, crop box, voxels, planes, clusters (labelled by size, largest first),\n"
        "volumes. Writes per frame X_clusters.pcd|ply, X_volumes.json and X_overlay.png, and\n"
        "perceive.json. Taking a room out of a cloud, step by step: docs/perception.md.");
    a.add_option("frames", cmd_.inputs, "Recorded frames: 16-bit depth PNGs or PCD clouds.")->type_name("FRAME.png|CLOUD.pcd");
    add_out(a, "Write the clusters, volumes, overlays and perceive.json into DIR.");
    a_path(a.add_option("--intrinsics", cmd_.intrinsics, "Camera intrinsics for every PNG (instead of X.json beside X.png)."))
        ->type_name("FILE.json");
    a.add_option_function<std::string>(
         "--depth-scale",
         [this](const std::string& v) {
           cmd_.depth_scale = parse_number<double>(v);
           if (!cmd_.depth_scale) usage_error("--depth-scale expects a number, got '" + v + "'");
         },
         "Depth units per metre (default: the intrinsics' depth_scale, else 1000).")
        ->type_name("S");
    a_path(a.add_option("--trajectory", cmd_.trajectory, "Camera poses per frame (a .log trajectory)."))->type_name("FILE.log");
    repeated(a.add_option("--background", cmd_.background, "Background frames: a depth .png or a folder of them, one per --background (repeat the option for more files).")
                 ->type_name("FILE.png"));
    // Its range is recorded::validate's, reported in tg.perceive's words (check()).
    add_integer(a, "--cameras", cmd_.cameras, std::numeric_limits<int>::min(), std::numeric_limits<int>::max(),
                "Take the PNGs N at a time as frame sets of N cameras (1..16, default 1).");
    a.add_flag("--independent", cmd_.independent, "Perceive each frame on its own (no tracking between frames).");
    a.add_option_function<std::string>(
         "--crop", [this](const std::string& v) { cmd_.crop = parse_crop(v); },
         "Keep only the points inside this box (metres, bounds included), before downsampling.")
        ->type_name("XMIN:XMAX,YMIN:YMAX,ZMIN:ZMAX");
    add_frame(a, "--crop-frame", cmd_.crop_frame,
              "The crop box's frame: cloud (default; a PCD's points as stored, a depth frame's camera: x right, y down, "
              "z forward) or world (through the PCD's VIEWPOINT, the frame's pose or --trajectory).");
    a.add_option_function<std::string>(
         "--remove-plane",
         [this](const std::string& v) {
           cmd_.plane_tolerance = parse_number<double>(v);
           if (!cmd_.plane_tolerance) usage_error("--remove-plane expects a distance in metres (e.g. 0.02), got '" + v + "'");
         },
         "Remove the largest plane (floor, wall) of the downsampled cloud, its points within TOL m of it (PCL's "
         "SACSegmentation, RANSAC).")
        ->type_name("TOL");
    add_count(a, "--planes", cmd_.planes, "With --remove-plane: remove up to N planes, largest first (1..20, default 1).");
    add_count(a, "--plane-min-points", cmd_.plane_min_points,
              "With --remove-plane: a plane of fewer points (voxels) stays, and all after it (default 1000).");
    add_frame(a, "--top-view", cmd_.top_view,
              "A cloud's image: world (looking down z) or cloud (a camera frame from above, -y up); default world for "
              "a PCD with a VIEWPOINT, else cloud.");
    add_sets(a, "A tg.perception option (voxel, tolerance, ...) as NAME=NUMBER (repeatable).");
    add_quiet(a);
  }

  void add_frame(CLI::App& a, const std::string& name, std::optional<recorded::Frame>& target, const std::string& help) {
    a.add_option_function<std::string>(
         name,
         [&target, name](const std::string& v) {
           try {
             target = recorded::parse_frame(v, name);
           } catch (const Error& e) {
             usage_error(e.what());
           }
         },
         help)
        ->type_name("cloud|world");
  }
  void add_count(CLI::App& a, const std::string& name, std::optional<int>& target, const std::string& help) {
    a.add_option_function<std::string>(
         name,
         [&target, name](const std::string& v) {
           target = integer_in(name, v, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
         },
         help)
        ->type_name("N");
  }

  // The checks that tie options together, after the options' own.
  void check(const Table& t) {
    for (const std::string& set : cmd_.sets)
      if (set.find('=') == std::string::npos || set[0] == '=') usage_error("--set " + set + ": expected NAME=VALUE");
    if (t.kind == Command::Kind::Perceive) {
      try {
        recorded::validate(perceive_options(cmd_), recorded::Spelling::CommandLine);
      } catch (const Error& e) {
        usage_error(e.what());
      }
    }
    if (t.kind == Command::Kind::Run) {
      if (!cmd_.frames_dir.empty() && cmd_.every == 0) cmd_.every = 100;  // 10 frames per simulated second at 1 kHz
      if (cmd_.frames_dir.empty() && cmd_.every > 0) usage_error("--every needs --frames DIR");
    }
    if (t.kind == Command::Kind::Optimize && cmd_.method == "cmaes" && cmd_.population < 4)
      usage_error("--method cmaes needs --population 4 or more (its parents are the best half), got " +
                  std::to_string(cmd_.population));
    if (t.kind == Command::Kind::Optimize && cmd_.resume && cmd_.out_dir.empty())
      usage_error("--resume needs the --out folder of the run to continue");
    for (std::size_t i = 0; i < cmd_.grids.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (cmd_.grids[i].name == cmd_.grids[j].name)
          usage_error("--grid " + cmd_.grids[i].name + " is given twice (one --grid per parameter: its points are LOW:HIGH:N)");
    for (const std::string& name : log_names_) {
      bool found = false;
      for (Command::Grid& g : cmd_.grids)
        if (g.name == name) g.log = found = true;
      if (!found) usage_error("--log " + name + ": no --grid for that parameter");
    }
  }

  Command& cmd_;
  bool version_ = false;
  std::vector<std::string> log_names_;
  std::vector<Table> tables_;
  CLI::App app_{kTitle, "twinguard"};
};

}  // namespace

std::string usage_text(const std::string& topic) {
  Command unused;
  return Cli(unused).help(topic);
}

Command parse_command_line(const std::vector<std::string>& args) {
  if (args.empty()) return {};
  if (args[0] == "help") {
    Command help;
    if (args.size() > 1) help.help_topic = args[1];
    return help;
  }
  Command cmd;
  return Cli(cmd).parse(args);
}

}  // namespace tg::app
