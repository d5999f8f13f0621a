// The MPI backend as a user runs it (app/mpi_backend.h): `mpirun -np 3` on this machine gives
// the files of the threaded run with the same seed (optimize, sweep, campaign), a worker rank
// killed mid-run ends the job without a hang and --resume finishes it exactly, Ctrl-C on rank
// 0 stops every rank with the results kept, and commands or ranks that cannot run together are
// refused with exit 2.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "test_support.h"

namespace tg::app {
namespace {

using Result = test::CliResult;

// Leak checks off: Open MPI's own allocations at exit, and llvmpipe's (see campaign_test).
const std::string kEnv = "ASAN_OPTIONS=detect_leaks=0";
const std::string kMpirunOnly = "mpirun --oversubscribe --allow-run-as-root -x ASAN_OPTIONS ";
const std::string kMpirun = kEnv + " " + kMpirunOnly;

Result twinguard(const std::string& args) { return test::run_twinguard(args, kEnv); }
Result mpirun(int ranks, const std::string& args) {
  return test::run_shell(kMpirun + "-np " + std::to_string(ranks) + " " + TWINGUARD_BINARY + " " + args);
}

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A CSV without the named column (a wall-clock one).
std::string without_column(const std::string& text, const std::string& column) {
  std::istringstream in(text);
  std::string line, out;
  int drop = -1;
  for (bool header = true; std::getline(in, line); header = false) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) cells.push_back(std::exchange(cell, {}));
      else cell += c;
    }
    cells.push_back(cell);
    if (header)
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == column) drop = static_cast<int>(i);
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (static_cast<int>(i) != drop) out += cells[i] + ",";
    out += "\n";
  }
  EXPECT_GE(drop, 0) << "no column " << column;
  return out;
}

bool have_mpirun() { return test::run_shell("command -v mpirun").code == 0; }

#ifdef TWINGUARD_SANITIZED_BUILD
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
constexpr const char* kSlowUnderSanitizers = "whole runs through mpirun take minutes under the sanitizers: the Release suite runs this";

// Starts `mpirun -np 3 twinguard ARGS --out OUT` in the background, waits for OUT's first
// checkpoint, sends `signal` to the process of rank `rank`, and waits for the job (at most
// 120 s: exit 124 is a hang). Returns the job's exit code; its output is in LOG.
int signal_rank_mid_run(const test::TempDir& d, const std::string& args, const std::string& out, int rank,
                        const std::string& signal, const std::string& log) {
  const std::string script = d.path("signal.sh");
  std::ofstream(script) << "export " << kEnv << "\n( timeout 120 " << kMpirunOnly << "-np 3 " << TWINGUARD_BINARY << " " << args << " --out " << out
                        << " > " << log << " 2>&1; echo $? > " << d.path("rc") << " ) &\n"
                        << "for i in $(seq 1 1200); do [ -f " << out << "/checkpoint.json ] && break; sleep 0.05; done\n"
                        << "for p in $(pgrep -f -- '--out " << out << "'); do\n"
                        << "  tr '\\0' '\\n' < /proc/$p/environ 2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=" << rank
                        << " && kill -" << signal << " $p\n"
                        << "done\nwait\n";
  test::run_shell("bash " + script);
  const std::string rc = read(d.path("rc"));
  return rc.empty() ? -1 : std::stoi(rc);
}

const std::string kStepPole = test::root_path("scenes/step_pole.lua");

TEST(Mpi, VersionSaysMpiIsIn) {
  const Result r = twinguard("--version");
  EXPECT_NE(r.out.find("MPI: Open MPI"), std::string::npos) << r.out;
}

TEST(Mpi, OptimizeAndSweepOnThreeRanksGiveTheThreadedFiles) {
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed (apt install openmpi-bin)";
  test::TempDir d;
  const std::string opt = "optimize " + kStepPole + (kSanitized ? " --population 4 --generations 1" : " --population 8 --generations 3") +
                          " --seed 2 --quiet ";
  Result r = twinguard(opt + "--threads 2 --out " + d.path("threads"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = mpirun(3, opt + "--threads 1 --out " + d.path("mpi"));
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"ga.csv", "best.json", "table2.md"})
    EXPECT_EQ(read(d.path(std::string("threads/") + f)), read(d.path(std::string("mpi/") + f))) << f;
  EXPECT_FALSE(read(d.path("mpi/ga.csv")).empty());
  // Two threads per rank, and a sweep: the same points in the same order. With the dampers,
  // d0_a = 0.05 is not above ds = 0.05: those episodes fail on the worker ranks, with the reason.
  const std::string sweep = "sweep " + kStepPole + (kSanitized ? " --grid kp_a=0.001:2:2" : " --grid kp_a=0.001:2:3") +
                            " --grid d0_a=0.05:1:2 --set avoidance=damper --quiet ";
  r = twinguard(sweep + "--threads 2 --out " + d.path("sweep-threads"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = mpirun(3, sweep + "--threads 2 --out " + d.path("sweep-mpi"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read(d.path("sweep-threads/sweep.csv")), read(d.path("sweep-mpi/sweep.csv")));
  EXPECT_NE(read(d.path("sweep-mpi/sweep.csv")).find("ds must be >= 0 and below d0"), std::string::npos);
}

TEST(Mpi, CampaignOnThreeRanksGivesTheThreadedCampaign) {
  if (kSanitized) GTEST_SKIP() << kSlowUnderSanitizers;
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed (apt install openmpi-bin)";
  if (twinguard("--version").out.find("renderer: none") != std::string::npos) GTEST_SKIP() << "no EGL display here";
  test::TempDir d;
  const std::string c = "campaign " + test::root_path("scenes/coexistence.lua") +
                        " --runs 3 --seed 11 --set mode=kinematic --set duration=7 ";
  Result r = twinguard(c + "--threads 2 --out " + d.path("threads"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = mpirun(3, c + "--threads 1 --out " + d.path("mpi"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string a = read(d.path("threads/campaign.csv")), b = read(d.path("mpi/campaign.csv"));
  EXPECT_EQ(without_column(a, "wall_time_s"), without_column(b, "wall_time_s"));
  EXPECT_NE(read(d.path("mpi/report.md")).find("2 MPI rank(s) x 1 thread(s)"), std::string::npos);
}

// A worker rank killed mid-run: mpirun ends the job (no hang) and says which rank died; the
// generations finished are kept, and --resume on threads gives the uninterrupted run's files.
TEST(Mpi, AKilledWorkerRankEndsTheJobAndResumeFinishesIt) {
  if (kSanitized) GTEST_SKIP() << kSlowUnderSanitizers;
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed (apt install openmpi-bin)";
  test::TempDir d;
  const std::string opt = "optimize " + kStepPole + " --population 16 --generations 12 --seed 3 --quiet ";
  const std::string out = d.path("killed");
  const int code = signal_rank_mid_run(d, opt + "--threads 1", out, 2, "9", d.path("mpi.log"));
  const std::string log = read(d.path("mpi.log"));
  EXPECT_NE(code, 0) << log;
  EXPECT_NE(code, 124) << "the job hung after a rank died\n" << log;
  EXPECT_NE(log.find("rank 2"), std::string::npos) << log;
  ASSERT_TRUE(std::filesystem::exists(out + "/checkpoint.json")) << log;
  Result r = twinguard(opt + "--threads 2 --resume --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  r = twinguard(opt + "--threads 2 --out " + d.path("reference"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read(out + "/ga.csv"), read(d.path("reference/ga.csv")));
  EXPECT_EQ(read(out + "/best.json"), read(d.path("reference/best.json")));
}

// Ctrl-C on rank 0: every rank stops, exit 0, the generations done kept; --resume goes on.
TEST(Mpi, CtrlCOnRankZeroStopsEveryRankAndKeepsTheResults) {
  if (kSanitized) GTEST_SKIP() << kSlowUnderSanitizers;
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed (apt install openmpi-bin)";
  test::TempDir d;
  const std::string opt = "optimize " + kStepPole + " --population 16 --generations 12 --seed 3 --quiet ";
  const std::string out = d.path("int");
  const int code = signal_rank_mid_run(d, opt + "--threads 1", out, 0, "INT", d.path("mpi.log"));
  const std::string log = read(d.path("mpi.log"));
  EXPECT_EQ(code, 0) << log;
  EXPECT_NE(log.find("interrupted (Ctrl-C); what was computed is kept"), std::string::npos) << log;
  Result r = twinguard(opt + "--threads 2 --resume --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  r = twinguard(opt + "--threads 2 --out " + d.path("reference"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read(out + "/ga.csv"), read(d.path("reference/ga.csv")));
}

TEST(Mpi, CommandsAndRanksThatCannotRunTogetherExitTwo) {
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed (apt install openmpi-bin)";
  test::TempDir d;
  Result r = mpirun(2, "run " + kStepPole + " --out " + d.path("run"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("cannot be distributed over MPI ranks; only optimize, sweep and campaign"), std::string::npos) << r.out;
  r = mpirun(2, "plot " + d.path("none.csv") + " --x t --y f --out " + d.path("p.png"));
  EXPECT_EQ(r.code, 2) << r.out;
  r = mpirun(2, "optimize " + kStepPole + " --threads 0 --out " + d.path("t0"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--threads"), std::string::npos) << r.out;
  // Two ranks started with different parameters: the hash at start-up differs.
  const std::string a = std::string(TWINGUARD_BINARY) + " optimize " + kStepPole + " --population 4 --generations 1 --quiet --out " +
                        d.path("mix");
  r = test::run_shell(kMpirun + "-np 1 " + a + " : -np 1 " + a + " --set kp_a=0.2");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("rank 1 of 2 was started with another command line or another scene file"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(d.path("mix/ga.csv")));
}

}  // namespace
}  // namespace tg::app
