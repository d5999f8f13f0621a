#include "dashboard.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <malloc.h>
#include <filesystem>
#include <optional>
#include <sstream>

#include "core/clock.h"
#include "core/json.h"
#include "web_assets.h"
// Last: <resolv.h>, which httplib includes, defines _res, a name Eigen's headers use.
#include <httplib.h>

namespace tg::app {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::size_t kMaxFileBytes = 64u << 20;  // a run folder's file served whole, at most
constexpr int kMaxListed = 400;                   // files listed per run folder

void send_json(httplib::Response& res, const json& body, int status = 200) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(body.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, {{"error", message}}, status);
}

json parse_body(const httplib::Request& req) {
  if (req.body.empty()) return json::object();
  try {
    return json::parse(req.body);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number such as 1e999
    throw BadRequest(std::string("the request body must be JSON of finite numbers: ") + e.what());
  }
}

// All of `text` as a finite number, or nullopt.
std::optional<double> parse_number(const std::string& text) {
  if (text.empty() || text.size() > 64 || std::isspace(static_cast<unsigned char>(text[0]))) return std::nullopt;
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(x)) return std::nullopt;
  return x;
}

// An integer query parameter in [lo, hi], or `fallback` when absent.
long long query_integer(const httplib::Request& req, const char* name, long long lo, long long hi, long long fallback) {
  if (!req.has_param(name)) return fallback;
  const std::string v = req.get_param_value(name);
  const std::optional<double> x = parse_number(v);
  if (!x || *x != std::floor(*x) || *x < static_cast<double>(lo) || *x > static_cast<double>(hi))
    throw BadRequest(std::string(name) + " must be a whole number from " + std::to_string(lo) + " to " + std::to_string(hi) +
                     ", got '" + v + "'");
  return static_cast<long long>(*x);
}

// The query parameters a route knows; any other is a 400 (a typo is not silently ignored). Only
// the URL's query counts: a POST body is JSON, whatever its Content-Type says.
void only_params(const httplib::Request& req, std::initializer_list<const char*> known) {
  const std::size_t q = req.target.find('?');
  if (q == std::string::npos) return;
  std::stringstream items(req.target.substr(q + 1));
  for (std::string item; std::getline(items, item, '&');) {
    if (item.empty()) continue;
    const std::string k = item.substr(0, item.find('='));
    if (std::none_of(known.begin(), known.end(), [&](const char* n) { return k == n; })) {
      std::string names;
      for (const char* n : known) names += (names.empty() ? "" : ", ") + std::string(n);
      throw BadRequest("unknown query parameter '" + k.substr(0, 60) + "'" +
                       (names.empty() ? " (this endpoint takes none)" : "; known: " + names));
    }
  }
}

std::string content_type(const fs::path& p) {
  const std::string e = p.extension().string();
  if (e == ".png") return "image/png";
  if (e == ".jpg" || e == ".jpeg") return "image/jpeg";
  if (e == ".svg") return "image/svg+xml";
  if (e == ".json") return "application/json";
  if (e == ".csv") return "text/csv; charset=utf-8";
  if (e == ".md") return "text/markdown; charset=utf-8";
  if (e == ".txt" || e == ".log") return "text/plain; charset=utf-8";
  return "";
}

// The files of a run folder the dashboard shows: regular files (no links) of known kinds, at most
// two folders deep, as paths relative to the folder with '/'.
std::vector<std::string> run_files(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
  for (; !ec && it != end && static_cast<int>(out.size()) < kMaxListed; it.increment(ec)) {
    const fs::file_status st = it->symlink_status(ec);
    if (ec) break;
    if (fs::is_symlink(st)) {
      if (it->is_directory(ec)) it.disable_recursion_pending();
      continue;
    }
    if (fs::is_directory(st)) {
      if (it.depth() >= 2) it.disable_recursion_pending();
      continue;
    }
    if (!fs::is_regular_file(st) || content_type(it->path()).empty()) continue;
    std::string rel = fs::relative(it->path(), dir, ec).generic_string();
    if (!ec && valid_run_name(rel.substr(rel.rfind('/') + 1))) out.push_back(rel);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string stamp_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char s[32];
  std::strftime(s, sizeof s, "%Y%m%d-%H%M%S", &tm);
  return s;
}

}  // namespace

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

bool valid_run_name(const std::string& name) {
  if (name.empty() || name == "." || name == ".." || name.size() > 200) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

// A sweep started from the page: scripts/sweep.lua on worker threads, into its own run folder.
struct Dashboard::Sweep {
  std::thread thread;
  std::atomic<bool> stop{false};
  std::atomic<bool> done{false};
  std::string folder, name, error;
  json request;
  double started = 0.0, finished = 0.0;
  std::mutex m;
  ~Sweep() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
};

Dashboard::Dashboard(DashboardOptions options) : options_(std::move(options)) {}

Dashboard::~Dashboard() {
  stop();
  std::lock_guard<std::mutex> lock(sweep_m_);
  sweep_.reset();
}

int Dashboard::start() {
  live_ = std::make_unique<LiveRun>(options_.live);
  live_->start();
  server_ = std::make_unique<httplib::Server>();
  // Each open connection holds a thread while it lives: the streams, and every client's idle
  // keep-alive connections (a browser keeps up to six) until the keep-alive timeout.
  const int pool = options_.max_streams + 24;
  server_->new_task_queue = [pool] { return new httplib::ThreadPool(static_cast<std::size_t>(pool)); };
  server_->set_payload_max_length(64 * 1024);
  server_->set_keep_alive_timeout(2);
  server_->set_read_timeout(10, 0);
  server_->set_write_timeout(10, 0);
  routes();
  if (options_.port == 0) {
    port_ = server_->bind_to_any_port(options_.host);
    if (port_ <= 0) throw BindError("cannot listen on " + options_.host + " (no free port, or not an address of this machine)");
  } else {
    if (!server_->bind_to_port(options_.host, options_.port))
      throw BindError("cannot listen on " + options_.host + ":" + std::to_string(options_.port) +
                  " (the port is taken, or the address is not one of this machine's; --port 0 takes a free one)");
    port_ = options_.port;
  }
  return port_;
}

void Dashboard::serve() {
  if (server_) server_->listen_after_bind();
}

void Dashboard::stop() {
  stopping_ = true;
  {
    std::lock_guard<std::mutex> lock(sweep_m_);
    if (sweep_) sweep_->stop = true;
  }
  if (server_) server_->stop();
  if (live_) live_->stop();
}

void Dashboard::routes() {
  httplib::Server& s = *server_;
  // Every handler: BadRequest -> 400, other errors -> 500, with the message as JSON.
  auto guard = [](auto handler) {
    return [handler](const httplib::Request& req, httplib::Response& res) {
      try {
        handler(req, res);
      } catch (const BadRequest& e) {
        send_error(res, 400, e.what());
      } catch (const std::exception& e) {
        send_error(res, 500, e.what());
      }
    };
  };

  for (std::size_t i = 0; i < web::kAssetCount; ++i) {
    const web::Asset& a = web::kAssets[i];
    s.Get(a.path, [a](const httplib::Request&, httplib::Response& res) {
      res.set_content(reinterpret_cast<const char*>(a.data), a.size, a.type);
    });
  }

  s.Get("/api/status", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {});
          send_json(res, live_->status());
        }));
  s.Get("/api/params", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {});
          send_json(res, live_->params());
        }));
  s.Post("/api/params", guard([this](const httplib::Request& req, httplib::Response& res) {
           only_params(req, {});
           send_json(res, live_->set_params(parse_body(req)));
         }));
  s.Get("/api/params/export", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {});
          res.set_header("Content-Disposition", "attachment; filename=\"params.json\"");
          send_json(res, live_->params_export());
        }));
  s.Post("/api/control", guard([this](const httplib::Request& req, httplib::Response& res) {
           only_params(req, {});
           const json body = parse_body(req);
           if (!body.is_object() || !body.contains("action") || !body["action"].is_string())
             throw BadRequest("expected {\"action\": \"pause\" | \"resume\" | \"step\" | \"reset\" | \"speed\" | \"loop\", ...}");
           live_->control(body["action"].get<std::string>(), body);
           send_json(res, live_->status());
         }));
  s.Get("/api/series", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {"since", "limit"});
          const long long since = query_integer(req, "since", 0, 1LL << 60, 0);
          const long long limit = query_integer(req, "limit", 1, 6000, 4000);
          send_json(res, live_->samples(since, static_cast<int>(limit)));
        }));
  s.Get("/api/stream", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {"since"});
          const long long since = query_integer(req, "since", 0, 1LL << 60, 0);
          if (streams_.load() >= options_.max_streams) {
            send_error(res, 503, "too many live streams (" + std::to_string(options_.max_streams) +
                                     "); poll /api/series and /api/status instead");
            return;
          }
          ++streams_;
          // The stream's own state, shared by the provider's calls; released when the client goes.
          struct StreamState {
            long long last;
            double last_sent = 0.0;
            long long status_seq = -1;
          };
          auto st = std::make_shared<StreamState>(StreamState{since});
          res.set_header("Cache-Control", "no-store");
          res.set_chunked_content_provider(
              "text/event-stream",
              [this, st](std::size_t, httplib::DataSink& sink) {
                if (stopping_ || live_->stopped()) return false;
                live_->wait_for_update(st->last, 0.25);
                if (stopping_) return false;
                // At most twenty events a second: enough for the cell images (15 a second).
                const double wait = st->last_sent + 0.05 - now_seconds();
                if (wait > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
                json status = live_->status();
                json samples = live_->samples(st->last, 2000);
                st->last = samples["newest"].get<long long>();
                st->last_sent = now_seconds();
                const std::string event =
                    "event: update\ndata: " + json{{"status", std::move(status)}, {"samples", std::move(samples)}}.dump() + "\n\n";
                // A client gone: the write fails and the stream ends (nothing else is held).
                return sink.write(event.data(), event.size());
              },
              [this](bool) { --streams_; });
        }));
  s.Get("/api/frame.png", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {"n"});
          std::vector<std::uint8_t> png;
          long long seq = 0;
          if (!live_->frame_png(png, &seq)) {
            const json st = live_->status();
            send_error(res, 404, "no cell image yet (renderer: " + st["render"].get<std::string>() + ")");
            return;
          }
          res.set_header("Cache-Control", "no-store");
          res.set_header("X-Frame-Seq", std::to_string(seq));
          res.set_content(reinterpret_cast<const char*>(png.data()), png.size(), "image/png");
        }));
  s.Get("/api/camera.png", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {"camera", "n"});
          const int camera = static_cast<int>(query_integer(req, "camera", 0, 64, 0));
          std::vector<std::uint8_t> png;
          if (!live_->camera_png(camera, png)) {
            send_error(res, 404, "no depth image of camera " + std::to_string(camera) + " yet (one comes within a second)");
            return;
          }
          res.set_header("Cache-Control", "no-store");
          res.set_content(reinterpret_cast<const char*>(png.data()), png.size(), "image/png");
        }));

  // --- sweeps
  s.Post("/api/sweep", guard([this](const httplib::Request& req, httplib::Response& res) {
           only_params(req, {});
           const json body = parse_body(req);
           if (!body.is_object() || !body.contains("params") || !body["params"].is_array())
             throw BadRequest("expected {\"params\": [{\"name\", \"lo\", \"hi\", \"n\", \"log\"}, ...], \"threads\": N}");
           const json& dims = body["params"];
           if (dims.empty() || dims.size() > 2) throw BadRequest("a sweep from the dashboard has one or two parameters");
           const json declared = live_->params();
           long long points = 1;
           std::vector<script::LuaTable> grids;
           for (const json& d : dims) {
             if (!d.is_object() || !d.contains("name") || !d["name"].is_string())
               throw BadRequest("each swept parameter needs a name");
             const std::string name = d["name"].get<std::string>();
             const json* decl = nullptr;
             for (const json& p : declared)
               if (p["name"] == name) decl = &p;
             if (!decl || !(*decl)["tune"].get<bool>()) {
               std::string known;
               for (const json& p : declared)
                 if (p["tune"].get<bool>()) known += (known.empty() ? "" : ", ") + p["name"].get<std::string>();
               throw BadRequest("'" + name + "' is not a tunable parameter of the scene; tunable: " + known);
             }
             for (const char* k : {"lo", "hi", "n"})
               if (!d.contains(k) || !d[k].is_number()) throw BadRequest(name + ": " + k + " must be a number");
             const double lo = d["lo"].get<double>(), hi = d["hi"].get<double>(), n = d["n"].get<double>();
             const double mn = (*decl)["min"].get<double>(), mx = (*decl)["max"].get<double>();
             if (!(std::isfinite(lo) && std::isfinite(hi)) || lo < mn || hi > mx || lo > hi)
               throw BadRequest(name + ": the range " + d["lo"].dump() + " .. " + d["hi"].dump() + " must lie within " +
                                (*decl)["min"].dump() + " .. " + (*decl)["max"].dump() + " with lo <= hi");
             if (n != std::floor(n) || n < 1 || n > 50) throw BadRequest(name + ": n must be a whole number from 1 to 50");
             // As twinguard sweep's --grid: one point is one value, and one value is one point.
             if (n == 1 && lo != hi) throw BadRequest(name + ": one point (n = 1) cannot span " + d["lo"].dump() + " .. " +
                                                      d["hi"].dump() + "; give lo = hi for one value, or n >= 2");
             if (n > 1 && lo == hi)
               throw BadRequest(name + ": lo = hi is one value, so n must be 1 (n points of it would run the same episode)");
             const bool log = d.contains("log") && d["log"].is_boolean() && d["log"].get<bool>();
             if (log && lo <= 0) throw BadRequest(name + ": a log-spaced range must be positive");
             points *= static_cast<long long>(n);
             grids.push_back(script::LuaTable{}.set("name", name).set("lo", lo).set("hi", hi).set("n", static_cast<long long>(n)).set("log", log));
           }
           if (dims.size() == 2 && dims[0]["name"] == dims[1]["name"]) throw BadRequest("the two swept parameters must differ");
           if (points > 2500) throw BadRequest("at most 2500 points from the dashboard (twinguard sweep takes more)");
           long long threads = options_.threads;
           if (body.contains("threads")) {
             if (!body["threads"].is_number_integer() || body["threads"].get<long long>() < 1 || body["threads"].get<long long>() > 64)
               throw BadRequest("threads must be a whole number from 1 to 64");
             threads = body["threads"].get<long long>();
           }
           std::lock_guard<std::mutex> lock(sweep_m_);
           if (sweep_ && !sweep_->done) {
             send_error(res, 409, "a sweep is running (" + sweep_->name + "); stop it first");
             return;
           }
           sweep_.reset();
           auto sw = std::make_unique<Sweep>();
           std::string name = "dashboard-sweep-" + stamp_now();
           for (int k = 2; fs::exists(fs::path(options_.runs_dir) / name); ++k) name = "dashboard-sweep-" + stamp_now() + "-" + std::to_string(k);
           sw->name = name;
           sw->folder = (fs::path(options_.runs_dir) / name).string();
           sw->request = {{"params", dims}, {"threads", threads}, {"points", points}};
           sw->started = now_seconds();
           script::RunOptions o = live_->sweep_options();
           // The live run's values of the swept parameters are not the sweep's: each point sets them
           // (and the sweep refuses a --set of one).
           std::erase_if(o.sets, [&](const std::string& set) {
             const std::string n = set.substr(0, set.find('='));
             return std::any_of(dims.begin(), dims.end(), [&](const json& d) { return d["name"] == n; });
           });
           o.tuning = true;
           o.out_dir = sw->folder;
           o.stop = &sw->stop;
           Sweep* raw = sw.get();
           std::string sets;
           for (const std::string& set : o.sets) sets += (sets.empty() ? "" : "\n") + set;
           script::LuaTable opts;
           opts.set("threads", threads)
               .set("seed", static_cast<long long>(o.seed))
               .set("resume", false)
               .set("scene", o.scene_path)
               .set("sets", sets)
               .set("chunk", threads)
               .set("grids", grids);
           sw->thread = std::thread([raw, o, opts] {
             std::string failure;
             std::unique_ptr<script::Runtime> rt;
             try {
               fs::create_directories(raw->folder);
               rt = std::make_unique<script::Runtime>(o);
               rt->run();
               rt->call_module("sweep", "main", opts);
             } catch (const std::exception& e) {
               failure = e.what();
             }
             try {
               if (rt) rt->write_outputs(raw->folder, failure);
             } catch (const std::exception& e) {
               if (failure.empty()) failure = e.what();
             }
             // The sweep's runtimes and their worker threads' memory go back to the system (the
             // heap keeps freed memory for the step loop's buffers otherwise: core/heap.h).
             rt.reset();
             ::malloc_trim(0);
             std::lock_guard<std::mutex> lock(raw->m);
             raw->error = failure;
             raw->finished = now_seconds();
             raw->done = true;
           });
           sweep_ = std::move(sw);
           send_json(res, {{"name", name}, {"folder", sweep_->folder}, {"points", points}, {"threads", threads}});
         }));
  s.Get("/api/sweep", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {});
          std::lock_guard<std::mutex> lock(sweep_m_);
          if (!sweep_) {
            send_json(res, {{"state", "none"}});
            return;
          }
          Sweep& sw = *sweep_;
          json out = sw.request;
          out["name"] = sw.name;
          {
            std::lock_guard<std::mutex> l2(sw.m);
            out["state"] = !sw.done ? (sw.stop ? "stopping" : "running") : (!sw.error.empty() ? "failed" : (sw.stop ? "stopped" : "finished"));
            out["error"] = sw.error;
            out["wall_s"] = (sw.done ? sw.finished : now_seconds()) - sw.started;
          }
          // The results so far: the sweep's own state file, written whole after every batch.
          json points = json::array();
          const fs::path state = fs::path(sw.folder) / "sweep_state.json";
          std::error_code ec;
          if (fs::exists(state, ec)) {
            try {
              const json doc = json::parse(read_text_file(state.string(), "the sweep's state", kMaxFileBytes));
              const json& results = doc.at("results");
              const json& params = doc.at("points");
              for (std::size_t i = 0; i < results.size() && i < params.size(); ++i) {
                const json& r = results[i];
                json p = {{"params", params[i]}};
                p["f"] = r.contains("f") ? r["f"] : json();
                p["failure"] = r.contains("failure") ? r["failure"] : json("");
                points.push_back(std::move(p));
              }
            } catch (const std::exception& e) {
              out["note"] = std::string("sweep_state.json unreadable for now: ") + e.what();
            }
          }
          out["results"] = points;
          out["done"] = points.size();
          send_json(res, out);
        }));
  s.Post("/api/sweep/stop", guard([this](const httplib::Request& req, httplib::Response& res) {
           only_params(req, {});
           std::lock_guard<std::mutex> lock(sweep_m_);
           if (!sweep_ || sweep_->done) {
             send_error(res, 409, "no sweep is running");
             return;
           }
           sweep_->stop = true;
           send_json(res, {{"state", "stopping"}, {"name", sweep_->name},
                           {"note", "the sweep ends after its current batch; what it computed is kept in its folder"}});
         }));

  // --- run folders
  s.Get("/api/runs", guard([this](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {});
          json runs = json::array();
          std::error_code ec;
          const fs::path root(options_.runs_dir);
          if (fs::is_directory(root, ec)) {
            for (const fs::directory_entry& e : fs::directory_iterator(root, ec)) {
              const std::string name = e.path().filename().string();
              if (!valid_run_name(name) || fs::is_symlink(e.symlink_status(ec)) || !e.is_directory(ec)) continue;
              const auto t = fs::last_write_time(e.path(), ec);
              const double age = ec ? 0.0 : std::chrono::duration<double>(fs::file_time_type::clock::now() - t).count();
              runs.push_back({{"name", name},
                              {"age_s", age},
                              {"report", fs::is_regular_file(e.path() / "report.md", ec)},
                              {"metrics", fs::is_regular_file(e.path() / "metrics.json", ec)}});
            }
          }
          std::sort(runs.begin(), runs.end(), [](const json& a, const json& b) { return a["age_s"] < b["age_s"]; });
          send_json(res, {{"runs_dir", options_.runs_dir}, {"runs", runs}});
        }));
  // A run folder by name: it must be one the listing shows.
  auto run_dir = [this](const std::string& name) {
    if (!valid_run_name(name)) throw BadRequest("'" + name + "' is not a run folder name (letters, digits, . _ -)");
    const fs::path dir = fs::path(options_.runs_dir) / name;
    std::error_code ec;
    if (fs::is_symlink(fs::symlink_status(dir, ec)) || !fs::is_directory(dir, ec)) return fs::path();
    return dir;
  };
  s.Get(R"(/api/runs/([^/]+))", guard([run_dir](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {});
          const fs::path dir = run_dir(req.matches[1]);
          if (dir.empty()) {
            send_error(res, 404, "no run folder '" + std::string(req.matches[1]) + "' in the runs directory");
            return;
          }
          json out = {{"name", std::string(req.matches[1])}, {"files", run_files(dir)}};
          std::error_code ec;
          if (fs::is_regular_file(dir / "report.md", ec)) out["report_md"] = read_text_file((dir / "report.md").string(), "a report", 4u << 20);
          for (const char* f : {"metrics.json", "summary.json", "params.json"}) {
            if (!fs::is_regular_file(dir / f, ec)) continue;
            try {
              out[fs::path(f).stem().string()] = json::parse(read_text_file((dir / f).string(), "JSON", 16u << 20));
            } catch (const std::exception& e) {
              out[fs::path(f).stem().string()] = {{"error", std::string(f) + " unreadable: " + e.what()}};
            }
          }
          send_json(res, out);
        }));
  s.Get(R"(/api/runs/([^/]+)/files/(.+))", guard([run_dir](const httplib::Request& req, httplib::Response& res) {
          only_params(req, {"n"});
          const fs::path dir = run_dir(req.matches[1]);
          const std::string rel = req.matches[2];
          if (dir.empty()) {
            send_error(res, 404, "no run folder '" + std::string(req.matches[1]) + "' in the runs directory");
            return;
          }
          // Only a path the folder's listing shows: no "..", no links, known kinds.
          std::stringstream parts(rel);
          for (std::string part; std::getline(parts, part, '/');)
            if (!valid_run_name(part)) throw BadRequest("'" + rel + "' is not a file of the run's listing (each part: letters, digits, . _ -; no ..)");
          const std::vector<std::string> files = run_files(dir);
          if (std::find(files.begin(), files.end(), rel) == files.end()) {
            send_error(res, 404, "no file '" + rel + "' in run '" + std::string(req.matches[1]) + "' (GET /api/runs/NAME lists them)");
            return;
          }
          const fs::path file = dir / rel;
          res.set_header("Cache-Control", "no-store");
          res.set_content(read_text_file(file.string(), "a run file", kMaxFileBytes), content_type(file));
        }));

  s.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 404)
      send_error(res, 404, "no such endpoint: " + req.method + " " + req.path + " (the dashboard's endpoints: docs/dashboard.md)");
    else
      send_error(res, res.status, "request failed (HTTP " + std::to_string(res.status) + ")");
  });
}

}  // namespace tg::app
