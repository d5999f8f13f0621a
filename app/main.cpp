// twinguard: the command line. Exit 0 on success, 1 when the scene fails, 2 on usage errors.
#include <lua.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <thread>

#include "cli.h"
#include "dashboard.h"
#ifdef TWINGUARD_HAVE_MPI
#include "mpi_backend.h"
#endif
#include "core/cpu.h"
#include "core/heap.h"
#include "recorded/perceive.h"
#include "report/csv.h"
#include "report/plot.h"
#include "render/gl_context.h"
#include "render/renderer.h"
#include "repl.h"
#include "script/interrupt.h"
#include "script/runtime.h"

namespace {

namespace fs = std::filesystem;

std::string project_root() {
  if (const char* env = std::getenv("TWINGUARD_ROOT"); env && *env) return env;
  return TWINGUARD_DEFAULT_ROOT;
}

std::string default_out_dir(const std::string& scene) {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  std::string base = "out/" + fs::path(scene).stem().string() + "-" + stamp;
  std::string dir = base;
  for (int k = 2; fs::exists(dir); ++k) dir = base + "-" + std::to_string(k);
  return dir;
}

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// Whether `dir` exists (made when missing) and takes new files; otherwise why not.
std::string writable_folder(const std::string& dir) {
  std::error_code ec;
  const fs::path d = dir.empty() ? fs::path(".") : fs::path(dir);
  fs::create_directories(d, ec);
  if (!fs::is_directory(d)) return "cannot create the folder " + d.string() + (ec ? " (" + ec.message() + ")" : "");
  // A file made and removed at once: permission bits alone do not tell (root, /proc, read-only mounts).
  const fs::path probe = d / (".twinguard-probe-" + std::to_string(::getpid()));
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) return "the folder " + d.string() + " takes no new files (" + std::strerror(errno) + ")";
  ::close(fd);
  ::unlink(probe.c_str());
  return "";
}

// An output file the command line asks for, checked before the run (exit 2 when it cannot be
// honoured): its suffix and its folder.
bool check_output_file(const char* option, const std::string& path, std::initializer_list<const char*> suffixes) {
  if (path.empty()) return true;
  const std::string ext = lower_extension(path);
  std::string known;
  bool ok = false;
  for (const char* s : suffixes) {
    known += std::string(known.empty() ? "" : " or ") + s;
    ok = ok || ext == s;
  }
  if (!ok) {
    std::cerr << "twinguard: " << option << " " << path << ": the file must end in " << known << "\n";
    return false;
  }
  if (fs::is_directory(path)) {
    std::cerr << "twinguard: " << option << " " << path << ": is a folder, not a file\n";
    return false;
  }
  if (const std::string why = writable_folder(fs::path(path).parent_path().string()); !why.empty()) {
    std::cerr << "twinguard: " << option << " " << path << ": " << why << "\n";
    return false;
  }
  return true;
}

std::string scene_of(const tg::app::Command& cmd) {
  return cmd.scene.empty() ? (fs::path(project_root()) / "scenes" / "coexistence.lua").string() : cmd.scene;
}

// The options of the command's runtime (its scene, sets, seed and budgets; where it writes).
tg::script::RunOptions run_options(const tg::app::Command& cmd, const std::string& scene, const std::string& out) {
  tg::script::RunOptions opt;
  opt.scene_path = scene;
  opt.sets = cmd.sets;
  opt.seed = cmd.seed;
  opt.root = project_root();
  opt.out_dir = out;
  opt.frames_dir = cmd.frames_dir;
  opt.frames_every = cmd.every;
  opt.video_path = cmd.video;
  opt.tuning = cmd.kind == tg::app::Command::Kind::Optimize || cmd.kind == tg::app::Command::Kind::Sweep ||
               cmd.kind == tg::app::Command::Kind::Campaign;
  opt.campaign = cmd.kind == tg::app::Command::Kind::Campaign;
  opt.time_limit_s = cmd.time_limit_s;
  opt.memory_limit_mb = cmd.memory_limit_mb;
  opt.stop_on_interrupt = cmd.kind == tg::app::Command::Kind::Run;
  opt.sandbox = cmd.sandbox;
  return opt;
}

// A scene command; with `remote`, tg.evaluate's batches go there (the MPI ranks).
int run(const tg::app::Command& cmd, tg::script::RemoteEvaluator* remote = nullptr) {
  const std::string scene = scene_of(cmd);
  if (!fs::exists(scene)) {
    std::cerr << "twinguard: scene file not found: " << scene << "\n";
    return 2;
  }
  if (fs::is_directory(scene)) {
    std::cerr << "twinguard: " << scene << " is a folder, not a scene file\n";
    return 2;
  }
  const std::string out = cmd.out_dir.empty() ? default_out_dir(scene) : cmd.out_dir;
  if (fs::exists(out) && !fs::is_directory(out)) {
    std::cerr << "twinguard: --out " << out << " exists and is not a folder\n";
    return 2;
  }
  if (cmd.kind == tg::app::Command::Kind::Campaign) {
    const bool held = fs::exists(fs::path(out) / "campaign_state.json");
    if (cmd.resume && !held) {
      std::cerr << "twinguard: --resume: " << out << " holds no campaign to continue (no campaign_state.json)\n";
      return 2;
    }
    if (!cmd.resume && held) {
      std::cerr << "twinguard: --out " << out << " already holds a campaign: add --resume to continue it, or choose another folder\n";
      return 2;
    }
  }
  tg::script::RunOptions opt = run_options(cmd, scene, out);
  opt.remote = remote;
  if (!cmd.frames_dir.empty()) {
    if (const std::string why = writable_folder(cmd.frames_dir); !why.empty()) {
      std::cerr << "twinguard: --frames " << cmd.frames_dir << ": " << why << "\n";
      return 2;
    }
  }
  if (!check_output_file("--video", cmd.video, {".mp4", ".avi"}) || !check_output_file("--screenshot", cmd.screenshot, {".png"}))
    return 2;
  std::unique_ptr<tg::script::Runtime> rt;
  try {
    rt = std::make_unique<tg::script::Runtime>(opt);
  } catch (const tg::Error& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 2;
  }
  std::string failure;
  // The images the command line asked for: the screenshot, the video, the frames. Output it
  // asked for and the scene never gave is an error, never silence (after os.exit(0) too).
  bool images_done = false;
  const auto finish_images = [&] {
    images_done = true;
    if (!cmd.screenshot.empty()) rt->screenshot(cmd.screenshot);
    const std::string video = rt->close_video();
    if (!video.empty()) std::cout << "twinguard: video " << video << "\n";
    if (!cmd.video.empty() && video.empty())
      throw tg::Error("--video " + cmd.video + ": no frame was drawn (the scene stepped no simulation), so no video was written");
    if (!cmd.frames_dir.empty() && rt->frames_written() == 0)
      throw tg::Error("--frames " + cmd.frames_dir + ": no frame was drawn (the scene stepped no simulation for " +
                      std::to_string(cmd.every) + " steps), so no PNG was written");
  };
  try {
    rt->run();
    if (cmd.kind == tg::app::Command::Kind::Optimize) {
      tg::script::LuaTable o;
      o.set("generations", static_cast<long long>(cmd.generations))
          .set("population", static_cast<long long>(cmd.population))
          .set("threads", static_cast<long long>(cmd.threads))
          .set("seed", static_cast<long long>(cmd.seed))
          .set("resume", cmd.resume)
          .set("method", cmd.method);
      rt->call_module("optimize", "main", o);
    }
    finish_images();
    if (cmd.kind == tg::app::Command::Kind::Campaign) {
      std::string sets;
      for (const std::string& set : cmd.sets) sets += (sets.empty() ? "" : "\n") + set;
      tg::script::LuaTable o;
      o.set("runs", static_cast<long long>(cmd.runs))
          .set("seed", static_cast<long long>(cmd.seed))
          .set("threads", static_cast<long long>(cmd.threads))
          .set("resume", cmd.resume)
          .set("scene", scene)
          .set("sets", std::move(sets));
      rt->call_module("campaign", "main", o);
    }
    if (cmd.kind == tg::app::Command::Kind::Sweep) {
      std::vector<tg::script::LuaTable> grids;
      for (const auto& g : cmd.grids)
        grids.push_back(tg::script::LuaTable{}
                            .set("name", g.name)
                            .set("lo", g.lo)
                            .set("hi", g.hi)
                            .set("n", static_cast<long long>(g.n))
                            .set("log", g.log));
      std::string sets;
      for (const std::string& set : cmd.sets) sets += (sets.empty() ? "" : "\n") + set;
      tg::script::LuaTable o;
      o.set("threads", static_cast<long long>(cmd.threads))
          .set("seed", static_cast<long long>(cmd.seed))
          .set("resume", cmd.resume)
          .set("scene", scene)
          .set("sets", std::move(sets));
      if (cmd.random > 0) o.set("random", static_cast<long long>(cmd.random));
      o.set("grids", std::move(grids));
      rt->call_module("sweep", "main", o);
    }
  } catch (const tg::script::CommandLineError& e) {
    // The command's script found its options wrong (tg.usage_error): nothing ran to keep.
    std::cerr << "twinguard: " << e.what() << "\n";
    return 2;
  } catch (const tg::Error& e) {
    failure = e.what();
  }
  // os.exit(code) ended the scene: its outputs are written as for any end, with its status.
  const std::optional<int> exit_code = rt->exit_code();
  if (exit_code && *exit_code == 0) {
    failure.clear();
    if (!images_done) try {
        finish_images();
      } catch (const tg::Error& e) {
        failure = e.what();
      }
  }
  try {
    rt->write_outputs(out, failure);
  } catch (const tg::Error& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 1;
  }
  if (tg::script::interrupted())
    std::cout << "twinguard: interrupted (" << tg::script::interrupt_cause() << "); what was computed is kept\n";
  for (const std::string& w : rt->warning_lines()) std::cerr << "twinguard: warning: " << w << " (metrics.json: warnings)\n";
  if (!failure.empty()) {
    std::cerr << "twinguard: " << failure << "\n";
    std::cerr << "twinguard: partial results in " << out << "\n";
    return exit_code && *exit_code != 0 ? *exit_code : 1;  // os.exit(0), then an image it could not give: 1
  }
  if (!cmd.quiet) std::cout << "twinguard: finished " << scene << " in " << rt->wall_time_s() << " s\n";
  // What the command's script wrote, then the files of the run itself.
  std::string files;
  using Kind = tg::app::Command::Kind;
  if (cmd.kind == Kind::Optimize)
    files = (cmd.method == "cmaes" ? "cmaes.csv" : "ga.csv") + std::string(", best.json, checkpoint.json, table2.md, plots/");
  else if (cmd.kind == Kind::Sweep)
    files = cmd.random > 0 ? "sweep.csv, summary.json, sweep_state.json" : "sweep.csv, summary.json, sweep_state.json, plots/";
  else if (cmd.kind == Kind::Campaign)
    files = "campaign.csv, summary.json, report.md, plots/, worst/";
  for (const std::string& f : rt->output_files()) files += (files.empty() ? "" : ", ") + f;
  std::cout << "twinguard: results in " << out << "/ (" << files << ")\n";
  return 0;
}

int plot(const tg::app::Command& cmd) {
  if (!fs::exists(cmd.csv)) {
    std::cerr << "twinguard: CSV file not found: " << cmd.csv << "\n";
    return 2;
  }
  try {
    const tg::report::Table t = tg::report::read_csv(cmd.csv);
    // A column the command line names and the file lacks: a bad command line (exit 2).
    std::vector<std::string> named{cmd.x_column};
    named.insert(named.end(), cmd.y_columns.begin(), cmd.y_columns.end());
    named.insert(named.end(), cmd.right_columns.begin(), cmd.right_columns.end());
    for (const std::string& name : named)
      if (t.column(name) < 0) {
        std::string known;
        for (const auto& k : t.columns) known += (known.empty() ? "" : ", ") + k;
        std::cerr << "twinguard: " << cmd.csv << ": no column '" << name << "'; columns are: " << known << "\n";
        return 2;
      }
    auto column = [&](const std::string& name) { return t.values(t.column(name)); };
    tg::report::Plot p;
    p.title = cmd.title.empty() ? cmd.csv : cmd.title;
    p.xlabel = cmd.xlabel.empty() ? cmd.x_column : cmd.xlabel;
    p.ylabel = cmd.ylabel;
    p.ylabel_right = cmd.ylabel_right;
    const std::vector<double> x = column(cmd.x_column);
    auto add = [&](const std::string& name, bool right) {
      tg::report::Series s;
      s.name = name;
      s.x = x;
      s.y = column(name);
      s.markers = cmd.markers;
      s.right_axis = right;
      p.series.push_back(std::move(s));
    };
    for (const auto& y : cmd.y_columns) add(y, false);
    for (const auto& y : cmd.right_columns) add(y, true);
    tg::report::write_png(p, cmd.png);
  } catch (const tg::Error& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 1;
  }
  std::cout << "twinguard: wrote " << cmd.png << "\n";
  return 0;
}

int perceive(const tg::app::Command& cmd) {
  tg::recorded::PerceiveOptions o = tg::app::perceive_options(cmd);
  if (fs::exists(o.out_dir) && !fs::is_directory(o.out_dir)) {
    std::cerr << "twinguard: --out " << o.out_dir << " exists and is not a folder\n";
    return 2;
  }
  for (const std::string& in : cmd.inputs)
    if (!fs::exists(in)) {
      std::cerr << "twinguard: recorded frame not found: " << in << "\n";
      return 2;
    }
  // The other files the command line names: missing ones are bad command lines too.
  for (const std::string& b : cmd.background)
    if (!fs::exists(b)) {
      std::cerr << "twinguard: --background " << b << " not found\n";
      return 2;
    }
  for (const auto& [file, option] : {std::pair{cmd.intrinsics, "--intrinsics"}, std::pair{cmd.trajectory, "--trajectory"}})
    if (!file.empty() && !fs::exists(file)) {
      std::cerr << "twinguard: " << option << " " << file << " not found\n";
      return 2;
    }
  try {
    const auto result = tg::recorded::perceive(o, cmd.quiet ? nullptr : &std::cout);
    if (!cmd.quiet) {
      // The stages that ran, each over the frames it ran on.
      std::string line;
      for (const tg::recorded::NamedStage& s : result.stages) {
        char t[64];
        std::snprintf(t, sizeof t, "%s %.3f", s.name.c_str(), s.stats.mean_s() * 1e3);
        line += (line.empty() ? "" : ", ") + std::string(t);
      }
      std::cout << "twinguard: chain per frame, mean ms: " << line << "\n";
    }
  } catch (const tg::Error& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 1;
  }
  std::cout << "twinguard: results in " << o.out_dir << "/ (perceive.json, *_clusters.pcd|ply, *_volumes.json, *_overlay.png)\n";
  return 0;
}

// twinguard serve: the dashboard until Ctrl-C (app/dashboard.h).
int serve(const tg::app::Command& cmd) {
  const std::string scene = scene_of(cmd);
  if (!fs::exists(scene) || fs::is_directory(scene)) {
    std::cerr << "twinguard: scene file not found: " << scene << "\n";
    return 2;
  }
  if (const std::string why = writable_folder(cmd.runs_dir); !why.empty()) {
    std::cerr << "twinguard: --runs " << cmd.runs_dir << ": " << why << " (sweeps started from the dashboard go there)\n";
    return 2;
  }
  if (!tg::app::is_loopback(cmd.host))
    std::cerr << "twinguard: warning: --host " << cmd.host
              << " lets other machines reach the dashboard, which has no login: anyone who can reach this port can "
                 "change the run and start sweeps\n";
  std::signal(SIGPIPE, SIG_IGN);  // a browser that goes away mid-response is not an error
  tg::app::DashboardOptions o;
  o.live.run = run_options(cmd, scene, "");
  o.live.run.tuning = true;
  o.live.speed = cmd.speed;
  o.live.paused = cmd.paused;
  o.host = cmd.host;
  o.port = cmd.port;
  o.runs_dir = cmd.runs_dir;
  o.threads = cmd.threads;
  tg::app::Dashboard dashboard(o);
  int port = 0;
  try {
    port = dashboard.start();
  } catch (const tg::app::BindError& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 2;
  } catch (const tg::Error& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 1;
  }
  const std::string shown = cmd.host.find(':') != std::string::npos ? "[" + cmd.host + "]" : cmd.host;
  std::cout << "twinguard: dashboard of " << scene << " at http://" << shown << ":" << port << "/ (Ctrl-C stops it)" << std::endl;
  std::thread server([&dashboard] { dashboard.serve(); });
  while (!tg::script::interrupted()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  dashboard.stop();
  server.join();
  std::cout << "twinguard: dashboard stopped" << std::endl;
  return 0;
}

int dispatch(const tg::app::Command& cmd);

// Whether an MPI launcher started this process (mpirun / mpiexec, or srun with PMI or PMIx).
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (const char* e = std::getenv(v); e && *e) return true;
  return false;
}

// Under mpirun or srun: rank 0 runs the command with its batches on the other ranks, which
// evaluate episodes until it is done (app/mpi_backend.h). A world of one rank runs as without.
int mpi_main(int argc, char** argv, const tg::app::Command& cmd, const std::vector<std::string>& args) {
#ifdef TWINGUARD_HAVE_MPI
  std::unique_ptr<tg::app::MpiSession> session;
  try {
    session = std::make_unique<tg::app::MpiSession>(&argc, &argv);
  } catch (const tg::Error& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 2;
  }
  if (session->size() == 1) return dispatch(cmd);
  using Kind = tg::app::Command::Kind;
  const bool rank0 = session->rank() == 0;
  if (cmd.kind == Kind::Help || cmd.kind == Kind::Version) return rank0 ? dispatch(cmd) : 0;
  if (cmd.kind != Kind::Optimize && cmd.kind != Kind::Sweep && cmd.kind != Kind::Campaign) {
    if (rank0)
      std::cerr << "twinguard: this command cannot be distributed over MPI ranks; only optimize, sweep and campaign "
                   "can (run it without mpirun)\n";
    return 2;
  }
  const std::string scene = scene_of(cmd);
  if (const std::string differ = session->check_same(tg::app::command_hash(args, scene)); !differ.empty()) {
    if (rank0) std::cerr << "twinguard: " << differ << "\n";
    return 2;
  }
  if (!rank0) return tg::app::mpi_worker_main(run_options(cmd, scene, ""), cmd.threads, session->rank());
  tg::app::MpiEvaluator evaluator(*session, cmd.threads);
  if (!cmd.quiet)
    std::cout << "twinguard: " << session->size() - 1 << " worker rank(s) x " << cmd.threads
              << " thread(s) evaluate the episodes; this rank runs the loop\n";
  const int code = run(cmd, &evaluator);
  evaluator.stop_workers();
  return code;
#else
  (void)argc;
  (void)argv;
  (void)cmd;
  (void)args;
  const char* n = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (!n) n = std::getenv("PMI_SIZE");
  if (n && std::string(n) != "1") {
    std::cerr << "twinguard: started by an MPI launcher, but this build has no MPI (configure with libopenmpi-dev "
                 "installed and -DTWINGUARD_MPI=ON); every rank would run the whole command\n";
    return 2;
  }
  return dispatch(cmd);
#endif
}

}  // namespace

extern "C" void on_sigint(int sig) {
  // The first Ctrl-C (or SIGTERM) asks long runs to stop at the next episode; a second one ends
  // the process.
  if (tg::script::interrupted()) std::_Exit(128 + sig);
  tg::script::request_interrupt(sig == SIGTERM);
}

int main(int argc, char** argv) {
  tg::configure_heap();
  std::signal(SIGINT, on_sigint);
  std::signal(SIGTERM, on_sigint);
  tg::app::Command cmd;
  const std::vector<std::string> args(argv + 1, argv + argc);
  try {
    cmd = tg::app::parse_command_line(args);
  } catch (const tg::app::UsageError& e) {
    std::cerr << "twinguard: " << e.message << "\n";
    return 2;
  }
  try {
    tg::cpu::check_environment();
  } catch (const tg::Error& e) {
    std::cerr << "twinguard: " << e.what() << "\n";
    return 2;
  }
  if (launched_by_mpi()) return mpi_main(argc, argv, cmd, args);
  return dispatch(cmd);
}

namespace {

int dispatch(const tg::app::Command& cmd) {
  switch (cmd.kind) {
    case tg::app::Command::Kind::Help: std::cout << tg::app::usage_text(cmd.help_topic); return 0;
    case tg::app::Command::Kind::Version:
      std::cout << "twinguard " << TWINGUARD_VERSION << "\n"
                << "  Bullet " << TWINGUARD_BULLET_VERSION << " (double precision), Eigen " << TWINGUARD_EIGEN_VERSION
                << ", " << LUA_RELEASE << "\n";
      std::cout << "  hot loops (rasterizer, depth noise, cloud): "
                << (tg::cpu::avx2() ? "AVX2 build (TWINGUARD_ISA=baseline runs the SSE2 one; the same results)"
                                    : "SSE2 baseline build (no AVX2 on this CPU, or TWINGUARD_ISA=baseline)")
                << "\n";
#ifdef TWINGUARD_HAVE_MPI
      std::cout << "  MPI: " << tg::app::mpi_library()
                << " (mpirun -np N twinguard optimize|sweep|campaign: episodes on ranks 1..N-1)\n";
#else
      std::cout << "  MPI: not built in (install libopenmpi-dev and configure with -DTWINGUARD_MPI=ON)\n";
#endif
      {
        std::string why;
        const auto gl = tg::render::GlContext::create(&why);
        if (gl) {
          std::cout << "  renderer: " << gl->renderer() << " (EGL " << gl->platform() << " platform)\n";
          try {
            const tg::render::DepthBackend b = tg::render::default_depth_backend(gl->renderer());
            std::cout << "  depth-only camera images: "
                      << (b == tg::render::DepthBackend::Cpu ? "CPU rasterizer" : "the GL renderer above")
                      << " (TWINGUARD_DEPTH_RENDERER=auto|gl|cpu)\n";
          } catch (const std::exception& e) {
            std::cout << "  depth-only camera images: " << e.what() << "\n";
          }
        } else {
          std::cout << "  renderer: none: " << why << "\n";
        }
      }
      return 0;
    case tg::app::Command::Kind::Run:
    case tg::app::Command::Kind::Optimize:
    case tg::app::Command::Kind::Sweep:
    case tg::app::Command::Kind::Campaign: return run(cmd);
    case tg::app::Command::Kind::Repl: {
      std::string scene = cmd.scene;
      if (!scene.empty() && !fs::exists(scene)) {
        std::cerr << "twinguard: scene file not found: " << scene << "\n";
        return 2;
      }
      // Ctrl-C stops the statement that runs; SIGTERM ends the session at once (it has no
      // outputs to keep), as it ends other interactive tools.
      std::signal(SIGTERM, SIG_DFL);
      return tg::app::run_repl(scene, project_root(), cmd.seed, std::cin, std::cout, isatty(STDIN_FILENO) != 0);
    }
    case tg::app::Command::Kind::Plot: return plot(cmd);
    case tg::app::Command::Kind::Perceive: return perceive(cmd);
    case tg::app::Command::Kind::Serve: return serve(cmd);
  }
  return 0;
}

}  // namespace
