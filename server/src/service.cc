// The HTTP layer's frame: options, the one error handler, auth, request logs and the Service's
// life cycle (routes in routes.cc, the web page in static_files.cc, /metrics in metrics_text.cc).
#include "rcnav/server/service.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "service_impl.h"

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
  if (!(limits.max_job_work > 0)) throw Error("limits.max_job_work", "must be > 0");
  if (!(limits.max_job_memory > 0)) throw Error("limits.max_job_memory", "must be > 0");
  if (limits.max_cv_lambdas < 1) throw Error("limits.max_cv_lambdas", "must be >= 1");
  if (limits.max_cv_folds < 2) throw Error("limits.max_cv_folds", "must be >= 2");
  if (limits.max_channels < 1) throw Error("limits.max_channels", "must be >= 1");
  if (limits.max_episodes < 1) throw Error("limits.max_episodes", "must be >= 1");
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

void send_json(Response& res, int status, const Json& body) {
  res.status = status;
  res.set_content(body.dump(), kJsonType);
}

void send_error(Response& res, int status, const std::string& code, const std::string& message,
                const std::string& field) {
  send_json(res, status, {{"error", {{"code", code}, {"message", message}, {"field", field}}}});
}

namespace {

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

Service::Impl::Handler Service::Impl::wrap(Handler fn) {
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

Json Service::Impl::body_json(const Request& req) {
  if (req.body.empty()) throw Error("body", "a JSON object is required");
  check_nesting(req.body, kMaxJsonDepth);
  Json j = parse_json(req.body, "body");
  if (!j.is_object()) throw Error("body", "expected a JSON object");
  return j;
}

void Service::Impl::install() {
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
