// The HTTP layer: routing, one error handler, auth, request logs, static files, Prometheus text.
#include "rcnav/server/service.h"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>

#include "rcnav/exp/experiment.h"
#include "rcnav/server/jobs.h"
#include "rcnav/server/store.h"
#include "rcnav/sim/environment.h"

namespace rcnav::server {

namespace fs = std::filesystem;

void ServiceOptions::validate() const {
  if (host.empty()) throw Error("host", "must not be empty");
  if (port < 0 || port > 65535) throw Error("port", "must be in [0, 65535]");
  if (data_dir.empty()) throw Error("data_dir", "must not be empty");
  if (workers < 1 || workers > 64) throw Error("workers", "must be in [1, 64]");
  if (job_threads < 0 || job_threads > 256) throw Error("job_threads", "must be in [0, 256]");
  if (http_threads < 1 || http_threads > 256) throw Error("http_threads", "must be in [1, 256]");
  if (queue_capacity < 0 || queue_capacity > 100000) throw Error("queue_capacity", "must be in [0, 100000]");
  if (retry_after_s < 1) throw Error("retry_after_s", "must be >= 1");
  if (!(shutdown_grace_s >= 0)) throw Error("shutdown_grace_s", "must be >= 0");
  if (limits.max_body_bytes < 1024) throw Error("limits.max_body_bytes", "must be >= 1024");
  if (limits.max_reservoir_size < 1) throw Error("limits.max_reservoir_size", "must be >= 1");
  if (limits.max_steps < 1) throw Error("limits.max_steps", "must be >= 1");
  if (limits.max_total_steps < 1) throw Error("limits.max_total_steps", "must be >= 1");
  if (limits.max_runs < 1) throw Error("limits.max_runs", "must be >= 1");
  if (limits.max_robots < 1) throw Error("limits.max_robots", "must be >= 1");
  if (limits.max_free_run_rounds < 0) throw Error("limits.max_free_run_rounds", "must be >= 0");
  if (limits.max_list < 1) throw Error("limits.max_list", "must be >= 1");
  if (!web_dir.empty() && !fs::is_directory(web_dir)) throw Error(ErrorCode::kNotFound, "web_dir", "no directory " + web_dir);
}

int http_status(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return 400;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kIo: return 500;
    case ErrorCode::kNumerical: return 422;
    case ErrorCode::kLimit: return 422;
    case ErrorCode::kCancelled: return 409;
  }
  return 500;
}

namespace {

using httplib::Request;
using httplib::Response;

// The charset parameter also keeps cpp-httplib from compressing API answers (its brotli runs at
// the highest quality, which costs more than it saves on loopback and small bodies).
constexpr const char* kJsonType = "application/json; charset=utf-8";

void send_json(Response& res, int status, const Json& body) {
  res.status = status;
  res.set_content(body.dump(), kJsonType);
}

void send_error(Response& res, int status, const std::string& code, const std::string& message,
                const std::string& field = "") {
  send_json(res, status, {{"error", {{"code", code}, {"message", message}, {"field", field}}}});
}

// Strict query strings: only the named parameters, each at most once.
struct Query {
  Query(const Request& req, std::initializer_list<const char*> allowed) : req_(req) {
    std::set<std::string> ok(allowed.begin(), allowed.end());
    // a POST body sent as a form is parsed into params too: only the URL's query counts here
    if (req.method == "POST") {
      if (req.target.find('?') != std::string::npos) throw Error("query", "query parameters are not accepted here");
      return;
    }
    for (const auto& [k, v] : req.params) {
      if (!ok.count(k)) throw Error(k, "unknown query parameter");
      if (req.get_param_value_count(k.c_str()) > 1) throw Error(k, "given more than once");
    }
  }
  std::string str(const char* k) const { return req_.has_param(k) ? req_.get_param_value(k) : std::string(); }
  int integer(const char* k, int fallback, int lo, int hi) const {
    if (!req_.has_param(k)) return fallback;
    std::string s = req_.get_param_value(k);
    try {
      std::size_t pos = 0;
      long long v = std::stoll(s, &pos);
      if (pos != s.size()) throw std::invalid_argument(s);
      if (v < lo || v > hi) throw Error(k, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return static_cast<int>(v);
    } catch (const Error&) {
      throw;
    } catch (const std::exception&) {
      throw Error(k, "expected an integer, got '" + s + "'");
    }
  }
  const Request& req_;
};

// Patterns of every route, for 405 answers on a known path with the wrong method.
const std::vector<std::pair<std::string, std::regex>>& route_patterns() {
  static const std::vector<std::pair<std::string, std::regex>> p = {
      {"GET", std::regex("/healthz")},
      {"GET", std::regex("/metrics")},
      {"GET", std::regex("/v1/openapi\\.json")},
      {"GET POST", std::regex("/v1/jobs")},
      {"GET DELETE", std::regex("/v1/jobs/[^/]+")},
      {"GET", std::regex("/v1/jobs/[^/]+/result")},
      {"GET", std::regex("/v1/(environments|experiments|datasets|models)(/[^/]+)?")},
  };
  return p;
}

std::string mime_type(const fs::path& p) {
  std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".js" || e == ".mjs") return "text/javascript; charset=utf-8";
  if (e == ".css") return "text/css; charset=utf-8";
  if (e == ".json") return "application/json";
  if (e == ".svg") return "image/svg+xml";
  if (e == ".png") return "image/png";
  if (e == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

thread_local std::chrono::steady_clock::time_point t_request_start;

// Deeper bodies are refused before parsing: copying or walking a JSON value recurses per level,
// so a body of a million '[' must not reach the parser's consumers.
constexpr int kMaxJsonDepth = 64;

void check_nesting(const std::string& text, int max_depth) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) throw Error("body", "JSON nested deeper than " + std::to_string(max_depth) + " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

}  // namespace

struct Service::Impl {
  explicit Impl(const ServiceOptions& o) : opt(o), store(o.data_dir), jobs(o, store) {}

  const ServiceOptions& opt;
  Store store;
  JobManager jobs;
  httplib::Server http;

  using Handler = std::function<void(const Request&, Response&)>;

  // Every handler runs inside this: all errors become the one JSON error shape.
  Handler wrap(Handler fn) {
    return [this, fn](const Request& req, Response& res) {
      try {
        fn(req, res);
      } catch (const Error& e) {
        send_error(res, http_status(e.code()), error_code_name(e.code()), e.message(), e.field());
      } catch (const QueueFull& e) {
        res.set_header("Retry-After", std::to_string(opt.retry_after_s));
        send_error(res, 429, "queue_full", std::string(e.what()) + "; retry later");
      } catch (const ShuttingDown& e) {
        res.set_header("Retry-After", std::to_string(opt.retry_after_s));
        send_error(res, 503, "unavailable", e.what());
      } catch (const AlreadyFinished& e) {
        send_error(res, 409, "conflict", e.what(), "id");
      } catch (const std::exception& e) {
        send_error(res, 500, "internal", e.what());
      } catch (...) {
        send_error(res, 500, "internal", "unknown error");
      }
    };
  }

  Json body_json(const Request& req) {
    if (req.body.empty()) throw Error("body", "a JSON object is required");
    check_nesting(req.body, kMaxJsonDepth);
    Json j = parse_json(req.body, "body");
    if (!j.is_object()) throw Error("body", "expected a JSON object");
    return j;
  }

  JobRecord find_job(const std::string& id) {
    auto j = jobs.get(id);
    if (!j) throw Error(ErrorCode::kNotFound, "id", "no job with id '" + id + "'");
    return *j;
  }

  Json page(const Json& items, std::int64_t total, int limit, int offset) {
    Json o = {{"items", items}, {"total", total}, {"limit", limit}, {"offset", offset}};
    if (offset + static_cast<std::int64_t>(items.size()) < total) o["next_offset"] = offset + items.size();
    else o["next_offset"] = nullptr;
    return o;
  }

  Json artifact_json(const std::string& kind, const ArtifactRecord& a) {
    return {{"id", a.id},
            {"url", "/v1/" + kind + "/" + a.id},
            {"job_id", a.job_id},
            {"created_at", a.created_at},
            {"meta", a.meta}};
  }

  Json experiments_list() {
    Json items = Json::array();
    std::vector<std::string> names;
    try {
      names = exp::preset_names();
    } catch (const Error&) {
      // no reproduce.json: every preset file, sorted
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(exp::experiments_dir(), ec))
        if (e.path().extension() == ".json" && e.path().stem() != "reproduce") names.push_back(e.path().stem().string());
      std::sort(names.begin(), names.end());
    }
    for (const auto& n : names) {
      fs::path p = fs::path(exp::experiments_dir()) / (n + ".json");
      if (!fs::is_regular_file(p)) continue;
      try {
        Json c = read_json_file(p.string());
        items.push_back({{"name", n},
                         {"url", "/v1/experiments/" + n},
                         {"kind", c.value("kind", "")},
                         {"description", c.value("description", "")},
                         {"runs", c.value("runs", 1)}});
      } catch (const std::exception&) {
        // an unreadable preset is skipped in the list (GET /v1/experiments/{name} reports it)
      }
    }
    return items;
  }

  void serve_static(const Request& req, Response& res) {
    if (opt.web_dir.empty()) throw Error(ErrorCode::kNotFound, "path", "no web page configured (--web-dir)");
    std::string rel = req.matches.size() > 1 ? std::string(req.matches[1]) : std::string();
    if (rel.empty()) rel = "index.html";
    fs::path root = fs::weakly_canonical(opt.web_dir);
    fs::path file;
    if (rel == "vendor/plotly.min.js") {
      file = root / "node_modules" / "plotly.js-dist-min" / "plotly.min.js";
    } else {
      fs::path r(rel);
      for (const auto& part : r)
        if (part == ".." || part == "." || part.string().empty() || part.string()[0] == '.')
          throw Error(ErrorCode::kNotFound, "path", "no such file");
      std::string first = r.begin()->string();
      if (first == "node_modules" || first == "test" || first == "package.json" || first == "package-lock.json")
        throw Error(ErrorCode::kNotFound, "path", "no such file");
      file = fs::weakly_canonical(root / r);
      // the resolved file must stay inside the web folder (symlinks included)
      auto [m, _] = std::mismatch(root.begin(), root.end(), file.begin(), file.end());
      if (m != root.end()) throw Error(ErrorCode::kNotFound, "path", "no such file");
    }
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) throw Error(ErrorCode::kNotFound, "path", "no such file");
    std::ifstream in(file, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    res.status = 200;
    res.set_header("X-Content-Type-Options", "nosniff");
    std::string type = mime_type(file);
    // large scripts (plotly.min.js): a JavaScript type that cpp-httplib does not brotli-compress
    // on every request (seconds for 5 MB at its fixed highest quality)
    if (type.rfind("text/javascript", 0) == 0 && ss.str().size() > (512u << 10)) type = "application/x-javascript";
    res.set_content(ss.str(), type.c_str());
  }

  std::string metrics_text() {
    JobStats s = jobs.stats();
    std::ostringstream o;
    o << "# HELP rcnav_jobs Jobs in the store by state.\n# TYPE rcnav_jobs gauge\n";
    for (const auto& [st, n] : s.by_state) o << "rcnav_jobs{state=\"" << st << "\"} " << n << "\n";
    o << "# HELP rcnav_queue_length Jobs waiting for a worker.\n# TYPE rcnav_queue_length gauge\n"
      << "rcnav_queue_length " << s.queued << "\n";
    o << "# HELP rcnav_queue_capacity Largest queue before 429.\n# TYPE rcnav_queue_capacity gauge\n"
      << "rcnav_queue_capacity " << s.queue_capacity << "\n";
    o << "# HELP rcnav_jobs_running Jobs running now.\n# TYPE rcnav_jobs_running gauge\n"
      << "rcnav_jobs_running " << s.running << "\n";
    o << "# HELP rcnav_workers Size of the worker pool.\n# TYPE rcnav_workers gauge\n"
      << "rcnav_workers " << s.workers << "\n";
    o << "# HELP rcnav_job_duration_seconds Run time of finished jobs (since this start).\n"
      << "# TYPE rcnav_job_duration_seconds histogram\n";
    for (std::size_t b = 0; b < s.duration_buckets.size(); ++b)
      o << "rcnav_job_duration_seconds_bucket{le=\"" << s.duration_buckets[b] << "\"} " << s.duration_counts[b] << "\n";
    o << "rcnav_job_duration_seconds_bucket{le=\"+Inf\"} " << s.duration_counts.back() << "\n"
      << "rcnav_job_duration_seconds_sum " << s.duration_sum << "\n"
      << "rcnav_job_duration_seconds_count " << s.duration_count << "\n";
    o << "# HELP rcnav_reservoir_steps_total Reservoir steps (x runs) computed by jobs.\n"
      << "# TYPE rcnav_reservoir_steps_total counter\nrcnav_reservoir_steps_total " << s.reservoir_steps << "\n";
    o << "# HELP rcnav_reservoir_steps_per_second Reservoir steps per second of the last job that ran one.\n"
      << "# TYPE rcnav_reservoir_steps_per_second gauge\nrcnav_reservoir_steps_per_second "
      << s.reservoir_steps_per_second << "\n";
    o << "# HELP rcnav_simulator_steps_total Robot steps simulated by jobs.\n"
      << "# TYPE rcnav_simulator_steps_total counter\nrcnav_simulator_steps_total " << s.sim_steps << "\n";
    return o.str();
  }

  void routes() {
    http.Get("/healthz", wrap([this](const Request&, Response& res) {
      send_json(res, 200, {{"status", "ok"}, {"version", RCNAV_VERSION}, {"accepting", jobs.accepting()}});
    }));
    http.Get("/metrics", wrap([this](const Request&, Response& res) {
      res.status = 200;
      res.set_content(metrics_text(), "text/plain; version=0.0.4");
    }));
    http.Get("/v1/openapi.json", wrap([](const Request&, Response& res) { send_json(res, 200, openapi_document()); }));

    http.Post("/v1/jobs", wrap([this](const Request& req, Response& res) {
      Query q(req, {});
      Json request = prepare_job(body_json(req), opt.limits, store);
      JobRecord j = jobs.submit(request);
      res.set_header("Location", "/v1/jobs/" + j.id);
      send_json(res, 202, job_json(j));
    }));
    http.Get("/v1/jobs", wrap([this](const Request& req, Response& res) {
      Query q(req, {"state", "limit", "offset"});
      std::optional<JobState> st;
      if (std::string s = q.str("state"); !s.empty()) st = parse_job_state(s, "state");
      int limit = q.integer("limit", 50, 1, opt.limits.max_list);
      int offset = q.integer("offset", 0, 0, 1 << 30);
      Json items = Json::array();
      for (const auto& j : store.list_jobs(st, limit, offset)) {
        // live progress for the running ones
        auto live = (j.state == JobState::kRunning) ? jobs.get(j.id) : std::nullopt;
        items.push_back(job_json(live ? *live : j, false));
      }
      send_json(res, 200, page(items, store.count_jobs(st), limit, offset));
    }));
    http.Get(R"(/v1/jobs/([^/]+))", wrap([this](const Request& req, Response& res) {
      Query q(req, {});
      send_json(res, 200, job_json(find_job(req.matches[1])));
    }));
    http.Delete(R"(/v1/jobs/([^/]+))", wrap([this](const Request& req, Response& res) {
      Query q(req, {});
      JobRecord j = jobs.cancel(req.matches[1]);
      Json o = job_json(j);
      o["cancel_requested"] = true;
      send_json(res, j.state == JobState::kCancelled ? 200 : 202, o);
    }));
    http.Get(R"(/v1/jobs/([^/]+)/result)", wrap([this](const Request& req, Response& res) {
      Query q(req, {});
      JobRecord j = find_job(req.matches[1]);
      if (j.state != JobState::kSucceeded) {
        Json e = {{"error",
                   {{"code", "not_ready"},
                    {"message", std::string("the job is ") + job_state_name(j.state) + "; a result exists once it succeeded"},
                    {"field", "id"}}},
                  {"state", job_state_name(j.state)}};
        send_json(res, j.state == JobState::kFailed || j.state == JobState::kCancelled ? 410 : 409, e);
        return;
      }
      auto r = store.get_result(j.id);
      if (!r) throw Error(ErrorCode::kNotFound, "id", "the job has no stored result");
      res.status = 200;
      res.set_content(*r, kJsonType);
    }));

    http.Get("/v1/environments", wrap([this](const Request& req, Response& res) {
      Query q(req, {});
      Json items = Json::array();
      for (const auto& n : sim::bundled_environments()) {
        Json it = {{"name", n}, {"url", "/v1/environments/" + n}};
        try {
          sim::Environment e = sim::load_environment(n);
          it["description"] = e.description;
          it["protocol"] = sim::protocol_name(e.protocol.kind);
        } catch (const std::exception& ex) {
          it["error"] = ex.what();
        }
        items.push_back(it);
      }
      send_json(res, 200, page(items, items.size(), static_cast<int>(items.size()), 0));
    }));
    http.Get(R"(/v1/environments/([^/]+))", wrap([](const Request& req, Response& res) {
      Query q(req, {});
      try {
        send_json(res, 200, environment_json(req.matches[1]));
      } catch (const Error& e) {
        throw Error(e.code() == ErrorCode::kInvalidArgument && e.field() == "environment" ? ErrorCode::kNotFound : e.code(),
                    "name", e.message());
      }
    }));
    http.Get("/v1/experiments", wrap([this](const Request& req, Response& res) {
      Query q(req, {});
      Json items = experiments_list();
      send_json(res, 200, page(items, items.size(), static_cast<int>(items.size()), 0));
    }));
    http.Get(R"(/v1/experiments/([^/]+))", wrap([this](const Request& req, Response& res) {
      Query q(req, {});
      std::string name = req.matches[1];
      for (const auto& it : experiments_list())
        if (it["name"] == name) {
          send_json(res, 200, {{"name", name}, {"config", read_json_file(
              (fs::path(exp::experiments_dir()) / (name + ".json")).string())}});
          return;
        }
      throw Error(ErrorCode::kNotFound, "name", "no experiment preset named '" + name + "'");
    }));
    for (std::string kind : {"datasets", "models"}) {
      http.Get("/v1/" + kind, wrap([this, kind](const Request& req, Response& res) {
        Query q(req, {"limit", "offset"});
        int limit = q.integer("limit", 50, 1, opt.limits.max_list);
        int offset = q.integer("offset", 0, 0, 1 << 30);
        Json items = Json::array();
        for (const auto& a : store.list_artifacts(kind, limit, offset)) items.push_back(artifact_json(kind, a));
        send_json(res, 200, page(items, store.count_artifacts(kind), limit, offset));
      }));
      http.Get("/v1/" + kind + "/([^/]+)", wrap([this, kind](const Request& req, Response& res) {
        Query q(req, {});
        auto a = store.get_artifact(kind, req.matches[1]);
        if (!a) throw Error(ErrorCode::kNotFound, "id", "no " + kind.substr(0, kind.size() - 1) + " with id '" +
                                                        std::string(req.matches[1]) + "'");
        send_json(res, 200, artifact_json(kind, *a));
      }));
    }
    // the web page: everything that is not an API route
    http.Get(R"(/((?!v1/|v1$)[^?]*))", wrap([this](const Request& req, Response& res) { serve_static(req, res); }));
  }

  void install() {
    http.new_task_queue = [n = opt.http_threads] { return new httplib::ThreadPool(static_cast<size_t>(n)); };
    http.set_payload_max_length(opt.limits.max_body_bytes);
    http.set_read_timeout(10, 0);
    http.set_write_timeout(10, 0);
    http.set_keep_alive_max_count(1000);
    http.set_keep_alive_timeout(5);
    http.set_tcp_nodelay(true);  // no 40 ms Nagle / delayed-ACK stall on small answers
    http.set_pre_routing_handler([this](const Request& req, Response& res) {
      t_request_start = std::chrono::steady_clock::now();
      res.set_header("Cache-Control", "no-store");
      bool protected_route = req.path.rfind("/v1/", 0) == 0 || req.path == "/v1" || req.path == "/metrics";
      if (!opt.token.empty() && protected_route) {
        std::string h = req.get_header_value("Authorization");
        if (h.rfind("Bearer ", 0) != 0 || !constant_time_equal(h.substr(7), opt.token)) {
          res.set_header("WWW-Authenticate", "Bearer");
          send_error(res, 401, "unauthorized", "a valid 'Authorization: Bearer <token>' header is required");
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    // errors that httplib produces itself (no route, body too large, bad request line)
    http.set_error_handler(httplib::Server::HandlerWithResponse([this](const Request& req, Response& res) {
      if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
      if (res.status == 404) {
        for (const auto& [methods, re] : route_patterns())
          if (std::regex_match(req.path, re)) {
            res.set_header("Allow", methods);
            send_error(res, 405, "method_not_allowed", req.method + " is not allowed on " + req.path);
            return httplib::Server::HandlerResponse::Handled;
          }
        send_error(res, 404, "not_found", "no route " + req.method + " " + req.path);
      } else if (res.status == 413) {
        send_error(res, 413, "payload_too_large",
                   "the body exceeds the limit of " + std::to_string(opt.limits.max_body_bytes) + " bytes", "body");
      } else {
        send_error(res, res.status, res.status >= 500 ? "internal" : "bad_request", "HTTP " + std::to_string(res.status));
      }
      return httplib::Server::HandlerResponse::Handled;
    }));
    http.set_exception_handler([](const Request&, Response& res, std::exception_ptr ep) {
      std::string what = "unknown error";
      try {
        if (ep) std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      send_error(res, 500, "internal", what);
    });
    if (opt.log_requests)
      http.set_logger([](const Request& req, const Response& res) {
        double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_request_start).count();
        std::fprintf(stderr, "http %s %s %d %zuB %.2fms %s\n", req.method.c_str(), req.path.c_str(), res.status,
                     res.body.size(), ms, req.remote_addr.c_str());
      });
    routes();
  }
};

Service::Service(ServiceOptions options) : opt_(std::move(options)) {
  opt_.validate();
  impl_ = std::make_unique<Impl>(opt_);
  impl_->install();
}

Service::~Service() { stop(); }

JobManager& Service::jobs() { return impl_->jobs; }
Store& Service::store() { return impl_->store; }

int Service::start() {
  auto& http = impl_->http;
  if (opt_.port == 0) {
    port_ = http.bind_to_any_port(opt_.host);
    if (port_ <= 0) throw Error(ErrorCode::kIo, "port", "cannot bind " + opt_.host + " to a free port");
  } else {
    if (!http.bind_to_port(opt_.host, opt_.port))
      throw Error(ErrorCode::kIo, "port", "cannot bind " + opt_.host + ":" + std::to_string(opt_.port));
    port_ = opt_.port;
  }
  impl_->jobs.start();
  thread_ = std::thread([this] { impl_->http.listen_after_bind(); });
  return port_;
}

void Service::wait() {
  if (thread_.joinable()) thread_.join();
}

void Service::stop() {
  if (stopped_ || !impl_) return;
  stopped_ = true;
  impl_->jobs.shutdown(opt_.shutdown_grace_s);
  impl_->http.stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace rcnav::server
