#pragma once
// twinguard serve: the dashboard's HTTP server (cpp-httplib) over the live run (live_run.h),
// sweeps started from the page (scripts/sweep.lua on worker threads, into a run folder) and the
// run folders under the runs directory. The page itself (app/web) is compiled into the binary.
//
// Endpoints (JSON unless said; a bad request is a 400 with {"error": "..."}):
//   GET  /  /app.js  /style.css           the page
//   GET  /api/status                      the live run: state, time, speed, last change, figures
//   GET  /api/params                      the scene's parameters, values and how a change applies
//   POST /api/params      {"name": value} change parameters (last write wins)
//   GET  /api/params/export               the values as a params file (twinguard run --set params_file=)
//   POST /api/control     {"action": ...} pause | resume | step {seconds} | reset | speed {speed} | loop {on}
//   GET  /api/series?since=ID             samples newer than ID (polling)
//   GET  /api/stream?since=ID             the same as Server-Sent Events, with the status
//   GET  /api/frame.png                   the newest cell image
//   GET  /api/camera.png?camera=I         camera I's newest depth image (false colour)
//   POST /api/sweep       {"params": [{name, lo, hi, n, log}], "threads": N}; GET /api/sweep; POST /api/sweep/stop
//   GET  /api/runs                        the run folders; GET /api/runs/NAME; GET /api/runs/NAME/files/PATH
// No endpoint takes a file path, except a file of a run folder: NAME must be a folder listed
// under the runs directory and PATH one of the files its listing shows (no "..", no links).
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "live_run.h"

namespace httplib {
class Server;
}

namespace tg::app {

// The port could not be had (taken, or not an address of this machine).
class BindError : public Error {
 public:
  using Error::Error;
};

struct DashboardOptions {
  LiveOptions live;
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port
  std::string runs_dir = "out";
  int threads = 2;  // a sweep's worker threads by default
  int max_streams = 6;  // Server-Sent Event clients at once (more get a 503 and can poll)
};

// Whether `host` names this machine only (127.0.0.0/8, ::1, localhost).
bool is_loopback(const std::string& host);
// Whether `name` may name a run folder: letters, digits, '.', '_', '-', not "." or "..".
bool valid_run_name(const std::string& name);

class Dashboard {
 public:
  explicit Dashboard(DashboardOptions options);
  ~Dashboard();
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;

  // Loads the scene (tg::Error with its message) and binds the port (BindError); returns the
  // port.
  int start();
  // Serves until stop() (from another thread or a signal watcher).
  void serve();
  void stop();
  LiveRun& live() { return *live_; }
  int port() const { return port_; }
  int open_streams() const { return streams_.load(); }

 private:
  struct Sweep;
  void routes();
  DashboardOptions options_;
  std::unique_ptr<LiveRun> live_;
  std::unique_ptr<httplib::Server> server_;
  std::unique_ptr<Sweep> sweep_;
  std::mutex sweep_m_;
  std::atomic<int> streams_{0};
  std::atomic<bool> stopping_{false};
  int port_ = 0;
};

}  // namespace tg::app
