// twinguard serve at the HTTP level (app/dashboard.h): the 400s, the path rules of the run
// folders, a stream client that goes away, a live change read back from the running controller,
// a restart and a reload, the controls, and a sweep that fills in, stops and keeps its results.
// The dashboard runs in this process on a free loopback port; the browser test is
// tests/app/dashboard_browser_test.py.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <netinet/in.h>
#include <arpa/inet.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include "dashboard.h"
#include "test_support.h"
// After Eigen: <resolv.h>, which httplib includes, defines _res, a name Eigen's headers use.
#include <httplib.h>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Waits (polling, up to `limit_s`) until `done` holds; the tests wait for events, never time them.
bool eventually(const std::function<bool()>& done, double limit_s = 60.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

class Serve : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { std::signal(SIGPIPE, SIG_IGN); }

  void start(const std::vector<std::string>& sets = {"duration=60"}, bool render = false, double speed = 1.0) {
    runs_ = fs::temp_directory_path() / ("tg_serve_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(runs_);
    fs::create_directories(runs_);
    tg::app::DashboardOptions o;
    o.live.run.scene_path = tg::test::root_path("scenes/step_pole.lua");
    o.live.run.root = TWINGUARD_ROOT_DIR;
    o.live.run.sets = sets;
    o.live.render = render;
    o.live.speed = speed;
    o.host = "127.0.0.1";
    o.port = 0;
    o.runs_dir = runs_.string();
    o.threads = 2;
    o.max_streams = 2;
    dashboard_ = std::make_unique<tg::app::Dashboard>(o);
    port_ = dashboard_->start();
    server_ = std::thread([this] { dashboard_->serve(); });
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client_->set_read_timeout(30, 0);
  }
  void TearDown() override {
    if (dashboard_) dashboard_->stop();
    if (server_.joinable()) server_.join();
    fs::remove_all(runs_);
  }
  json get(const std::string& path, int expect = 200) {
    auto r = client_->Get(path.c_str());
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, expect) << path << ": " << r->body;
    return json::parse(r->body, nullptr, false);
  }
  json post(const std::string& path, const std::string& body, int expect = 200) {
    auto r = client_->Post(path.c_str(), body, "application/json");
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, expect) << path << " " << body << ": " << r->body;
    return json::parse(r->body, nullptr, false);
  }
  json status() { return get("/api/status"); }
  bool running() {
    const json s = status();
    return s.value("state", "") == "running" && s.value("t", 0.0) > 0.05;
  }

  fs::path runs_;
  std::unique_ptr<tg::app::Dashboard> dashboard_;
  std::thread server_;
  std::unique_ptr<httplib::Client> client_;
  int port_ = 0;
};

TEST_F(Serve, BadRequestsAre400WithAJsonErrorAndTheRunGoesOn) {
  start();
  ASSERT_TRUE(eventually([&] { return running(); }));
  const int episode = status()["episode"].get<int>();
  struct Case {
    std::string method, path, body, says;
  };
  const std::vector<Case> cases = {
      {"POST", "/api/params", R"({"kp_a": 5})", "kp_a = 5 is out of range (0.001 .. 2)"},
      {"POST", "/api/params", R"({"kp_a": -1e300})", "out of range"},
      {"POST", "/api/params", R"({"kp_a": "fast"})", "kp_a must be a number"},
      {"POST", "/api/params", R"({"kp_b": 0.2})", "unknown parameter 'kp_b'; the scene's parameters are: params_file, kp_s"},
      {"POST", "/api/params", R"({"params_file": "/etc/passwd"})", "takes free text"},
      {"POST", "/api/params", R"({"mode": "quantum"})", "not one of its choices: dynamic, kinematic"},
      {"POST", "/api/params", R"({"regularize": 1})", "must be true or false"},
      {"POST", "/api/params", R"({"record_every": 2.5})", "must be a whole number"},
      {"POST", "/api/params", R"({"kp_a": 0.2)", "the request body must be JSON"},
      {"POST", "/api/params", R"({"kp_a": 1e999})", "the request body must be JSON of finite numbers"},  // was a 500
      {"POST", "/api/params", "[]", "expected an object of parameter values"},
      {"POST", "/api/params", R"({"kp_a": 0.2, "d0_a": 7})", "d0_a = 7 is out of range"},
      {"POST", "/api/control", R"({"action": "warp"})", "unknown action 'warp'; actions are: pause, resume, step"},
      {"POST", "/api/control", R"({"action": "speed", "speed": -2})", "speed = -2 is out of range"},
      {"POST", "/api/control", R"({"action": "speed", "speed": 0.001})", "out of range (0.05 .. 1000"},
      {"POST", "/api/control", R"({"action": "step", "seconds": "x"})", "seconds must be a number"},
      {"POST", "/api/control", R"({"action": "loop"})", "loop needs on = true or false"},
      {"POST", "/api/control", R"({"go": 1})", "expected {\"action\""},
      {"GET", "/api/series?since=abc", "", "since must be a whole number"},
      {"GET", "/api/series?since=-3", "", "since must be a whole number"},
      {"GET", "/api/series?limit=0", "", "limit must be a whole number from 1"},
      {"GET", "/api/series?sice=3", "", "unknown query parameter 'sice'; known: since, limit"},
      {"GET", "/api/status?x=1", "", "this endpoint takes none"},
      {"GET", "/api/camera.png?camera=0", "", "this episode has no cameras"},
      {"GET", "/api/camera.png?camera=-1", "", "camera must be a whole number from 0"},
      {"POST", "/api/sweep", R"({"params": []})", "one or two parameters"},
      {"POST", "/api/sweep", R"({"params": [{"name": "duration", "lo": 1, "hi": 2, "n": 2}]})",
       "'duration' is not a tunable parameter of the scene; tunable: kp_s"},
      {"POST", "/api/sweep", R"({"params": [{"name": "kp_a", "lo": 0.1, "hi": 3, "n": 2}]})", "must lie within 0.001 .. 2"},
      {"POST", "/api/sweep", R"({"params": [{"name": "kp_a", "lo": 0.1, "hi": 0.2, "n": 0}]})", "n must be a whole number from 1 to 50"},
      {"POST", "/api/sweep", R"({"params": [{"name": "kp_a", "lo": 0.2, "hi": 0.2, "n": 3}]})", "lo = hi is one value, so n must be 1"},
      {"POST", "/api/sweep", R"({"params": [{"name": "kp_a", "lo": 0.1, "hi": 0.2, "n": 1}]})", "one point (n = 1) cannot span"},
      {"POST", "/api/sweep", R"({"params": [{"name": "kp_a", "lo": 0.1, "hi": 0.2, "n": 2}], "threads": 0})", "threads must be"},
      {"POST", "/api/sweep",
       R"({"params": [{"name": "kp_a", "lo": 0.1, "hi": 0.2, "n": 2}, {"name": "kp_a", "lo": 0.1, "hi": 0.2, "n": 2}]})",
       "must differ"},
  };
  for (const Case& c : cases) {
    auto r = c.method == "GET" ? client_->Get(c.path.c_str()) : client_->Post(c.path.c_str(), c.body, "application/json");
    ASSERT_TRUE(r) << c.path;
    EXPECT_EQ(r->status, 400) << c.path << " " << c.body << ": " << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << c.path;
    const json j = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object() && j.contains("error")) << r->body;
    EXPECT_NE(j["error"].get<std::string>().find(c.says), std::string::npos) << c.path << " " << c.body << ": " << r->body;
  }
  // Nothing changed, and the same episode runs on.
  const json s = status();
  EXPECT_EQ(s["episode"].get<int>(), episode);
  EXPECT_EQ(s["state"], "running");
  EXPECT_TRUE(s["last_change"].is_null()) << s["last_change"];
  for (const json& p : get("/api/params"))
    if (p["name"] == "kp_a") {
      EXPECT_DOUBLE_EQ(p["value"].get<double>(), 0.1);
    }
  // An unknown endpoint is a JSON 404.
  const json nf = get("/api/nothing", 404);
  EXPECT_NE(nf["error"].get<std::string>().find("no such endpoint: GET /api/nothing"), std::string::npos);
}

TEST_F(Serve, ALiveChangeReachesTheRunningControllerAndOthersRestartOrReload) {
  start();
  ASSERT_TRUE(eventually([&] { return running(); }));
  const int episode = status()["episode"].get<int>();
  const json answer = post("/api/params", R"({"kp_a": 0.35, "d0_a": 0.4})");
  EXPECT_EQ(answer["applied"], "live");
  // Read back from the controller of the running episode: the same episode, the new gains.
  ASSERT_TRUE(eventually([&] {
    const json s = status();
    const json& avoid = s["controller"]["tasks"]["avoid"];
    return !avoid.is_null() && avoid["kp"].get<double>() == 0.35 && avoid["d0"].get<double>() == 0.4;
  }));
  json s = status();
  EXPECT_EQ(s["episode"].get<int>(), episode);
  EXPECT_EQ(s["controller"]["episode"].get<int>(), episode);
  EXPECT_EQ(s["last_change"]["applied"], "live");
  EXPECT_FALSE(s["last_change"]["pending"].get<bool>());
  EXPECT_GE(s["last_change"]["latency_ms"].get<double>(), 0.0);
  // The other tasks kept theirs.
  EXPECT_DOUBLE_EQ(s["controller"]["tasks"]["step"]["kp"].get<double>(), 1.5);

  // record_every is not tunable (the scene's layout): the scene loads again.
  EXPECT_EQ(post("/api/params", R"({"record_every": 20})")["applied"], "reload");
  ASSERT_TRUE(eventually([&] {
    const json st = status();
    return st["episode"].get<int>() > episode && st["state"] == "running" && !st["last_change"]["pending"].get<bool>();
  }));
  s = status();
  EXPECT_EQ(s["last_change"]["applied"], "reload");
  // The values changed before survive the reload, and the new episode's controller has them.
  ASSERT_TRUE(eventually([&] {
    const json st = status();
    return st["controller"]["episode"] == st["episode"] && st["controller"]["tasks"]["avoid"]["kp"].get<double>() == 0.35;
  }));
  for (const json& p : get("/api/params")) {
    const std::string name = p["name"];
    if (name == "record_every") {
      EXPECT_EQ(p["value"].get<long long>(), 20);
    } else if (name == "kp_a") {
      EXPECT_EQ(p["applies"], "live");
    } else if (name == "duration") {
      EXPECT_EQ(p["applies"], "reload");
    }
  }
  // The export is a params file: twinguard run --set params_file= reads it.
  const json exported = get("/api/params/export");
  EXPECT_DOUBLE_EQ(exported["parameters"]["kp_a"].get<double>(), 0.35);
  EXPECT_DOUBLE_EQ(exported["parameters"]["d0_a"].get<double>(), 0.4);
  EXPECT_EQ(exported["sets"], json::array({"duration=60", "record_every=20"}));
  const fs::path file = runs_ / "params.json";
  std::ofstream(file) << exported.dump();
  const auto run = tg::test::run_twinguard("run " + tg::test::root_path("scenes/step_pole.lua") + " --set duration=1 --set params_file=" +
                                           file.string() + " --out " + (runs_ / "run").string() + " -q");
  ASSERT_EQ(run.code, 0) << run.out;
  std::ifstream params_json(runs_ / "run" / "params.json");
  const json written = json::parse(params_json);
  EXPECT_NE(written.dump().find("0.35"), std::string::npos) << written.dump();
}

TEST_F(Serve, ControlsPauseStepResumeResetAndSpeed) {
  start();
  ASSERT_TRUE(eventually([&] { return running(); }));
  post("/api/control", R"({"action": "pause"})");
  ASSERT_TRUE(eventually([&] { return status()["state"] == "paused"; }));
  const double t0 = status()["t"].get<double>();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(status()["t"].get<double>(), t0) << "paused, time stands still";
  post("/api/control", R"({"action": "step", "seconds": 0.25})");
  ASSERT_TRUE(eventually([&] {
    const json s = status();
    return s["state"] == "paused" && s["t"].get<double>() > t0 + 0.2;
  }));
  EXPECT_NEAR(status()["t"].get<double>(), t0 + 0.25, 0.0015);
  // A live change while paused reaches the controller too.
  post("/api/params", R"({"kp_a": 0.5})");
  ASSERT_TRUE(eventually([&] { return !status()["last_change"]["pending"].get<bool>(); }));
  post("/api/control", R"({"action": "speed", "speed": 0})");
  post("/api/control", R"({"action": "resume"})");
  ASSERT_TRUE(eventually([&] { return status()["t"].get<double>() > t0 + 2.0; }, 30.0)) << "as fast as it goes";
  const int episode = status()["episode"].get<int>();
  post("/api/control", R"({"action": "speed", "speed": 1})");
  post("/api/control", R"({"action": "reset"})");
  ASSERT_TRUE(eventually([&] { return status()["episode"].get<int>() == episode + 1; }));
  EXPECT_EQ(status()["speed"].get<double>(), 1.0);
  // The series: the newest samples, at most `limit`, each with its episode.
  json series;
  ASSERT_TRUE(eventually([&] {
    series = get("/api/series?since=0&limit=5");
    return !series["rows"].empty() && series["rows"].back()[1].get<int>() == episode + 1;
  }));
  ASSERT_GE(series["names"].size(), 2u) << series;
  EXPECT_EQ(series["names"].at(0), "true_distance_m");
  EXPECT_EQ(series["names"].at(1), "controller_distance_m");
  EXPECT_LE(series["rows"].size(), 5u);
  EXPECT_EQ(series["rows"].back().size(), 3 + series["names"].size());
}

TEST_F(Serve, RunFoldersAreServedByNameOnly) {
  start();
  const fs::path run = runs_ / "good-run";
  fs::create_directories(run / "plots");
  std::ofstream(run / "report.md") << "# A report\n\n![plot](plots/a.png)\n";
  std::ofstream(run / "metrics.json") << R"({"run": {"f": 0.5}})";
  std::ofstream(run / "plots" / "a.png") << "not really a png";
  std::ofstream(run / "secret.bin") << "binary";
  std::ofstream(runs_ / "outside.md") << "outside";
  fs::create_symlink("/etc/passwd", run / "passwd.txt");
  fs::create_directory_symlink("/etc", run / "etc");
  fs::create_directory_symlink(run, runs_ / "link-run");
  fs::create_directories(runs_ / "bad name");

  const json runs = get("/api/runs");
  std::vector<std::string> names;
  for (const json& r : runs["runs"]) names.push_back(r["name"]);
  EXPECT_NE(std::find(names.begin(), names.end(), "good-run"), names.end());
  EXPECT_EQ(std::find(names.begin(), names.end(), "link-run"), names.end()) << "links are not run folders";
  EXPECT_EQ(std::find(names.begin(), names.end(), "bad name"), names.end());

  const json one = get("/api/runs/good-run");
  EXPECT_EQ(one["files"], json::array({"metrics.json", "plots/a.png", "report.md"})) << one["files"];
  EXPECT_EQ(one["report_md"], "# A report\n\n![plot](plots/a.png)\n");
  EXPECT_DOUBLE_EQ(one["metrics"]["run"]["f"].get<double>(), 0.5);
  auto png = client_->Get("/api/runs/good-run/files/plots/a.png");
  ASSERT_TRUE(png);
  EXPECT_EQ(png->status, 200);
  EXPECT_EQ(png->body, "not really a png");
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");

  // Everything else: a 400 or a 404 with a JSON error, never the file.
  for (const std::string path : {"/api/runs/good-run/files/secret.bin", "/api/runs/good-run/files/passwd.txt",
                                 "/api/runs/good-run/files/etc/passwd", "/api/runs/link-run", "/api/runs/link-run/files/report.md",
                                 "/api/runs/good-run/files/../outside.md", "/api/runs/good-run/files/plots/../../outside.md",
                                 "/api/runs/good-run/files/%2e%2e/outside.md", "/api/runs/..", "/api/runs/../etc",
                                 "/api/runs/%2e%2e/files/outside.md", "/api/runs/good-run/files//etc/passwd",
                                 "/api/runs/good-run/files/nothing.png", "/api/runs/nothing", "/api/runs/bad%20name"}) {
    auto r = client_->Get(path.c_str());
    ASSERT_TRUE(r) << path;
    EXPECT_TRUE(r->status == 400 || r->status == 404) << path << ": " << r->status << " " << r->body;
    EXPECT_EQ(r->body.find("root:"), std::string::npos) << path;
    EXPECT_EQ(r->body.find("outside"), r->body.find("outside.md")) << path;
    const json j = json::parse(r->body, nullptr, false);
    EXPECT_TRUE(j.is_object() && j.contains("error")) << path << ": " << r->body;
  }
}

// A raw stream client: connects, reads the first event, and goes away.
std::string read_some_then_close(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return "";
  }
  const std::string req = "GET /api/stream HTTP/1.1\r\nHost: x\r\n\r\n";
  if (::send(fd, req.data(), req.size(), 0) < 0) {
    ::close(fd);
    return "";
  }
  std::string got;
  char buf[4096];
  while (got.find("data: ") == std::string::npos) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    got.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return got;
}

TEST_F(Serve, AStreamClientThatGoesAwayCostsNothing) {
  start();
  ASSERT_TRUE(eventually([&] { return running(); }));
  // Each stream ends at one of its next writes (an event every 0.05 to 0.25 s): none is left open,
  // so clients that come and go never use up the limit (2).
  for (int k = 0; k < 6; ++k) {
    const std::string got = read_some_then_close(port_);
    EXPECT_NE(got.find("text/event-stream"), std::string::npos) << got.substr(0, 300);
    EXPECT_NE(got.find("event: update"), std::string::npos) << got.substr(0, 300);
    ASSERT_TRUE(eventually([&] { return dashboard_->open_streams() == 0; }, 30.0)) << dashboard_->open_streams();
  }
  // Paused, the stream still writes (the status, every 0.25 s), so a client gone is noticed too.
  post("/api/control", R"({"action": "pause"})");
  EXPECT_NE(read_some_then_close(port_).find("event: update"), std::string::npos);
  ASSERT_TRUE(eventually([&] { return dashboard_->open_streams() == 0; }, 30.0));
  post("/api/control", R"({"action": "resume"})");
  // The request is taken at once; the episode thread, which may be waiting out its 50 ms pause
  // tick (longer on a busy machine), reports running when it goes on.
  EXPECT_EQ(status()["paused"], false);
  EXPECT_TRUE(eventually([&] { return status()["state"] == "running"; }, 30.0)) << status()["state"];
  // Over the limit: a 503 that says to poll instead.
  httplib::Client a("127.0.0.1", port_), b("127.0.0.1", port_), c("127.0.0.1", port_);
  std::atomic<bool> quit{false};
  auto hold = [&quit](httplib::Client& cl) {
    cl.Get("/api/stream", [&quit](const char*, std::size_t) { return !quit.load(); });
  };
  std::thread ta(hold, std::ref(a)), tb(hold, std::ref(b));
  ASSERT_TRUE(eventually([&] { return dashboard_->open_streams() == 2; }, 30.0));
  auto r = c.Get("/api/stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  EXPECT_NE(r->body.find("poll /api/series"), std::string::npos) << r->body;
  quit = true;
  ta.join();
  tb.join();
  ASSERT_TRUE(eventually([&] { return dashboard_->open_streams() == 0; }, 30.0));
}

TEST_F(Serve, ASweepFillsInAndAStoppedOneKeepsItsResults) {
  start({"duration=1"}, false, 0.0);
  const json started = post("/api/sweep",
                            R"({"params": [{"name": "kp_a", "lo": 0.05, "hi": 0.5, "n": 2},
                                           {"name": "d0_a", "lo": 0.3, "hi": 0.6, "n": 2}], "threads": 2})");
  ASSERT_TRUE(started.contains("name")) << started;
  EXPECT_EQ(started["points"].get<int>(), 4);
  // A second one while it runs: 409.
  auto busy = client_->Post("/api/sweep", R"({"params": [{"name": "kp_a", "lo": 0.05, "hi": 0.5, "n": 2}]})", "application/json");
  ASSERT_TRUE(busy);
  EXPECT_TRUE(busy->status == 409 || busy->status == 200) << busy->body;  // 200 only if the first had finished already
  ASSERT_TRUE(eventually([&] { return get("/api/sweep")["state"] != "running"; }, 120.0));
  json sw = get("/api/sweep");
  if (busy->status == 200) {
    SUCCEED() << "the first sweep finished before the second request";
  } else {
    EXPECT_EQ(sw["state"], "finished") << sw;
    ASSERT_EQ(sw["results"].size(), 4u) << sw;
    for (const json& r : sw["results"]) {
      EXPECT_EQ(r["failure"], "");
      EXPECT_GT(r["f"].get<double>(), -1.0);
    }
    const fs::path folder = runs_ / started["name"].get<std::string>();
    EXPECT_TRUE(fs::exists(folder / "sweep.csv"));
    EXPECT_TRUE(fs::exists(folder / "summary.json"));
    // The run folder is in the Runs tab.
    EXPECT_FALSE(get("/api/runs/" + started["name"].get<std::string>())["files"].empty());
  }
  // A longer sweep, stopped: the points done are kept in its folder.
  const json longer = post("/api/sweep", R"({"params": [{"name": "kp_a", "lo": 0.05, "hi": 0.5, "n": 50},
                                                       {"name": "d0_a", "lo": 0.3, "hi": 0.6, "n": 50}], "threads": 1})");
  ASSERT_TRUE(eventually([&] { return get("/api/sweep")["done"].get<int>() >= 2; }, 120.0));
  post("/api/sweep/stop", "{}");
  ASSERT_TRUE(eventually([&] { return get("/api/sweep")["state"] == "stopped"; }, 120.0)) << get("/api/sweep");
  sw = get("/api/sweep");
  const std::size_t done = sw["results"].size();
  EXPECT_GE(done, 2u);
  EXPECT_LT(done, 2500u);
  std::ifstream csv(runs_ / longer["name"].get<std::string>() / "sweep.csv");
  std::size_t lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, done + 1) << "sweep.csv holds the points done";
  // Stopping again: nothing runs.
  auto again = client_->Post("/api/sweep/stop", "{}", "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409);
}

TEST_F(Serve, TheCellIsDrawnAsPng) {
  start({"duration=60"}, true);
  ASSERT_TRUE(eventually([&] { return status()["frame_seq"].get<long long>() >= 2 || status()["render"] != "on"; }));
  const json s = status();
  if (s["render"] != "on") GTEST_SKIP() << "no renderer here: " << s["render"];
  auto r = client_->Get("/api/frame.png");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  ASSERT_GT(r->body.size(), 8u);
  EXPECT_EQ(r->body.substr(1, 3), "PNG");
  // The page itself is served from the binary.
  auto page = client_->Get("/");
  ASSERT_TRUE(page);
  EXPECT_NE(page->body.find("<title>twinguard dashboard</title>"), std::string::npos);
  auto js = client_->Get("/app.js");
  ASSERT_TRUE(js);
  EXPECT_NE(js->body.find("EventSource"), std::string::npos);
}

TEST(ServeStart, ASceneWithoutAnEpisodeOrABadSetIsAnErrorAtStart) {
  tg::test::TempDir dir;
  tg::app::DashboardOptions o;
  o.live.run.scene_path = dir.file("plain.lua", "local k = tg.param('k', { default = 1.0, min = 0, max = 2 })\n");
  o.live.run.root = TWINGUARD_ROOT_DIR;
  o.live.render = false;
  o.port = 0;
  {
    tg::app::Dashboard d(o);
    try {
      d.start();
      FAIL() << "expected an error";
    } catch (const tg::Error& e) {
      EXPECT_NE(std::string(e.what()).find("registers no episode (tg.episode)"), std::string::npos) << e.what();
    }
  }
  o.live.run.scene_path = tg::test::root_path("scenes/step_pole.lua");
  o.live.run.sets = {"kp_a=9"};
  tg::app::Dashboard d(o);
  try {
    d.start();
    FAIL() << "expected an error";
  } catch (const tg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("kp_a"), std::string::npos) << e.what();
  }
}

TEST(ServeCommand, CtrlCStopsTheServerCleanlyAndTheHostRuleHolds) {
  // On a free port (0), in the background; SIGINT ends it with exit 0.
  const std::string log = (fs::temp_directory_path() / ("tg_serve_cmd_" + std::to_string(::getpid()) + ".log")).string();
  const auto r = tg::test::run_shell(
      "(" + std::string(TWINGUARD_BINARY) + " serve " + tg::test::root_path("scenes/step_pole.lua") +
      " --port 0 --set duration=60 > " + log + " 2>&1 & pid=$!; "
      "for i in $(seq 1 600); do grep -q 'http://127.0.0.1:' " + log + " && break; sleep 0.1; done; "
      "kill -INT $pid; wait $pid; echo exit=$?) 2>&1; cat " + log);
  EXPECT_NE(r.out.find("exit=0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(Ctrl-C stops it)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("twinguard: dashboard stopped"), std::string::npos) << r.out;
  fs::remove(log);
  // Bad command lines: exit 2 with the reason.
  auto bad = tg::test::run_twinguard("serve " + tg::test::root_path("scenes/step_pole.lua") + " --port 70000");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("--port"), std::string::npos) << bad.out;
  bad = tg::test::run_twinguard("serve /nonexistent.lua");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("scene file not found"), std::string::npos) << bad.out;
  bad = tg::test::run_twinguard("serve " + tg::test::root_path("scenes/step_pole.lua") + " --port 0 --host 192.0.2.1");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("warning: --host 192.0.2.1 lets other machines reach the dashboard"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("cannot listen on 192.0.2.1"), std::string::npos) << bad.out;
  EXPECT_TRUE(tg::app::is_loopback("127.0.0.1"));
  EXPECT_TRUE(tg::app::is_loopback("::1"));
  EXPECT_FALSE(tg::app::is_loopback("0.0.0.0"));
  EXPECT_FALSE(tg::app::valid_run_name(".."));
  EXPECT_FALSE(tg::app::valid_run_name("a/b"));
  EXPECT_TRUE(tg::app::valid_run_name("coexistence-20261217-101010"));
}

}  // namespace
