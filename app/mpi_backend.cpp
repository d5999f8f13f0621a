#include "mpi_backend.h"

#include <mpi.h>

#include <sched.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <iterator>
#include <mutex>
#include <string_view>
#include <thread>

#include "core/error.h"
#include "core/hash.h"
#include "script/interrupt.h"

namespace tg::app {
namespace {

// Message tags. Rank 0 -> workers: Job, Interrupt, Stop. Workers -> rank 0: Ready, Result.
enum Tag : int { kJob = 1, kResult = 2, kStop = 3, kInterrupt = 4, kReady = 5 };

// A byte buffer written and read in the same order on both sides.
class Packer {
 public:
  void u64(std::uint64_t v) { raw(&v, sizeof v); }
  void f64(double v) { raw(&v, sizeof v); }
  void str(const std::string& s) {
    u64(s.size());
    raw(s.data(), s.size());
  }
  const std::vector<char>& bytes() const { return b_; }

 private:
  void raw(const void* p, std::size_t n) {
    const char* c = static_cast<const char*>(p);
    b_.insert(b_.end(), c, c + n);
  }
  std::vector<char> b_;
};

class Unpacker {
 public:
  explicit Unpacker(const std::vector<char>& b) : b_(b) {}
  std::uint64_t u64() {
    std::uint64_t v;
    raw(&v, sizeof v);
    return v;
  }
  double f64() {
    double v;
    raw(&v, sizeof v);
    return v;
  }
  std::string str() {
    const std::uint64_t n = u64();
    if (n > b_.size() - at_) throw Error("mpi: a message ends inside a string");
    std::string s(b_.data() + at_, n);
    at_ += n;
    return s;
  }

 private:
  void raw(void* p, std::size_t n) {
    if (n > b_.size() - at_) throw Error("mpi: a message ends early");
    std::memcpy(p, b_.data() + at_, n);
    at_ += n;
  }
  const std::vector<char>& b_;
  std::size_t at_ = 0;
};

void send(const std::vector<char>& bytes, int to, int tag) {
  MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, to, tag, MPI_COMM_WORLD);
}

// The message that MPI_Iprobe found (status), received whole.
std::vector<char> receive(const MPI_Status& status) {
  int n = 0;
  MPI_Get_count(&status, MPI_BYTE, &n);
  std::vector<char> b(static_cast<std::size_t>(n));
  MPI_Recv(b.data(), n, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return b;
}

// Polls instead of blocking (Open MPI's blocking calls spin on a core), so that Ctrl-C and the
// worker threads' results are seen at once.
bool probe(int source, int tag, MPI_Status& status) {
  int flag = 0;
  MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &status);
  return flag != 0;
}

// The pause between polls: 20 us after a message, doubling while nothing comes, up to 1 ms (or
// a lower ceiling). A rank waiting on long episodes then wakes a thousand times a second, not
// fifty thousand (which took a tenth of a core from the episodes), and a message waits at most
// 1 ms.
class Backoff {
 public:
  void reset() { us_ = kMin; }
  // A lower ceiling than 1 ms (never below 1 us; 0 is a poll without sleeping).
  void cap_us(double us) { max_ = static_cast<int>(std::clamp(us, 0.0, static_cast<double>(kMax))); }
  void pause() {
    const auto us = next();
    if (us.count() > 0) std::this_thread::sleep_for(us);
  }
  std::chrono::microseconds next() {
    const int us = std::min(us_, max_);
    us_ = std::min(kMax, 2 * us_);
    return std::chrono::microseconds(us);
  }

 private:
  static constexpr int kMin = 20, kMax = 1000;
  int us_ = kMin, max_ = kMax;
};

std::vector<char> pack_job(std::uint64_t index, const script::EpisodeJob& j) {
  Packer p;
  p.u64(index);
  p.u64(j.seed ? 1 : 0);
  p.u64(j.seed.value_or(0));
  p.f64(j.timeout_s);
  p.u64(j.params.size());
  for (const auto& [name, v] : j.params) {
    p.str(name);
    p.f64(v);
  }
  return p.bytes();
}

script::EpisodeJob unpack_job(const std::vector<char>& b, std::uint64_t& index) {
  Unpacker u(b);
  script::EpisodeJob j;
  index = u.u64();
  const bool has_seed = u.u64() != 0;
  const std::uint64_t seed = u.u64();
  if (has_seed) j.seed = seed;
  j.timeout_s = u.f64();
  const std::uint64_t n = u.u64();
  for (std::uint64_t k = 0; k < n; ++k) {
    std::string name = u.str();
    const double v = u.f64();
    j.params.emplace_back(std::move(name), v);
  }
  return j;
}

std::vector<char> pack_result(std::uint64_t index, const script::EpisodeResult& r) {
  Packer p;
  p.u64(index);
  p.f64(r.f);
  p.str(r.failure);
  p.u64(r.values.size());
  for (const auto& [name, v] : r.values) {
    p.str(name);
    p.f64(v);
  }
  p.u64(r.groups.size());
  for (const auto& [name, g] : r.groups) {
    p.str(name);
    p.u64(g.size());
    for (const auto& [k, v] : g) {
      p.str(k);
      p.f64(v);
    }
  }
  p.f64(r.wall_s);
  p.u64(r.params_read.size());
  for (const std::string& name : r.params_read) p.str(name);
  return p.bytes();
}

script::EpisodeResult unpack_result(const std::vector<char>& b, std::uint64_t& index) {
  Unpacker u(b);
  script::EpisodeResult r;
  index = u.u64();
  r.f = u.f64();
  r.failure = u.str();
  const std::uint64_t nv = u.u64();
  for (std::uint64_t k = 0; k < nv; ++k) {
    std::string name = u.str();
    const double v = u.f64();
    r.values.emplace_back(std::move(name), v);
  }
  const std::uint64_t ng = u.u64();
  for (std::uint64_t k = 0; k < ng; ++k) {
    std::string name = u.str();
    const std::uint64_t n = u.u64();
    std::vector<std::pair<std::string, double>> g;
    for (std::uint64_t i = 0; i < n; ++i) {
      std::string key = u.str();
      const double v = u.f64();
      g.emplace_back(std::move(key), v);
    }
    r.groups.emplace_back(std::move(name), std::move(g));
  }
  r.wall_s = u.f64();
  const std::uint64_t nr = u.u64();
  for (std::uint64_t k = 0; k < nr; ++k) r.params_read.push_back(u.str());
  return r;
}

}  // namespace

std::string mpi_library() {
  char text[MPI_MAX_LIBRARY_VERSION_STRING];
  int n = 0;
  MPI_Get_library_version(text, &n);
  std::string s(text, static_cast<std::size_t>(n));
  const std::size_t cut = s.find_first_of(",\n");
  return cut == std::string::npos ? s : s.substr(0, cut);
}

MpiSession::MpiSession(int* argc, char*** argv) {
  int provided = 0;
  if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) throw Error("mpi: MPI_Init_thread failed");
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() { MPI_Finalize(); }

std::string MpiSession::check_same(std::uint64_t hash) const {
  std::vector<std::uint64_t> all(static_cast<std::size_t>(size_));
  MPI_Allgather(&hash, 1, MPI_UINT64_T, all.data(), 1, MPI_UINT64_T, MPI_COMM_WORLD);
  for (int r = 1; r < size_; ++r)
    if (all[static_cast<std::size_t>(r)] != all[0])
      return "rank " + std::to_string(r) + " of " + std::to_string(size_) +
             " was started with another command line or another scene file than rank 0 (every rank must load the same "
             "scene with the same options; check the file on each host)";
  return "";
}

bool MpiSession::all_ok(bool ok) const {
  int mine = ok ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  return all == 1;
}

std::uint64_t command_hash(const std::vector<std::string>& args, const std::string& scene_path) {
  Hasher h;
  for (const std::string& a : args) {
    h.add_bytes(a.data(), a.size());
    h.add_bytes("", 1);
  }
  std::ifstream in(scene_path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  h.add_bytes(text.data(), text.size());
  return h.value();
}

MpiEvaluator::MpiEvaluator(const MpiSession& session, int threads) : session_(session), threads_(threads) {}

MpiEvaluator::~MpiEvaluator() { stop_workers(); }

void MpiEvaluator::stop_workers() {
  if (stopped_) return;
  stopped_ = true;
  const std::vector<char> none;
  for (int r = 1; r < session_.size(); ++r) send(none, r, kStop);
}

// Every worker rank says once that it loaded the scene, or why it could not.
void MpiEvaluator::wait_ready() {
  if (ready_) return;
  std::string errors;
  Backoff wait;
  for (int seen = 1; seen < session_.size();) {
    MPI_Status st;
    if (!probe(MPI_ANY_SOURCE, kReady, st)) {
      wait.pause();
      continue;
    }
    const std::vector<char> b = receive(st);
    const std::string why(b.begin(), b.end());
    if (!why.empty()) errors += (errors.empty() ? "" : "; ") + ("rank " + std::to_string(st.MPI_SOURCE) + ": " + why);
    ++seen;
  }
  if (!errors.empty()) throw Error("mpi: worker ranks could not load the scene: " + errors);
  ready_ = true;
}

void MpiEvaluator::evaluate(const std::vector<script::EpisodeJob>& jobs, std::vector<script::EpisodeResult>& results,
                            const std::function<bool(script::EpisodeResult&)>& skip) {
  if (stopped_) throw Error("mpi: the worker ranks were already stopped");
  wait_ready();
  const std::size_t n = jobs.size();
  std::size_t next = 0, done = 0;
  bool told_interrupt = false;
  // The next job that is to run goes to rank r (jobs skipped on the way count as done).
  const auto hand_out = [&](int r) {
    while (next < n && skip(results[next])) {
      ++next;
      ++done;
    }
    if (next < n) {
      send(pack_job(next, jobs[next]), r, kJob);
      ++next;
    }
  };
  // Two episodes per worker thread in flight: the next one waits on the rank when a thread
  // finishes, so the round trip to this rank is hidden behind an episode.
  for (int s = 0; s < 2 * threads_; ++s)
    for (int r = 1; r < session_.size(); ++r) hand_out(r);
  Backoff wait;
  while (done < n) {
    if (!told_interrupt && script::interrupted()) {
      // Ctrl-C or SIGTERM: the worker ranks stop starting episodes; what runs comes back. The
      // message says which, so that their episodes' failures name it as this rank's do.
      const bool terminate = std::string_view(script::interrupt_cause()) == "SIGTERM";
      const std::vector<char> cause(1, terminate ? 1 : 0);
      for (int r = 1; r < session_.size(); ++r) send(cause, r, kInterrupt);
      told_interrupt = true;
    }
    MPI_Status st;
    if (!probe(MPI_ANY_SOURCE, kResult, st)) {
      // Short episodes: poll more often (at most 1/20 of an episode between polls).
      wait.cap_us(episodes_ > 0 ? 1e6 * episode_wall_s_ / static_cast<double>(episodes_) / 20.0 : 1000.0);
      wait.pause();
      continue;
    }
    wait.reset();
    std::uint64_t index = 0;
    script::EpisodeResult r = unpack_result(receive(st), index);
    episode_wall_s_ += r.wall_s;
    if (index >= n) throw Error("mpi: rank " + std::to_string(st.MPI_SOURCE) + " returned episode " + std::to_string(index) +
                                " of a batch of " + std::to_string(n));
    results[index] = std::move(r);
    ++done;
    ++episodes_;
    hand_out(st.MPI_SOURCE);
  }
}

int mpi_worker_main(script::RunOptions options, int threads, int rank) {
  options.tuning = true;
  options.out_dir.clear();
  options.frames_dir.clear();
  options.video_path.clear();
  options.remote = nullptr;
  options.stop_on_interrupt = false;
  std::unique_ptr<script::Runtime> host;
  std::vector<std::unique_ptr<script::Runtime>> workers;
  std::string why;
  try {
    host = std::make_unique<script::Runtime>(options);
    host->run();
    if (!host->has_episode()) throw Error("the scene registers no episode (tg.episode)");
    for (int k = 0; k < threads; ++k) workers.push_back(host->make_worker());
  } catch (const std::exception& e) {
    why = e.what();
    if (why.empty()) why = "an unknown error";
  }
  send(std::vector<char>(why.begin(), why.end()), 0, kReady);
  // mpirun binds each rank to one core when there are two ranks or fewer: --threads would then
  // share it. Say so rather than run at half speed unexplained.
  cpu_set_t cpus;
  CPU_ZERO(&cpus);
  if (sched_getaffinity(0, sizeof cpus, &cpus) == 0 && CPU_COUNT(&cpus) < threads)
    std::cerr << "twinguard: warning: rank " << rank << " may use " << CPU_COUNT(&cpus) << " core(s) (its CPU binding) for --threads "
              << threads << "; start mpirun with --bind-to none, or --map-by slot:PE=" << threads << "\n";

  // The worker threads take jobs from the inbox and leave results in the outbox; this thread
  // alone talks MPI (MPI_THREAD_FUNNELED).
  std::mutex m;
  std::condition_variable cv, result_cv;
  std::deque<std::pair<std::uint64_t, script::EpisodeJob>> inbox;
  std::deque<std::pair<std::uint64_t, script::EpisodeResult>> outbox;
  bool stopping = false;
  std::vector<std::thread> pool;
  for (std::size_t k = 0; k < workers.size(); ++k)
    pool.emplace_back([&, k] {
      for (;;) {
        std::pair<std::uint64_t, script::EpisodeJob> job;
        {
          std::unique_lock lock(m);
          cv.wait(lock, [&] { return stopping || !inbox.empty(); });
          if (stopping) return;
          job = std::move(inbox.front());
          inbox.pop_front();
        }
        script::EpisodeResult r;
        if (script::interrupted()) {
          r = script::EpisodeResult::cut_short("interrupted");
        } else {
          try {
            r = workers[k]->run_episode(job.second.params, job.second.timeout_s, job.second.seed);
          } catch (const std::exception& e) {
            r = {};
            r.failure = e.what();
          }
        }
        {
          std::lock_guard lock(m);
          outbox.emplace_back(job.first, std::move(r));
        }
        result_cv.notify_one();
      }
    });
  bool stop = false;
  Backoff wait;
  while (!stop) {
    bool busy = false;
    MPI_Status st;
    if (probe(0, MPI_ANY_TAG, st)) {
      busy = true;
      const std::vector<char> b = receive(st);
      if (st.MPI_TAG == kStop) {
        stop = true;
      } else if (st.MPI_TAG == kInterrupt) {
        script::request_interrupt(!b.empty() && b[0] == 1);
      } else if (st.MPI_TAG == kJob) {
        std::uint64_t index = 0;
        script::EpisodeJob job = unpack_job(b, index);
        if (workers.empty()) {  // the scene did not load: every job fails with the reason
          script::EpisodeResult r;
          r.failure = why;
          send(pack_result(index, r), 0, kResult);
        } else {
          std::lock_guard lock(m);
          inbox.emplace_back(index, std::move(job));
          cv.notify_one();
        }
      }
    }
    std::deque<std::pair<std::uint64_t, script::EpisodeResult>> ready;
    {
      std::lock_guard lock(m);
      ready.swap(outbox);
    }
    for (const auto& [index, r] : ready) send(pack_result(index, r), 0, kResult);
    busy = busy || !ready.empty();
    if (busy) {
      wait.reset();
    } else {
      // Until a result is ready (sent at once) or it is time to look for messages again.
      std::unique_lock lock(m);
      result_cv.wait_for(lock, wait.next(), [&] { return !outbox.empty(); });
    }
  }
  {
    std::lock_guard lock(m);
    stopping = true;
  }
  cv.notify_all();
  for (auto& t : pool) t.join();
  return 0;
}

}  // namespace tg::app
