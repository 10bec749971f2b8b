// The API routes (service.h lists them): jobs, resources, health, metrics, OpenAPI and the page.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <regex>
#include <set>

#include "rcnav/server/dataset_import.h"
#include "rcnav/core/npy.h"
#include "rcnav/server/job_configs.h"
#include "rcnav/server/task_datasets.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/sim/environment.h"
#include "http_pool.h"
#include "rcnav/core/text.h"
#include "mapped_file.h"
#include "service_impl.h"

namespace rcnav::server {

namespace fs = std::filesystem;

namespace {

// Strict query strings: only the named parameters, each at most once.
struct Query {
  // post_query: a POST that takes query parameters (its body is a file, never a form: the guard
  // refuses form bodies on that route)
  Query(const Request& req, std::initializer_list<const char*> allowed, bool post_query = false) : req_(req) {
    std::set<std::string> ok(allowed.begin(), allowed.end());
    // a POST body sent as a form is parsed into params too: only the URL's query counts here
    if (req.method == "POST" && !post_query) {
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
    // an optional '-' and at most 18 digits (std::stoll would take " 5" and "+5"; 18 digits
    // always fit, so the conversion below cannot fail)
    const std::size_t digits = s.size() - (!s.empty() && s[0] == '-');
    if (digits == 0 || digits > 18 || s.find_first_not_of("0123456789", s.size() - digits) != std::string::npos)
      throw Error(k, "expected an integer, got '" + printable(s, 40) + "'");
    const long long v = std::stoll(s);
    if (v < lo || v > hi) throw Error(k, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return static_cast<int>(v);
  }
  const Request& req_;
};

}  // namespace

const std::vector<std::pair<std::string, std::regex>>& route_patterns() {
  static const std::vector<std::pair<std::string, std::regex>> p = {
      {"GET", std::regex("/healthz")},
      {"GET", std::regex("/metrics")},
      {"GET", std::regex("/v1/openapi\\.json")},
      {"GET POST", std::regex("/v1/jobs")},
      {"GET DELETE", std::regex("/v1/jobs/[^/]+")},
      {"GET", std::regex("/v1/jobs/[^/]+/(result|partial)")},
      {"GET POST", std::regex("/v1/datasets")},
      {"POST", std::regex("/v1/datasets/tasks")},
      {"GET DELETE", std::regex("/v1/datasets/[^/]+")},
      {"GET", std::regex("/v1/datasets/[^/]+/download")},
      {"GET", std::regex("/v1/models/[^/]+/download")},
      {"GET", std::regex("/v1/(environments|experiments|models)(/[^/]+)?")},
  };
  return p;
}

JobRecord Service::Impl::find_job(const std::string& id) {
  auto j = jobs.get(id);
  if (!j) throw Error(ErrorCode::kNotFound, "id", "no job with id '" + id + "'");
  return *j;
}

Json Service::Impl::page(const Json& items, std::int64_t total, int limit, int offset) {
  Json o = {{"items", items}, {"total", total}, {"limit", limit}, {"offset", offset}};
  if (offset + static_cast<std::int64_t>(items.size()) < total) o["next_offset"] = offset + items.size();
  else o["next_offset"] = nullptr;
  return o;
}

Json Service::Impl::artifact_json(const std::string& kind, const ArtifactRecord& a) {
  return {{"id", a.id},
          {"url", "/v1/" + kind + "/" + a.id},
          {"job_id", a.job_id},
          {"created_at", a.created_at},
          {"meta", a.meta}};
}

Json Service::Impl::experiments_list() {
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
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) continue;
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

// One piece: the route table, one registration per route of service.h in the same order, each a
// few lines that validate the query and call the store or the job manager.
void Service::Impl::routes() {
  http.Get("/healthz", wrap([this](const Request&, Response& res) {
    // alive (200) either way: a restart would not free the disk; "degraded" says what is wrong
    JobManager::Health h = jobs.health();
    Json storage = {{"ok", !h.degraded()}, {"free_bytes", h.free_bytes}, {"low_space", h.low_space},
                    {"unsaved_jobs", h.unsaved}};
    if (!h.storage_error.empty()) storage["error"] = h.storage_error;
    send_json(res, 200, {{"status", h.degraded() ? "degraded" : "ok"}, {"version", RCNAV_VERSION},
                         {"accepting", jobs.accepting()}, {"storage", storage}});
  }));
  http.Get("/metrics", wrap([this](const Request&, Response& res) {
    res.status = 200;
    std::string text = metrics_text(jobs.stats());
    if (pool != nullptr) {  // the HTTP connections (the pool lives while the server listens)
      ElasticPool::Counts c = pool->counts();
      text += "# HELP rcnav_http_threads HTTP threads (one per open connection, started on demand).\n"
              "# TYPE rcnav_http_threads gauge\nrcnav_http_threads " + std::to_string(c.threads) + "\n";
      text += "# HELP rcnav_http_connections_busy Connections being served.\n"
              "# TYPE rcnav_http_connections_busy gauge\nrcnav_http_connections_busy " + std::to_string(c.busy) + "\n";
      text += "# HELP rcnav_http_connections_waiting Connections waiting for a thread (--http-threads reached).\n"
              "# TYPE rcnav_http_connections_waiting gauge\nrcnav_http_connections_waiting " + std::to_string(c.waiting) + "\n";
      text += "# HELP rcnav_http_threads_peak Most HTTP threads at once since the start.\n"
              "# TYPE rcnav_http_threads_peak gauge\nrcnav_http_threads_peak " + std::to_string(c.peak_threads) + "\n";
    }
    res.set_content(text, "text/plain; version=0.0.4");
  }));
  http.Get("/v1/openapi.json", wrap([](const Request&, Response& res) { send_json(res, 200, openapi_document()); }));

  http.Post("/v1/jobs", [this](const Request& req, Response& res, const httplib::ContentReader& reader) {
    wrap([&](const Request& req, Response& res) {
      Query q(req, {});
      std::string body = read_body(reader, res);
      JobRecord j = jobs.submit(prepare_job(body_json(body), opt.limits, store));
      res.set_header("Location", "/v1/jobs/" + j.id);
      send_json(res, 202, job_json(j));
    })(req, res);
  });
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
  // a running job's result so far (a sweep's leaderboard of the trials done)
  http.Get(R"(/v1/jobs/([^/]+)/partial)", wrap([this](const Request& req, Response& res) {
    Query q(req, {});
    JobRecord j = find_job(req.matches[1]);
    auto doc = j.state == JobState::kRunning ? jobs.partial(j.id) : std::nullopt;
    if (!doc) {
      const bool done = j.state == JobState::kSucceeded;
      send_json(res, 404,
                {{"error", {{"code", "not_found"},
                            {"message", done ? "the job has finished: its whole result is at /v1/jobs/" + j.id + "/result"
                                             : std::string("the job is ") + job_state_name(j.state) +
                                                   " and has no partial result (sweeps publish one after each batch of trials)"},
                            {"field", "id"}}},
                 {"state", job_state_name(j.state)}});
      return;
    }
    res.status = 200;
    res.set_content(*doc, kJsonType);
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
  // a user's dataset file: the body is the file (CSV, .npy, .npz), streamed under
  // --max-dataset-bytes; roles and names in the query; content-addressed (dataset_import.h)
  http.Post("/v1/datasets", [this](const Request& req, Response& res, const httplib::ContentReader& reader) {
    wrap([&](const Request& req, Response& res) {
      Query q(req, {"format", "columns", "inputs", "outputs", "sequence", "name"}, true);
      DatasetImport o;
      if (std::string f = q.str("format"); !f.empty()) o.format = data::parse_table_format(f, "format");
      o.columns = split_names(q.str("columns"));
      o.inputs = split_names(q.str("inputs"));
      o.outputs = split_names(q.str("outputs"));
      o.sequence = q.str("sequence");
      o.name = q.str("name");
      check_limit("inputs", static_cast<double>(o.inputs.size()), opt.limits.max_channels, "columns");
      check_limit("outputs", static_cast<double>(o.outputs.size()), opt.limits.max_channels, "columns");
      if (jobs.health().degraded() || store.free_bytes() < static_cast<std::uint64_t>(opt.min_free_bytes))
        throw HttpError(507, "storage_full", "the data directory's device is (nearly) full: no dataset can be stored", "body");
      // the body goes to a temporary file beside the datasets as it streams (a leftover is removed at
      // the next start), then is parsed from the file's mapped pages: no heap copy of the upload
      const RemoveOnExit spool{(fs::path(store.data_dir()) / "datasets" / (new_id("upload") + ".tmp")).string()};
      spool_body(reader, res, opt.limits.max_dataset_bytes, spool.path);
      const MappedFile body(spool.path);
      data::TableReadOptions caps;
      caps.max_values = std::max<std::size_t>(1, opt.limits.max_dataset_bytes / 2);  // a value is >= 2 bytes of CSV
      ImportedDataset d = import_dataset(store, body.bytes(), o, caps);
      res.set_header("Location", "/v1/datasets/" + d.artifact.id);
      Json j = artifact_json("datasets", d.artifact);
      j["created"] = d.created;
      send_json(res, d.created ? 201 : 200, j);
    })(req, res);
  });
  // a standard task generated from a seed, stored as a table dataset (rcnav/server/task_datasets.h)
  http.Post("/v1/datasets/tasks", [this](const Request& req, Response& res, const httplib::ContentReader& reader) {
    wrap([&](const Request& req, Response& res) {
      Query q(req, {});
      ImportedDataset d = store_task_dataset(store, body_json(read_body(reader, res)), opt.limits);
      res.set_header("Location", "/v1/datasets/" + d.artifact.id);
      Json j = artifact_json("datasets", d.artifact);
      j["created"] = d.created;
      send_json(res, d.created ? 201 : 200, j);
    })(req, res);
  });
  http.Get(R"(/v1/datasets/([^/]+)/download)", wrap([this](const Request& req, Response& res) {
    Query q(req, {});
    const std::string id = req.matches[1];
    if (!store.get_artifact("datasets", id))
      throw Error(ErrorCode::kNotFound, "id", "no dataset with id '" + printable(id, 60) + "'");
    const std::string path = store.dataset_path(id);
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec) throw Error(ErrorCode::kNotFound, "id", "the file of dataset '" + printable(id, 60) + "' is missing");
    auto file = std::make_shared<std::ifstream>(path, std::ios::binary);
    if (!*file) throw Error(ErrorCode::kIo, "id", "cannot open the file of dataset '" + printable(id, 60) + "'");
    res.set_header("Content-Disposition", "attachment; filename=\"" + id + ".npz\"");
    res.set_header("Cache-Control", "no-store");
    res.set_content_provider(static_cast<std::size_t>(size), "application/octet-stream",
                             [file](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               std::vector<char> buf(std::min<std::size_t>(length, 1u << 20));
                               file->seekg(static_cast<std::streamoff>(offset));
                               file->read(buf.data(), static_cast<std::streamsize>(buf.size()));
                               const auto got = static_cast<std::size_t>(file->gcount());
                               if (got == 0) return false;
                               return sink.write(buf.data(), got);
                             });
  }));
  http.Delete(R"(/v1/datasets/([^/]+))", wrap([this](const Request& req, Response& res) {
    Query q(req, {});
    const std::string id = req.matches[1];
    if (!store.get_artifact("datasets", id))
      throw Error(ErrorCode::kNotFound, "id", "no dataset with id '" + printable(id, 60) + "'");
    for (JobState st : {JobState::kQueued, JobState::kRunning})
      for (const JobRecord& j : store.list_jobs(st, 1 << 20, 0))
        if (j.request.is_object() && j.request.value("dataset", "") == id)
          throw HttpError(409, "conflict", "job " + j.id + " (" + job_state_name(st) + ") uses this dataset; cancel it or wait", "id");
    // (a job submitted between the scan above and here fails when it runs, naming the dataset)
    if (!delete_dataset(store, id))
      throw Error(ErrorCode::kNotFound, "id", "no dataset with id '" + printable(id, 60) + "'");
    send_json(res, 200, {{"id", id}, {"deleted", true}});
  }));
  // a model as one .npz numpy reads: every array of its directory, and `meta` (the model file's
  // JSON with the stored meta: channels, columns, pose box, readout options, λ)
  http.Get(R"(/v1/models/([^/]+)/download)", wrap([this](const Request& req, Response& res) {
    Query q(req, {});
    const std::string id = req.matches[1];
    auto a = store.get_artifact("models", id);
    if (!a) throw Error(ErrorCode::kNotFound, "id", "no model with id '" + printable(id, 60) + "'");
    const fs::path dir = store.model_path(id);
    std::map<std::string, NpyArray> arrays;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().extension() == ".npy") arrays[e.path().stem().string()] = read_npy(e.path().string());
    if (ec || arrays.empty()) throw Error(ErrorCode::kNotFound, "id", "the files of model '" + printable(id, 60) + "' are missing");
    const Json meta = {{"format", "rcnav.model.npz"}, {"version", 1}, {"id", id},
                       {"model", read_json_file((dir / "model.json").string())}, {"stored", a->meta}};
    const std::string m = dump_json(meta);
    arrays["meta"] = NpyArray::from(reinterpret_cast<const std::uint8_t*>(m.data()), {m.size()});
    const fs::path tmp = fs::temp_directory_path() / (new_id("download") + ".npz");
    write_npz(tmp.string(), arrays);
    std::ifstream f(tmp, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    f.close();
    fs::remove(tmp, ec);
    res.set_header("Content-Disposition", "attachment; filename=\"" + id + ".npz\"");
    res.set_header("Cache-Control", "no-store");
    res.set_content(bytes, "application/octet-stream");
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
  http.Get(R"(/((?!v1/|v1$)[^?]*))", wrap([this](const Request& req, Response& res) { serve_static(opt.web_dir, req, res); }));
}

}  // namespace rcnav::server
