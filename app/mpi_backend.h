#pragma once
// Scale-out on MPI (OpenMPI, `mpirun -np N twinguard optimize|sweep|campaign ...`): rank 0 runs
// the command as usual, its Lua loop (GA, CMA-ES, sweep, campaign) included; the other ranks
// load the same scene, each with --threads worker runtimes of its own, and evaluate the
// episodes of tg.evaluate's batches that rank 0 hands them.
//
// What crosses the wire: per episode its index in the batch, its parameter values, its seed and
// its time limit; back, its result (fitness, failure reason, the numbers and groups of numbers
// the episode returned, its wall time). Never the world: every rank builds its Model from the
// same scene file and command line, which start-up checks with a hash. Numbers travel as the
// machine's doubles (the ranks must share a byte order).
//
// Work is handed out one episode at a time: each worker rank holds at most 2 x --threads
// episodes (one running and one waiting per thread), and gets the next one as soon as one of
// its results comes back. Results are stored by their
// index, so a batch comes back in submission order whatever the ranks and threads: the run's
// files are those of the threaded run with the same seed.
//
// Faults: a rank that dies ends the job (mpirun stops every rank and says which one died);
// what the command had finished is in its run folder (checkpoints are replaced whole), and
// `--resume` goes on from there, with or without mpirun. Ctrl-C on rank 0 stops the batch:
// the worker ranks are told, episodes not yet started are not run, and the command keeps its
// results as it does on threads.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cli.h"
#include "script/runtime.h"

namespace tg::app {

// "Open MPI v4.1.4, ..." of the library built in, or "" in a build without MPI.
std::string mpi_library();

// MPI_Init_thread and MPI_Finalize, with this process's rank and the world's size.
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  // Collective: every rank gives the hash of its command line and scene file. "" when all
  // agree; otherwise the same message on every rank, naming the first rank that differs.
  std::string check_same(std::uint64_t hash) const;
  // Collective: whether every rank is fine (ok) to go on.
  bool all_ok(bool ok) const;

 private:
  int rank_ = 0, size_ = 1;
};

// The hash check_same compares: the arguments and the scene file's bytes.
std::uint64_t command_hash(const std::vector<std::string>& args, const std::string& scene_path);

// Rank 0's tg.evaluate backend: hands each batch's episodes to ranks 1..size-1, `threads` at a
// time per rank. stop_workers() (also in the destructor) tells every worker rank to finish.
class MpiEvaluator : public script::RemoteEvaluator {
 public:
  MpiEvaluator(const MpiSession& session, int threads);
  ~MpiEvaluator() override;
  void evaluate(const std::vector<script::EpisodeJob>& jobs, std::vector<script::EpisodeResult>& results,
                const std::function<bool(script::EpisodeResult&)>& skip) override;
  int ranks() const override { return session_.size() - 1; }
  void stop_workers();
  // Episodes evaluated on the worker ranks so far.
  long long episodes() const { return episodes_; }

 private:
  void wait_ready();
  const MpiSession& session_;
  int threads_;
  bool ready_ = false, stopped_ = false;
  long long episodes_ = 0;
  double episode_wall_s_ = 0.0;  // the episodes' own wall time, summed
};

// A worker rank (rank > 0, inside an MpiSession): loads the scene of `options` (tuning on, writing nothing), makes
// `threads` worker runtimes and serves rank 0 until it says stop. Returns the exit code.
int mpi_worker_main(script::RunOptions options, int threads, int rank);

}  // namespace tg::app
