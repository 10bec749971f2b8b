// Private to server/src: the HTTP layer's pieces shared by service.cc (the Service, its error
// handler and hooks), routes.cc (the API routes), static_files.cc (the web page) and
// metrics_text.cc (Prometheus text).
#pragma once

#include <httplib.h>

#include <functional>
#include <initializer_list>
#include <regex>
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

struct Service::Impl {
  explicit Impl(const ServiceOptions& o) : opt(o), store(o.data_dir), jobs(o, store) {}

  const ServiceOptions& opt;
  Store store;
  JobManager jobs;
  httplib::Server http;

  using Handler = std::function<void(const Request&, Response&)>;

  // Every handler runs inside this: all errors become the one JSON error shape (service.cc).
  Handler wrap(Handler fn);
  // the request body as a JSON object (depth-checked before parsing)
  Json body_json(const Request& req);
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
