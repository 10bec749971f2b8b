// Private to server/src: the HTTP layer's pieces shared by service.cc (the Service, its error
// handler and hooks), routes.cc (the API routes), static_files.cc (the web page) and
// metrics_text.cc (Prometheus text).
#pragma once

#include <httplib.h>

#include <functional>
#include <initializer_list>
#include <regex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "rcnav/server/jobs.h"
#include "rcnav/server/service.h"
#include "rcnav/server/store.h"

namespace rcnav::server {

using httplib::Request;
using httplib::Response;

// The charset parameter also keeps cpp-httplib from compressing API answers (its brotli runs at
// the highest quality, which costs more than it saves on loopback and small bodies).
inline constexpr const char* kJsonType = "application/json; charset=utf-8";

void send_json(Response& res, int status, const Json& body);
void send_error(Response& res, int status, const std::string& code, const std::string& message,
                const std::string& field = "");

// The file of the web page a GET names (web_dir, with the confinement rules of docs/server.md).
void serve_static(const std::string& web_dir, const Request& req, Response& res);

// Patterns of every route with their methods, for 405 answers on a known path (routes.cc).
const std::vector<std::pair<std::string, std::regex>>& route_patterns();

// The Prometheus text exposition of the job counters.
std::string metrics_text(const JobStats& s);

// An answer with its own status (413, 400 on a body that cannot be read), from a route.
struct HttpError : std::runtime_error {
  HttpError(int s, std::string c, const std::string& m, std::string f = "")
      : std::runtime_error(m), status(s), code(std::move(c)), field(std::move(f)) {}
  int status;
  std::string code, field;
};

class ElasticPool;

// The data directory held by one process: an flock()ed file "lock" holding the holder's pid.
// A second instance fails with Error(kIo, "data_dir", "... in use by process <pid> ...").
class DataDirLock {
 public:
  explicit DataDirLock(const std::string& data_dir);
  ~DataDirLock();
  DataDirLock(const DataDirLock&) = delete;
  DataDirLock& operator=(const DataDirLock&) = delete;

 private:
  int fd_ = -1;
};

struct Service::Impl {
  explicit Impl(const ServiceOptions& o) : opt(o), lock(o.data_dir), store(o.data_dir), jobs(o, store) {}

  const ServiceOptions& opt;
  DataDirLock lock;  // before the store opens anything
  Store store;
  JobManager jobs;
  httplib::Server http;

  using Handler = std::function<void(const Request&, Response&)>;

  ElasticPool* pool = nullptr;  // the HTTP task queue (owned by `http`)

  // Every handler runs inside this: all errors become the one JSON error shape (service.cc).
  Handler wrap(Handler fn);
  // Host, Origin, CORS, body framing and type, token: Handled when refused (request_guard.cc)
  httplib::Server::HandlerResponse guard(const Request& req, Response& res);
  // a body read while it streams, at most `cap` bytes (0: limits.max_body_bytes; HttpError 413 above)
  std::string read_body(const httplib::ContentReader& reader, Response& res, std::size_t cap = 0);
  // the body written to `path` as it streams, up to cap bytes (413 above; 507 when it cannot be written)
  void spool_body(const httplib::ContentReader& reader, Response& res, std::size_t cap, const std::string& path);
  // POST /v1/datasets: a file, not JSON, under limits.max_dataset_bytes
  bool is_dataset_upload(const Request& req) const;
  std::size_t body_limit(const Request& req) const;
  // the request body as a JSON object (parse_json refuses deep nesting while it parses)
  Json body_json(const std::string& body);
  // timeouts, auth, error handlers, logging, then routes()
  void install();
  // the routes of service.h (routes.cc)
  void routes();

  // helpers of the routes (routes.cc)
  JobRecord find_job(const std::string& id);
  Json page(const Json& items, std::int64_t total, int limit, int offset);
  Json artifact_json(const std::string& kind, const ArtifactRecord& a);
  Json experiments_list();
};

}  // namespace rcnav::server
