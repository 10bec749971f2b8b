// rcnav/server/service.h — the HTTP job service: routes, errors, auth, static web page.
// (server/src: service.cc the frame and error handler, routes.cc the routes, static_files.cc the
// page, metrics_text.cc /metrics, openapi.cc the document; service_impl.h is what they share.)
//
// Routes (all JSON; see openapi_document() and docs/server.md):
//   GET    /healthz                    liveness (never needs the token)
//   GET    /metrics                    Prometheus text format
//   GET    /v1/openapi.json            the OpenAPI 3 document of these routes
//   POST   /v1/jobs                    submit a job -> 202 {job}, Location: /v1/jobs/{id}
//   GET    /v1/jobs?state=&limit=&offset=   list, newest first
//   GET    /v1/jobs/{id}               state, progress, timings, metrics, error, request, estimate
//   GET    /v1/jobs/{id}/result        the full result document (409 until succeeded)
//   DELETE /v1/jobs/{id}               cancel
//   GET    /v1/environments[/{name}]   bundled environments (geometry for plots)
//   GET    /v1/experiments[/{name}]    bundled experiment presets
//   GET    /v1/datasets[/{id}]         stored datasets
//   GET    /v1/models[/{id}]           stored models
//   GET    /, /<file>                  the web page (ServiceOptions::web_dir)
// Every error is {"error": {"code", "message", "field"}} with a 4xx/5xx status, produced in one
// place (rcnav::Error -> 400/404/409/422/500 by its code; 401, 405, 413, 429, 503 by the service).
// HTTP handlers only validate and read; jobs run on the JobManager's workers.
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/server/options.h"

namespace rcnav::server {

class Store;
class JobManager;

class Service {
 public:
  // Validates the options, opens the store and recovers its jobs (nothing listens yet).
  explicit Service(ServiceOptions options);
  ~Service();  // stop()
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Binds (port 0: a free port), starts the workers and serves on a background thread.
  // Returns the bound port. Error(kIo, "port", ...) when the address cannot be bound.
  int start();
  int port() const { return port_; }
  // Blocks until the HTTP server has stopped (after stop()).
  void wait();
  // Stops accepting jobs (503), lets running jobs finish for shutdown_grace_s (then re-queues
  // them), stops the HTTP server. Idempotent; safe from any thread but an HTTP handler.
  void stop();

  // jobs that stop() re-queued in the store without waiting for their workers (see
  // JobManager::shutdown): the process must then end without destructors (_exit)
  int abandoned_jobs() const;
  JobManager& jobs();
  Store& store();
  const ServiceOptions& options() const { return opt_; }

 private:
  struct Impl;
  ServiceOptions opt_;
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  int port_ = 0;
  bool stopped_ = false;
};

// The OpenAPI 3.0 document of the routes above.
Json openapi_document();

// HTTP status of an rcnav::Error code.
int http_status(ErrorCode code);

}  // namespace rcnav::server
