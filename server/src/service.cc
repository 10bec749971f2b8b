// The HTTP layer's frame: options, the one error handler, auth, request logs and the Service's
// life cycle (routes in routes.cc, the web page in static_files.cc, /metrics in metrics_text.cc).
#include "rcnav/server/service.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "http_pool.h"
#include "rcnav/core/text.h"
#include "service_impl.h"

namespace rcnav::server {

namespace fs = std::filesystem;

#define RCNAV_LIMIT_FIELDS(X)                                                                      \
  X(max_body_bytes) X(max_dataset_bytes) X(max_reservoir_size) X(max_steps) X(max_total_steps) X(max_runs) \
  X(max_robots) X(max_free_run_rounds) X(max_list) X(max_job_work) X(max_job_memory) X(max_cv_lambdas)     \
  X(max_cv_folds) X(max_channels) X(max_episodes) X(max_job_seconds)

Json limits_to_json(const Limits& l) {
  Json j = Json::object();
#define RCNAV_PUT(f) j[#f] = l.f;
  RCNAV_LIMIT_FIELDS(RCNAV_PUT)
#undef RCNAV_PUT
  return j;
}

Limits limits_from_json(const Json& j) {
  Limits l;
  JsonReader r(j, "limits");
#define RCNAV_GET(f) r.get(#f, l.f);
  RCNAV_LIMIT_FIELDS(RCNAV_GET)
#undef RCNAV_GET
  r.finish();
  ServiceOptions o;
  o.limits = l;
  o.validate();
  return l;
}

void ServiceOptions::validate() const {
  if (host.empty()) throw Error("host", "must not be empty");
  if (port < 0 || port > 65535) throw Error("port", "must be in [0, 65535]");
  if (data_dir.empty()) throw Error("data_dir", "must not be empty");
  if (workers < 1 || workers > 64) throw Error("workers", "must be in [1, 64]");
  if (job_threads < 0 || job_threads > 256) throw Error("job_threads", "must be in [0, 256]");
  if (http_threads < 1 || http_threads > 4096) throw Error("http_threads", "must be in [1, 4096]");
  if (read_timeout_s < 1 || read_timeout_s > 3600) throw Error("read_timeout_s", "must be in [1, 3600]");
  if (write_timeout_s < 1 || write_timeout_s > 3600) throw Error("write_timeout_s", "must be in [1, 3600]");
  if (keep_alive_timeout_s < 1 || keep_alive_timeout_s > 3600) throw Error("keep_alive_timeout_s", "must be in [1, 3600]");
  if (keep_alive_max_requests < 1) throw Error("keep_alive_max_requests", "must be >= 1");
  if (max_attempts < 1) throw Error("max_attempts", "must be >= 1");
  if (!(min_free_bytes >= 0)) throw Error("min_free_bytes", "must be >= 0");
  if (!(limits.max_job_seconds >= 0)) throw Error("limits.max_job_seconds", "must be >= 0 (0: no limit)");
  for (const auto& o : allow_origins)
    if (o.rfind("http://", 0) != 0 && o.rfind("https://", 0) != 0)
      throw Error("allow_origins", "an origin is scheme://host[:port], got '" + o + "'");
  if (queue_capacity < 0 || queue_capacity > 100000) throw Error("queue_capacity", "must be in [0, 100000]");
  if (retry_after_s < 1) throw Error("retry_after_s", "must be >= 1");
  if (!(shutdown_grace_s >= 0)) throw Error("shutdown_grace_s", "must be >= 0");
  if (limits.max_body_bytes < 1024) throw Error("limits.max_body_bytes", "must be >= 1024");
  if (limits.max_dataset_bytes < 1024) throw Error("limits.max_dataset_bytes", "must be >= 1024");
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
  std::error_code ec;
  if (!web_dir.empty() && !fs::is_directory(web_dir, ec)) throw Error(ErrorCode::kNotFound, "web_dir", "no directory " + web_dir);
}

int http_status(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return 400;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kIo: return 500;
    case ErrorCode::kNumerical: return 422;
    case ErrorCode::kLimit: return 422;
    case ErrorCode::kCancelled: return 409;
    case ErrorCode::kStorageFull: return 507;
    case ErrorCode::kUnprocessable: return 422;
  }
  return 500;
}

void send_json(Response& res, int status, const Json& body) {
  res.status = status;
  res.set_content(dump_json(body), kJsonType);
}

void send_error(Response& res, int status, const std::string& code, const std::string& message,
                const std::string& field) {
  send_json(res, status,
            {{"error", {{"code", code}, {"message", printable(message, 2000)}, {"field", printable(field, 200)}}}});
}

namespace {

thread_local std::chrono::steady_clock::time_point t_request_start;

}  // namespace

Service::Impl::Handler Service::Impl::wrap(Handler fn) {
  return [this, fn](const Request& req, Response& res) {
    try {
      try {
        fn(req, res);
      } catch (const Error& e) {
        if (e.code() == ErrorCode::kStorageFull) res.set_header("Retry-After", std::to_string(opt.retry_after_s));
        send_error(res, http_status(e.code()), error_code_name(e.code()), e.message(), e.field());
      } catch (const HttpError& e) {
        send_error(res, e.status, e.code, e.what(), e.field);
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
    } catch (...) {
      // even the error answer failed (out of memory): a bare 500, never an escaping exception
      res.status = 500;
      res.body.clear();
    }
  };
}

Json Service::Impl::body_json(const std::string& body) {
  if (body.empty()) throw Error("body", "a JSON object is required");
  Json j = parse_json(body, "body");
  if (!j.is_object()) throw Error("body", "expected a JSON object");
  return j;
}

bool Service::Impl::is_dataset_upload(const Request& req) const {
  return req.method == "POST" && req.path == "/v1/datasets";
}

std::size_t Service::Impl::body_limit(const Request& req) const {
  return is_dataset_upload(req) ? opt.limits.max_dataset_bytes : opt.limits.max_body_bytes;
}

std::string Service::Impl::read_body(const httplib::ContentReader& reader, Response& res, std::size_t cap) {
  if (cap == 0) cap = opt.limits.max_body_bytes;
  std::string body;
  bool too_big = false;
  bool ok = reader([&](const char* data, std::size_t n) {
    if (body.size() + n > cap) {
      too_big = true;  // stop reading: a chunked body is capped while it streams
      return false;
    }
    body.append(data, n);
    return true;
  });
  if (too_big || !ok) res.set_header("Connection", "close");  // the rest of the body is not read
  if (too_big)
    throw HttpError(413, "payload_too_large", "the body exceeds the limit of " + std::to_string(cap) + " bytes", "body");
  if (!ok) throw HttpError(400, "bad_request", "the body could not be read (cut short or badly chunked)", "body");
  return body;
}

void Service::Impl::spool_body(const httplib::ContentReader& reader, Response& res, std::size_t cap,
                               const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw HttpError(507, "storage_full", "cannot write the upload to the data directory: " + std::string(std::strerror(errno)), "body");
  std::size_t written = 0;
  bool too_big = false, write_failed = false;
  bool ok = reader([&](const char* data, std::size_t n) {
    if (written + n > cap) {
      too_big = true;  // stop reading: a chunked body is capped while it streams
      return false;
    }
    if (std::fwrite(data, 1, n, f) != n) {
      write_failed = true;
      return false;
    }
    written += n;
    return true;
  });
  if (std::fclose(f) != 0) write_failed = true;
  if (too_big || !ok) res.set_header("Connection", "close");  // the rest of the body is not read
  if (too_big)
    throw HttpError(413, "payload_too_large", "the body exceeds the limit of " + std::to_string(cap) + " bytes", "body");
  if (write_failed)
    throw HttpError(507, "storage_full", "the upload could not be written to the data directory (device full?)", "body");
  if (!ok) throw HttpError(400, "bad_request", "the body could not be read (cut short or badly chunked)", "body");
}

namespace {

// SO_REUSEADDR only (cpp-httplib's default adds SO_REUSEPORT, with which a second server binds
// the same port and the kernel splits the connections between the two)
void exclusive_socket_options(socket_t sock) {
  int yes = 1;
  setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<void*>(&yes), sizeof(yes));
}

}  // namespace

void Service::Impl::install() {
  http.new_task_queue = [this] {
    auto* p = new ElasticPool(static_cast<std::size_t>(opt.http_threads), 30.0);
    pool = p;
    return p;
  };
  http.set_socket_options(exclusive_socket_options);
  http.set_payload_max_length(std::max(opt.limits.max_body_bytes, opt.limits.max_dataset_bytes));  // per route: body_limit
  http.set_read_timeout(opt.read_timeout_s, 0);
  http.set_write_timeout(opt.write_timeout_s, 0);
  http.set_keep_alive_max_count(static_cast<std::size_t>(opt.keep_alive_max_requests));
  http.set_keep_alive_timeout(opt.keep_alive_timeout_s);
  http.set_tcp_nodelay(true);  // no 40 ms Nagle / delayed-ACK stall on small answers
  http.set_pre_routing_handler([this](const Request& req, Response& res) {
    t_request_start = std::chrono::steady_clock::now();
    try {
      return guard(req, res);
    } catch (...) {
      res.status = 500;
      res.body.clear();
      return httplib::Server::HandlerResponse::Handled;
    }
  });
  // errors that httplib produces itself (no route, body too large, bad request line)
  http.set_error_handler(httplib::Server::HandlerWithResponse([this](const Request& req, Response& res) {
    try {
      if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
      const std::string path = printable(req.path, 200);
      if (res.status == 404) {
        for (const auto& [methods, re] : route_patterns())
          if (std::regex_match(req.path, re)) {
            res.set_header("Allow", methods);
            send_error(res, 405, "method_not_allowed", printable(req.method, 20) + " is not allowed on " + path);
            return httplib::Server::HandlerResponse::Handled;
          }
        send_error(res, 404, "not_found", "no route " + printable(req.method, 20) + " " + path);
      } else if (res.status == 413) {
        res.set_header("Connection", "close");
        send_error(res, 413, "payload_too_large", "the body exceeds the limit of " + std::to_string(body_limit(req)) + " bytes",
                   "body");
      } else {
        send_error(res, res.status, res.status >= 500 ? "internal" : "bad_request", "HTTP " + std::to_string(res.status));
      }
    } catch (...) {
      res.body.clear();
    }
    return httplib::Server::HandlerResponse::Handled;
  }));
  http.set_exception_handler([](const Request&, Response& res, std::exception_ptr ep) {
    try {
      std::string what = "unknown error";
      try {
        if (ep) std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      send_error(res, 500, "internal", what);
    } catch (...) {
      res.status = 500;
      res.body.clear();
    }
  });
  if (opt.log_requests)
    http.set_logger([](const Request& req, const Response& res) {
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_request_start).count();
      // the path and method as printable text: a client's bytes never make a second log line
      std::fprintf(stderr, "http %s %s %d %zuB %.2fms %s\n", printable(req.method, 20).c_str(),
                   printable(req.path, 200).c_str(), res.status, res.body.size(), ms, req.remote_addr.c_str());
    });
  routes();
}
DataDirLock::DataDirLock(const std::string& data_dir) {
  std::error_code ec;
  fs::create_directories(data_dir, ec);
  if (ec) throw Error(ErrorCode::kIo, "data_dir", "cannot create " + data_dir + ": " + ec.message());
  const std::string path = (fs::path(data_dir) / "lock").string();
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error(ErrorCode::kIo, "data_dir", "cannot open " + path + ": " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char pid[32] = {0};
    ssize_t n = ::pread(fd_, pid, sizeof pid - 1, 0);
    ::close(fd_);
    fd_ = -1;
    std::string holder = n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : "?";
    while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
    if (err == EWOULDBLOCK)
      throw Error(ErrorCode::kIo, "data_dir",
                  "the data directory " + data_dir + " is in use by another rcnav serve (process " + holder +
                      "); stop it or give another --data-dir");
    throw Error(ErrorCode::kIo, "data_dir", "cannot lock " + path + ": " + std::strerror(err));
  }
  const std::string me = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
    // the lock holds without the pid in it; only the second instance's message is poorer
  }
}

DataDirLock::~DataDirLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

Service::Service(ServiceOptions options) : opt_(std::move(options)) {
  opt_.validate();
  impl_ = std::make_unique<Impl>(opt_);
  impl_->install();
}

Service::~Service() { stop(); }

JobManager& Service::jobs() { return impl_->jobs; }
int Service::abandoned_jobs() const { return impl_ ? impl_->jobs.abandoned() : 0; }
Store& Service::store() { return impl_->store; }

int Service::start() {
  auto& http = impl_->http;
  if (opt_.port == 0) {
    port_ = http.bind_to_any_port(opt_.host);
    if (port_ <= 0) throw Error(ErrorCode::kIo, "port", "cannot bind " + opt_.host + " to a free port");
  } else {
    if (!http.bind_to_port(opt_.host, opt_.port))
      throw Error(ErrorCode::kIo, "port",
                  "cannot listen on " + opt_.host + ":" + std::to_string(opt_.port) +
                      ": the port is in use (another rcnav serve?) or the address is not one of this machine's");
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
