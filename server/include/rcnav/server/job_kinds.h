// rcnav/server/job_kinds.h — the registry of job kinds and the typed request of one job.
//
// A job request is a JSON object {"kind": K, ...fields of K}. parse_job() turns it into the typed
// config of its kind (rcnav/server/job_configs.h) — parsing is the validation: unknown fields,
// wrong types and out-of-range values are rcnav::Error naming the field (HTTP 400), unknown ids
// Error(kNotFound), a size field over the server's Limits Error(kLimit) (HTTP 422). The typed
// value is what a worker runs; its canonical JSON (JobRequest::to_json, parse(to_json(c)) == c)
// is what the store keeps, parsed again only when a job is recovered after a restart.
//
// Every kind also estimates its cost (rcnav::Cost: flops and peak bytes, each share charged to
// the request field responsible) from the typed config; prepare_job() refuses a request whose
// estimate is over Limits::max_job_work / max_job_memory with Error(kLimit) naming the field that
// dominates. The kinds, their fields and defaults are listed in job_configs.h and docs/server.md.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/cost.h"
#include "rcnav/core/json_read.h"
#include "rcnav/server/options.h"
#include "rcnav/server/store.h"

namespace rcnav::server {

}  // namespace rcnav::server
namespace rcnav {
class Farm;
}  // namespace rcnav
namespace rcnav::server {

// What a running job may use.
struct JobEnv {
  Store* store = nullptr;
  ExecutionContext* ctx = nullptr;                // the worker's own threads
  const std::atomic<bool>* cancel = nullptr;      // set by DELETE /v1/jobs/{id} or shutdown
  std::function<void(std::string_view stage, double fraction)> progress;
  std::string job_id;
  std::atomic<std::int64_t>* reservoir_steps = nullptr;  // counter of reservoir steps (x runs)
  std::atomic<std::int64_t>* sim_steps = nullptr;        // counter of robot steps

  // a running job's partial result so far (a sweep's leaderboard): GET /v1/jobs/{id}/partial
  std::function<void(const Json& doc)> partial;

  // a sweep's units over the processes of an MPI run (rcnav/core/farm.h; null: this process
  // alone), and the journal of its finished units (empty: none) — `rcnav sweep --out DIR`
  Farm* farm = nullptr;
  std::string journal;
  bool resume = false;  // the journal's finished units are taken, not computed again
  // the service's --sweep-launcher (empty: none) and this program, which it launches
  std::string sweep_launcher, self_exe;
  Json limits;  // the service's limits, which a launched sweep is given (limits_to_json)

  void report(std::string_view stage, double f) const {
    if (progress) progress(stage, f);
  }
  void publish(const Json& doc) const {
    if (partial) partial(doc);
  }
  void check_cancel() const;  // Error(kCancelled) when the flag is set
};

struct JobOutput {
  Json metrics = Json::object();  // the summary shown by GET /v1/jobs/{id}
  Json result = Json::object();   // the full document of GET /v1/jobs/{id}/result
};

// What parsing a request may consult: the limits (size fields) and the store (ids of datasets
// and models, whose rows and shapes the typed config records).
struct JobContext {
  const Limits& limits;
  Store& store;
};

// A parsed, validated request of one kind (the typed config behind a type-erased handle).
class JobRequest {
 public:
  virtual ~JobRequest() = default;
  virtual const std::string& kind() const = 0;
  // canonical JSON {"kind", every field with its value}; parsing it gives an equal config
  virtual Json to_json() const = 0;
  // estimated work and peak memory, fields named like the request ("reservoir.size")
  virtual Cost cost() const = 0;
  // the work, on a worker. Throws rcnav::Error (kCancelled when cancelled).
  virtual JobOutput run(const JobEnv& env) const = 0;
};
using JobRequestPtr = std::shared_ptr<const JobRequest>;

// One entry of the registry.
struct JobKind {
  std::string name;
  std::string summary;                                             // one line for docs and OpenAPI
  std::function<JobRequestPtr(const Json&, const JobContext&)> parse;  // the whole body, "kind" included
  std::function<Json()> schema;                                    // OpenAPI properties of the fields
  std::vector<std::string> required;                               // required fields (besides "kind")
};
// The registry: every job kind, once (server/src/job_kinds.cc).
const std::vector<JobKind>& job_kinds();
std::vector<std::string> job_kind_names();

// Parses a request (a submitted body or a stored canonical request) into its typed config.
JobRequestPtr parse_job(const Json& body, const JobContext& ctx);

// A submitted job: its typed request and the estimate it was admitted with.
struct PreparedJob {
  JobRequestPtr request;
  Cost estimate;
};
// parse_job() and the check of the estimate against limits.max_job_work / max_job_memory:
// Error(kLimit, dominant field, "... estimate ... limit ...").
PreparedJob prepare_job(const Json& body, const Limits& limits, Store& store);
void check_cost(const Cost& c, const Limits& limits);

// Geometry of an environment for plots: bounds, walls, objects, locations, protocol.
Json environment_json(const std::string& name);

// Thins a series to at most `max_points` points (every k-th, keeping the last) for plots.
std::vector<double> thin(const std::vector<double>& v, std::size_t max_points);

}  // namespace rcnav::server
