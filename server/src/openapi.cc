// The OpenAPI 3.0 document of the job service (GET /v1/openapi.json). A test requests every path
// listed here and checks that the server routes it, and that every route is listed.
#include <cctype>

#include "rcnav/server/job_kinds.h"
#include "rcnav/server/service.h"

namespace rcnav::server {

namespace {

Json ref(const std::string& name) { return {{"$ref", "#/components/schemas/" + name}}; }

Json json_response(const std::string& description, const Json& schema) {
  return {{"description", description}, {"content", {{"application/json", {{"schema", schema}}}}}};
}

Json error_response(const std::string& description) { return json_response(description, ref("Error")); }

Json path_param(const std::string& name, const std::string& description) {
  return {{"name", name}, {"in", "path"}, {"required", true}, {"description", description},
          {"schema", {{"type", "string"}}}};
}

Json query_param(const std::string& name, const std::string& type, const std::string& description) {
  return {{"name", name}, {"in", "query"}, {"required", false}, {"description", description},
          {"schema", {{"type", type}}}};
}

Json op(const std::string& summary, Json responses, Json params = Json::array()) {
  Json o = {{"summary", summary}, {"responses", std::move(responses)}};
  if (!params.empty()) o["parameters"] = std::move(params);
  return o;
}

Json list_of(const std::string& item) {
  return {{"type", "object"},
          {"properties",
           {{"items", {{"type", "array"}, {"items", ref(item)}}},
            {"total", {{"type", "integer"}}},
            {"limit", {{"type", "integer"}}},
            {"offset", {{"type", "integer"}}},
            {"next_offset", {{"type", "integer"}, {"nullable", true}}}}}};
}

}  // namespace

// One piece: the document is written top to bottom in the order it is read (paths, then the
// schemas they refer to); splitting it would scatter one literal over several functions.
Json openapi_document() {
  const Json paging = Json::array({query_param("limit", "integer", "page size (1 ... limits.max_list, default 50)"),
                                   query_param("offset", "integer", "items to skip (default 0)")});
  Json job_params = Json::array({path_param("id", "job id")});
  Json paths = Json::object();

  paths["/healthz"]["get"] = op("Liveness; never needs the token. status is \"degraded\" (still 200) while the store cannot take "
         "writes or the disk is below --min-free-disk; storage says why",
         {{"200", json_response("alive", {{"type", "object"}})}});
  paths["/metrics"]["get"] =
      op("Prometheus metrics: jobs by state, queue length, job durations, reservoir steps per second",
         {{"200", {{"description", "text exposition format"}, {"content", {{"text/plain", {{"schema", {{"type", "string"}}}}}}}}},
          {"401", error_response("token required")}});
  paths["/v1/openapi.json"]["get"] = op("This document", {{"200", json_response("OpenAPI 3 document", {{"type", "object"}})}});

  std::string kinds;
  for (const auto& n : job_kind_names()) kinds += (kinds.empty() ? "" : ", ") + n;
  Json submit = op("Submit a job (" + kinds + ")",
                   {{"202", json_response("accepted; Location: /v1/jobs/{id}", ref("Job"))},
                    {"400", error_response("malformed JSON, invalid UTF-8, a duplicate key, unknown field, wrong "
                                           "type or value")},
                    {"403", error_response("a foreign Host or Origin (see --allow-host, --allow-origin)")},
                    {"404", error_response("an id or name in the request does not exist")},
                    {"411", error_response("no Content-Length (and not chunked)")},
                    {"413", error_response("body too large (while streaming, for a chunked body)")},
                    {"415", error_response("the body is not sent as application/json")},
                    {"422", error_response("over a resource limit: a size field, or the estimated work or memory "
                                           "(the field that dominates); or a request the target cannot carry out "
                                           "(unprocessable: dreaming a model without output feedback)")},
                    {"429", error_response("queue full; see Retry-After")},
                    {"503", error_response("shutting down; see Retry-After")},
                    {"507", error_response("the data directory's device is (nearly) full; see Retry-After")}});
  submit["requestBody"] = {{"required", true}, {"content", {{"application/json", {{"schema", ref("JobRequest")}}}}}};
  paths["/v1/jobs"]["post"] = submit;
  Json list_params = paging;
  list_params.push_back(query_param("state", "string", "queued | running | succeeded | failed | cancelled"));
  paths["/v1/jobs"]["get"] = op("List jobs, newest first", {{"200", json_response("a page of jobs", list_of("Job"))},
                                                           {"400", error_response("bad query parameter")}},
                                list_params);
  paths["/v1/jobs/{id}"]["get"] =
      op("State, progress, timings, metrics, error of a job",
         {{"200", json_response("the job", ref("Job"))}, {"404", error_response("unknown id")}}, job_params);
  paths["/v1/jobs/{id}"]["delete"] =
      op("Cancel a job (a running job stops at its next step)",
         {{"200", json_response("cancelled", ref("Job"))},
          {"202", json_response("cancel requested; the running job stops at its next step", ref("Job"))},
          {"404", error_response("unknown id")},
          {"409", error_response("the job already finished")}},
         job_params);
  paths["/v1/jobs/{id}/result"]["get"] =
      op("The full result document of a succeeded job (metrics and arrays for plots)",
         {{"200", json_response("result", {{"type", "object"}})},
          {"404", error_response("unknown id")},
          {"409", error_response("not finished yet")},
          {"410", error_response("failed or cancelled: there is no result")}},
         job_params);
  paths["/v1/jobs/{id}/partial"]["get"] =
      op("A running job's result so far: a sweep's leaderboard of the trials done, updated after each batch",
         {{"200", json_response("the partial result ({\"partial\": true, \"trials_done\", \"trials\", \"leaderboard\"})",
                                {{"type", "object"}})},
          {"404", error_response("unknown id, or the job is not running or has published nothing yet")}},
         job_params);

  auto resource = [&](const std::string& name, const std::string& item, const std::string& what, bool paged) {
    paths["/v1/" + name]["get"] = op("List " + what, {{"200", json_response("a page", list_of(item))}},
                                     paged ? paging : Json::array());
    paths["/v1/" + name + "/{id}"]["get"] =
        op("One of the " + what, {{"200", json_response("found", ref(item))}, {"404", error_response("unknown")}},
           Json::array({path_param("id", "id or name")}));
  };
  resource("environments", "Environment", "bundled environments (geometry for plots)", false);
  resource("experiments", "Experiment", "bundled experiment presets", false);
  resource("datasets", "Artifact", "stored datasets", true);
  resource("models", "Artifact", "stored models", true);
  Json upload = op("Import a dataset file (the body: CSV with a header, .npy or .npz; content-addressed: the same "
                   "table and roles give the same id, 200 instead of 201)",
                   {{"201", json_response("stored", ref("Artifact"))},
                    {"200", json_response("already stored under this id", ref("Artifact"))},
                    {"400", error_response("a malformed file (field body: the line, column or byte) or query")},
                    {"413", error_response("over --max-dataset-bytes")},
                    {"415", error_response("text/plain or a form type: send text/csv or application/octet-stream")},
                    {"507", error_response("the data directory's device is full")}},
                   Json::array({query_param("format", "string", "csv | npy | npz (default: from the first bytes)"),
                                query_param("columns", "string", "comma-separated names of a .npy's columns"),
                                query_param("inputs", "string", "comma-separated input columns (the train job's default)"),
                                query_param("outputs", "string", "comma-separated output columns (the train job's default)"),
                                query_param("sequence", "string", "a column of sequence / episode ids"),
                                query_param("name", "string", "a label")}));
  upload["requestBody"] = {{"required", true},
                           {"content", {{"text/csv", {{"schema", {{"type", "string"}}}}},
                                        {"application/octet-stream", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}}}};
  paths["/v1/datasets"]["post"] = upload;
  Json task = op("Generate a standard task (mackey_glass, lorenz63, narma, memory_capacity, sine) from a seed and store "
                 "it as a table dataset with its roles and usual metrics (content-addressed: 200 when already stored)",
                 {{"201", json_response("stored", ref("Artifact"))},
                  {"200", json_response("already stored under this id", ref("Artifact"))},
                  {"400", error_response("a bad spec, naming the field")},
                  {"422", error_response("over a limit (length, sample_every x length)")}});
  task["requestBody"] = {{"required", true},
                         {"content", {{"application/json",
                                       {{"schema", {{"type", "object"}, {"required", {"task"}},
                                                    {"properties", {{"task", {{"type", "string"}, {"enum", {"mackey_glass", "lorenz63", "narma", "memory_capacity", "sine"}}}},
                                                                    {"length", {{"type", "integer"}}}, {"seed", {{"type", "integer"}}},
                                                                    {"sample_every", {{"type", "integer"}}}, {"transient", {{"type", "integer"}}},
                                                                    {"order", {{"type", "integer"}}}, {"max_delay", {{"type", "integer"}}},
                                                                    {"period", {{"type", "number"}}}}}}}}}}}};
  paths["/v1/datasets/tasks"]["post"] = task;
  paths["/v1/datasets/{id}"]["delete"] =
      op("Delete a dataset (its file and row)", {{"200", json_response("deleted", {{"type", "object"}})},
                                                 {"404", error_response("unknown id")},
                                                 {"409", error_response("a queued or running job uses it")}},
         Json::array({path_param("id", "dataset id")}));
  paths["/v1/models/{id}/download"]["get"] =
      op("The model as one .npz numpy reads: its arrays (w_res_data / w_res_indices / w_res_indptr, the CSR "
         "reservoir; w_in, w_fb, bias, w_out) and meta (uint8 JSON: the model file and the stored meta: channels, "
         "columns, pose box, readout options)",
         {{"200", {{"description", "the file"}, {"content", {{"application/octet-stream", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}}}}},
          {"404", error_response("unknown id")}},
         Json::array({path_param("id", "model id")}));
  paths["/v1/datasets/{id}/download"]["get"] =
      op("The stored dataset as an .npz (np.load reads it: a table's values and meta, or a robot run's channels)",
         {{"200", {{"description", "the file"}, {"content", {{"application/octet-stream", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}}}}},
          {"404", error_response("unknown id")}},
         Json::array({path_param("id", "dataset id")}));

  Json schemas = Json::object();
  schemas["Error"] = {{"type", "object"},
                      {"required", {"error"}},
                      {"properties",
                       {{"error",
                         {{"type", "object"},
                          {"required", {"code", "message", "field"}},
                          {"properties",
                           {{"code", {{"type", "string"}}},
                            {"message", {{"type", "string"}}},
                            {"field", {{"type", "string"}, {"description", "path of the offending field, '' if none"}}}}}}}}}};
  // one schema per job kind, from the registry (job_kinds.h); unknown fields are rejected by the
  // server (additionalProperties false)
  Json one_of = Json::array(), mapping = Json::object();
  for (const JobKind& k : job_kinds()) {
    Json props = k.schema();
    props["kind"] = {{"type", "string"}, {"enum", {k.name}}};
    std::vector<std::string> required = k.required;
    required.insert(required.begin(), "kind");
    std::string name = k.name + "Request";  // "SimulateRequest"
    name[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(name[0])));
    schemas[name] = {{"type", "object"},
                     {"description", k.summary},
                     {"required", required},
                     {"properties", props},
                     {"additionalProperties", false}};
    one_of.push_back(ref(name));
    mapping[k.name] = "#/components/schemas/" + name;
  }
  schemas["JobRequest"] = {{"description", "a job of one kind; see docs/server.md for the defaults"},
                           {"oneOf", one_of},
                           {"discriminator", {{"propertyName", "kind"}, {"mapping", mapping}}}};
  schemas["Job"] = {
      {"type", "object"},
      {"properties",
       {{"id", {{"type", "string"}}},
        {"kind", {{"type", "string"}}},
        {"subject", {{"type", "string"}, {"description", "what the job ran on: the preset, or the environment, the inline experiment's name, the model and the dataset"}}},
        {"state", {{"type", "string"}, {"enum", {"queued", "running", "succeeded", "failed", "cancelled"}}}},
        {"url", {{"type", "string"}}},
        {"result_url", {{"type", "string"}}},
        {"attempts", {{"type", "integer"}}},
        {"progress", {{"type", "object"}, {"properties", {{"stage", {{"type", "string"}}}, {"fraction", {{"type", "number"}}}}}}},
        {"timings", {{"type", "object"}}},
        {"metrics", {{"type", "object"}, {"nullable", true}}},
        {"error", {{"allOf", Json::array({ref("Error")})}, {"nullable", true}}},
        {"estimate",
         {{"type", "object"},
          {"nullable", true},
          {"description", "estimated work and peak memory (rcnav::Cost) the job was admitted with"}}},
        {"request", {{"type", "object"}}}}}};
  schemas["Environment"] = {{"type", "object"}, {"description", "bounds, walls, objects, locations, protocol"}};
  schemas["Experiment"] = {{"type", "object"}, {"description", "name and the experiment configuration"}};
  schemas["Artifact"] = {{"type", "object"},
                         {"properties",
                          {{"id", {{"type", "string"}}},
                           {"url", {{"type", "string"}}},
                           {"job_id", {{"type", "string"}}},
                           {"created_at", {{"type", "number"}}},
                           {"meta", {{"type", "object"}}}}}};

  return {{"openapi", "3.0.3"},
          {"info", {{"title", "rcnav job service"}, {"version", RCNAV_VERSION},
                    {"description", "Reservoir computing for robot navigation: submit simulate, train, evaluate, "
                                    "dream and experiment jobs and read their results."}}},
          {"servers", Json::array({{{"url", "/"}}})},
          {"components",
           {{"schemas", schemas},
            {"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}},
          {"security", Json::array({{{"bearer", Json::array()}}})},
          {"paths", paths}};
}

}  // namespace rcnav::server
