// The job service in-process: routes, the error shape, persistence, cancel, 429, auth, static
// files, the OpenAPI document. The service runs on a thread on a free loopback port.
#include <fstream>
#include <regex>
#include <set>

#include "rcnav/server/jobs.h"
#include "rcnav/server/store.h"
#include "rcnav/sim/environment.h"
#include "server_fixture.h"

namespace rcnav::server {
namespace {

using testing::TempDir;
using testing::TestServer;
using testing::test_experiment;
using testing::test_options;

// the error body has exactly {"error": {"code", "message", "field"}}
void expect_error(const httplib::Result& r, int status, const std::string& code, const std::string& field) {
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, status) << r->body;
  Json j = Json::parse(r->body);
  ASSERT_TRUE(j.contains("error")) << r->body;
  EXPECT_EQ(j["error"].size(), 3u) << r->body;
  EXPECT_EQ(j["error"].value("code", "?"), code) << r->body;
  EXPECT_EQ(j["error"].value("field", "?"), field) << r->body;
  EXPECT_FALSE(j["error"].value("message", "").empty());
}

TEST(Service, HealthAndMetrics) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  Json h = s.get_json("/healthz");
  EXPECT_EQ(h["status"], "ok");
  auto m = s.client->Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->status, 200);
  for (const char* name : {"rcnav_jobs{state=\"queued\"}", "rcnav_queue_length", "rcnav_job_duration_seconds_bucket",
                           "rcnav_reservoir_steps_per_second"})
    EXPECT_NE(m->body.find(name), std::string::npos) << name;
}

TEST(Service, ExperimentJobMatchesADirectRun) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  Json cfg = test_experiment(3, 5, 11);
  auto r = s.post("/v1/jobs", Json{{"kind", "experiment"}, {"config", cfg}}.dump());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  Json job = Json::parse(r->body);
  std::string id = job["id"];
  EXPECT_EQ(r->get_header_value("Location"), "/v1/jobs/" + id);
  EXPECT_EQ(job["url"], "/v1/jobs/" + id);
  EXPECT_TRUE(job["state"] == "queued" || job["state"] == "running");

  Json done = s.wait_for(id);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_DOUBLE_EQ(done["progress"]["fraction"].get<double>(), 1.0);
  EXPECT_GE(done["timings"]["run_s"].get<double>(), 0.0);
  EXPECT_EQ(done["attempts"], 1);

  // the same experiment run directly, without the service
  ExecutionContext ctx(1);
  exp::RunContext rc;
  rc.ctx = &ctx;
  Json direct = exp::run_experiment(cfg, rc);
  EXPECT_EQ(done["metrics"], direct["metrics"]);
  Json result = s.get_json("/v1/jobs/" + id + "/result");
  EXPECT_EQ(result["metrics"], direct["metrics"]);
  EXPECT_EQ(result["per_run"], direct["per_run"]);
  EXPECT_EQ(result["arrays"], direct["arrays"]);
  EXPECT_EQ(result["job"]["id"], id);

  // the list, with the state filter and paging
  Json list = s.get_json("/v1/jobs?state=succeeded&limit=1");
  EXPECT_EQ(list["total"], 1);
  ASSERT_EQ(list["items"].size(), 1u);
  EXPECT_EQ(list["items"][0]["id"], id);
  EXPECT_EQ(s.get_json("/v1/jobs?state=failed")["total"], 0);
}

TEST(Service, FailedJobReportsTheError) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  std::string id = s.submit({{"kind", "experiment"}, {"config", test_experiment(1, 0, 1, true)}});
  Json j = s.wait_for(id);
  ASSERT_EQ(j["state"], "failed");
  EXPECT_EQ(j["error"]["code"], "invalid_argument");
  EXPECT_EQ(j["error"]["field"], "fail");
  expect_error(s.client->Get(("/v1/jobs/" + id + "/result").c_str()), 410, "not_ready", "id");
}

TEST(Service, BadInputsGetTheRightStatusAndField) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  o.limits.max_body_bytes = 4096;
  o.limits.max_runs = 5;
  TestServer s(o);
  expect_error(s.post("/v1/jobs", "{\"kind\": "), 400, "invalid_argument", "body");
  expect_error(s.post("/v1/jobs", "[1, 2]"), 400, "invalid_argument", "body");
  expect_error(s.post("/v1/jobs", ""), 400, "invalid_argument", "body");
  expect_error(s.post("/v1/jobs", R"({"kind": "experiment", "preset": "x", "bogus": 1})"), 404, "not_found", "preset");
  Json cfg = test_experiment(1, 0);
  expect_error(s.post("/v1/jobs", Json{{"kind", "experiment"}, {"config", cfg}, {"bogus", 1}}.dump()), 400,
               "invalid_argument", "bogus");
  expect_error(s.post("/v1/jobs", R"({"kind": "nope"})"), 400, "invalid_argument", "kind");
  expect_error(s.post("/v1/jobs", R"({"kind": 3})"), 400, "invalid_argument", "kind");
  expect_error(s.post("/v1/jobs", R"({})"), 400, "invalid_argument", "kind");
  // deep nesting is refused while parsing, before the deep value is built (copies recurse per level)
  expect_error(s.post("/v1/jobs", "{\"kind\": \"experiment\", \"config\": {\"x\": " + std::string(1000, '[') +
                                       std::string(1000, ']') + "}}"),
               400, "invalid_argument", "body");
  // brackets inside strings do not count
  expect_error(s.post("/v1/jobs", "{\"kind\": \"" + std::string(3000, '[') + "\"}"), 400, "invalid_argument", "kind");
  expect_error(s.post("/v1/jobs", Json{{"kind", "experiment"}, {"config", cfg}, {"runs", "two"}}.dump()), 400,
               "invalid_argument", "runs");
  Json bad = cfg;
  bad["work_ms"] = -1;
  expect_error(s.post("/v1/jobs", Json{{"kind", "experiment"}, {"config", bad}}.dump()), 400, "invalid_argument",
               "config.work_ms");
  bad = cfg;
  bad["typo"] = 1;
  expect_error(s.post("/v1/jobs", Json{{"kind", "experiment"}, {"config", bad}}.dump()), 400, "invalid_argument",
               "config.typo");
  expect_error(s.post("/v1/jobs", R"({"kind": "experiment", "preset": "../../etc/passwd"})"), 400,
               "invalid_argument", "preset");
  // over the limits
  expect_error(s.post("/v1/jobs", Json{{"kind", "experiment"}, {"config", cfg}, {"runs", 6}}.dump()), 422,
               "limit_exceeded", "runs");
  expect_error(s.post("/v1/jobs", std::string(5000, ' ')), 413, "payload_too_large", "body");
  // ids, routes, methods, queries
  expect_error(s.client->Get("/v1/jobs/job_0000000000000000"), 404, "not_found", "id");
  expect_error(s.client->Get("/v1/jobs/job_0000000000000000/result"), 404, "not_found", "id");
  expect_error(s.client->Delete("/v1/jobs/job_0000000000000000"), 404, "not_found", "id");
  expect_error(s.client->Get("/v1/models/mdl_x"), 404, "not_found", "id");
  expect_error(s.client->Get("/v1/datasets/ds_x"), 404, "not_found", "id");
  expect_error(s.client->Get("/v1/environments/nowhere"), 404, "not_found", "name");
  expect_error(s.client->Get("/v1/experiments/nothing"), 404, "not_found", "name");
  expect_error(s.client->Get("/v1/nothing"), 404, "not_found", "");
  expect_error(s.client->Put("/v1/jobs", "{}", "application/json"), 405, "method_not_allowed", "");
  expect_error(s.client->Get("/v1/jobs?state=finished"), 400, "invalid_argument", "state");
  expect_error(s.client->Get("/v1/jobs?limit=0"), 400, "invalid_argument", "limit");
  expect_error(s.client->Get("/v1/jobs?limit=abc"), 400, "invalid_argument", "limit");
  expect_error(s.client->Get("/v1/jobs?colour=red"), 400, "invalid_argument", "colour");
  // nothing of that was queued, and the server still answers
  EXPECT_EQ(s.get_json("/v1/jobs")["total"], 0);
  EXPECT_EQ(s.get_json("/healthz")["status"], "ok");
}

TEST(Service, CancelRunningAndQueuedJobs) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  std::string running = s.submit({{"kind", "experiment"}, {"config", test_experiment(1, 60000)}});
  std::string queued = s.submit({{"kind", "experiment"}, {"config", test_experiment(1, 10)}});
  s.wait_for(running, "running");
  // the queued one is cancelled at once
  auto r = s.client->Delete(("/v1/jobs/" + queued).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(Json::parse(r->body)["state"], "cancelled");
  // the running one stops at its next step
  r = s.client->Delete(("/v1/jobs/" + running).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  auto t0 = std::chrono::steady_clock::now();
  Json j = s.wait_for(running, "", 10);
  EXPECT_EQ(j["state"], "cancelled");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  expect_error(s.client->Delete(("/v1/jobs/" + running).c_str()), 409, "conflict", "id");
  expect_error(s.client->Get(("/v1/jobs/" + running + "/result").c_str()), 410, "not_ready", "id");
  EXPECT_EQ(s.get_json("/v1/jobs?state=cancelled")["total"], 2);
}

TEST(Service, FullQueueAnswers429WithRetryAfter) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  o.queue_capacity = 2;
  o.retry_after_s = 7;
  TestServer s(o);
  Json body = {{"kind", "experiment"}, {"config", test_experiment(1, 60000)}};
  std::string first = s.submit(body);
  s.wait_for(first, "running");
  std::string a = s.submit(body), b = s.submit(body);
  auto r = s.post("/v1/jobs", body.dump());
  expect_error(r, 429, "queue_full", "");
  EXPECT_EQ(r->get_header_value("Retry-After"), "7");
  // a queued job leaving the queue makes room again
  s.client->Delete(("/v1/jobs/" + a).c_str());
  std::string c = s.submit(body);
  EXPECT_FALSE(c.empty());
  for (const auto& id : {first, b, c}) s.client->Delete(("/v1/jobs/" + id).c_str());
}

TEST(Service, FinishedJobsSurviveARestart) {
  TempDir dir;
  std::string id;
  Json metrics;
  {
    TestServer s(test_options(dir.str()));
    id = s.submit({{"kind", "experiment"}, {"config", test_experiment(2, 1, 5)}});
    Json j = s.wait_for(id);
    ASSERT_EQ(j["state"], "succeeded");
    metrics = j["metrics"];
  }
  TestServer s(test_options(dir.str()));
  Json j = s.get_json("/v1/jobs/" + id);
  EXPECT_EQ(j["state"], "succeeded");
  EXPECT_EQ(j["metrics"], metrics);
  EXPECT_EQ(s.get_json("/v1/jobs/" + id + "/result")["metrics"], metrics);
  EXPECT_EQ(s.get_json("/v1/jobs")["total"], 1);
}

TEST(Service, ShutdownRequeuesARunningJobAndTheNextStartRunsIt) {
  TempDir dir;
  std::string id, waiting;
  {
    TestServer s(test_options(dir.str()));  // grace 0
    id = s.submit({{"kind", "experiment"}, {"config", test_experiment(1, 60000)}});
    waiting = s.submit({{"kind", "experiment"}, {"config", test_experiment(1, 1)}});
    s.wait_for(id, "running");
    s.stop();
    Store store(dir.str());
    EXPECT_EQ(job_state_name(store.get_job(id)->state), std::string("queued"));
    EXPECT_EQ(job_state_name(store.get_job(waiting)->state), std::string("queued"));
    // make the re-run quick: the stored request is what runs again
    JobRecord rec = *store.get_job(id);
    EXPECT_EQ(rec.attempts, 0);  // a graceful stop is not counted as an attempt
  }
  TestServer s(test_options(dir.str()));
  // the long job runs again first; cancel it, then the queued one completes
  s.wait_for(id, "running");
  EXPECT_EQ(s.get_json("/v1/jobs/" + id)["attempts"], 1);
  s.client->Delete(("/v1/jobs/" + id).c_str());
  EXPECT_EQ(s.wait_for(waiting)["state"], "succeeded");
}

TEST(Service, JobFoundRunningAtStartIsRequeuedOrFailed) {
  for (InterruptedPolicy policy : {InterruptedPolicy::kRequeue, InterruptedPolicy::kFail}) {
    TempDir dir;
    JobRecord j;
    j.id = new_id("job");
    j.kind = "experiment";
    j.state = JobState::kRunning;  // as if the process died while running it
    j.request = {{"kind", "experiment"}, {"source", "inline"}, {"config", test_experiment(1, 1)}};
    j.created_at = now_seconds();
    j.started_at = j.created_at;
    j.attempts = 1;
    {
      Store store(dir.str());
      store.insert_job(j);
    }
    ServiceOptions o = test_options(dir.str());
    o.interrupted = policy;
    TestServer s(o);
    Json got = s.wait_for(j.id);
    if (policy == InterruptedPolicy::kRequeue) {
      EXPECT_EQ(got["state"], "succeeded") << got.dump();
      EXPECT_EQ(got["attempts"], 2);
    } else {
      EXPECT_EQ(got["state"], "failed");
      EXPECT_EQ(got["error"]["code"], "interrupted");
    }
  }
}

TEST(Service, BearerTokenOnEveryRouteButHealth) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  o.token = "s3cret";
  TestServer s(o);
  httplib::Client anon("127.0.0.1", s.port);
  auto r = anon.Get("/healthz");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  for (const char* path : {"/v1/jobs", "/v1/openapi.json", "/metrics", "/v1/environments", "/v1/models"})
    expect_error(anon.Get(path), 401, "unauthorized", "");
  httplib::Client wrong("127.0.0.1", s.port);
  wrong.set_bearer_token_auth("s3cres");
  expect_error(wrong.Get("/v1/jobs"), 401, "unauthorized", "");
  EXPECT_EQ(s.get_json("/v1/jobs")["total"], 0);  // the fixture's client sends the token
}

TEST(Service, StaticFilesStayInsideTheWebFolder) {
  TempDir dir, web;
  std::filesystem::create_directories(web.path / "sub");
  std::filesystem::create_directories(web.path / "node_modules" / "plotly.js-dist-min");
  std::ofstream(web.path / "index.html") << "<html>page</html>";
  std::ofstream(web.path / "sub" / "app.js") << "let x = 1;";
  std::ofstream(web.path / "node_modules" / "plotly.js-dist-min" / "plotly.min.js") << "/*plotly*/";
  std::ofstream(web.path / "node_modules" / "plotly.js-dist-min" / "package.json") << R"({"name": "plotly.js-dist-min", "version": "9.8.7"})";
  std::ofstream(web.path / "node_modules" / "secret.js") << "no";
  std::ofstream(dir.path / "outside.txt") << "outside";
  std::filesystem::create_symlink(dir.path / "outside.txt", web.path / "link.txt");
  ServiceOptions o = test_options((dir.path / "data").string());
  o.web_dir = web.str();
  TestServer s(o);
  auto r = s.client->Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "<html>page</html>");
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/html", 0), 0u);
  r = s.client->Get("/sub/app.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, "let x = 1;");
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/javascript", 0), 0u);
  EXPECT_EQ(r->get_header_value("Cache-Control"), "no-store");
  r = s.client->Get("/vendor/plotly.min.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, "/*plotly*/");
  EXPECT_EQ(r->get_header_value("Cache-Control"), "no-store");
  // the versioned URL of the installed version: the same file, cacheable for good (one header)
  r = s.client->Get("/vendor/plotly-9.8.7.min.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "/*plotly*/");
  EXPECT_EQ(r->get_header_value_count("Cache-Control"), 1u);
  EXPECT_EQ(r->get_header_value("Cache-Control"), "public, max-age=31536000, immutable");
  for (const char* p : {"/vendor/plotly-9.8.6.min.js", "/vendor/plotly-.min.js", "/vendor/plotly-9.8.7.js"}) {
    auto x = s.client->Get(p);
    ASSERT_TRUE(x) << p;
    EXPECT_EQ(x->status, 404) << p;
  }
  for (const char* p : {"/../outside.txt", "/%2e%2e/outside.txt", "/sub/../../outside.txt", "/link.txt",
                        "/node_modules/secret.js", "/missing.html", "/.hidden"}) {
    auto x = s.client->Get(p);
    ASSERT_TRUE(x) << p;
    EXPECT_NE(x->status, 200) << p << " served " << x->body;
    EXPECT_EQ(x->body.find("outside"), std::string::npos) << p;
  }
}

TEST(Service, ResourceRoutesListTheBundledFiles) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  Json envs = s.get_json("/v1/environments");
  auto names = sim::bundled_environments();
  ASSERT_EQ(envs["items"].size(), names.size());
  if (!names.empty()) {
    Json e = s.get_json("/v1/environments/" + names[0]);
    EXPECT_EQ(e["name"], names[0]);
    EXPECT_TRUE(e["walls"].is_array());
    EXPECT_GT(e["walls"].size(), 0u);
  }
  Json exps = s.get_json("/v1/experiments");
  EXPECT_TRUE(exps["items"].is_array());
  for (const auto& it : exps["items"]) {
    Json one = s.get_json("/v1/experiments/" + it["name"].get<std::string>());
    EXPECT_EQ(one["config"]["name"], it["name"]);
  }
  EXPECT_EQ(s.get_json("/v1/datasets")["total"], 0);
  EXPECT_EQ(s.get_json("/v1/models")["total"], 0);
}

// Every route the service has (kept by hand here, independently of the document).
const std::vector<std::pair<std::string, std::string>> kRoutes = {
    {"get", "/healthz"},          {"get", "/metrics"},          {"get", "/v1/openapi.json"},
    {"post", "/v1/jobs"},         {"get", "/v1/jobs"},          {"get", "/v1/jobs/{id}"},
    {"delete", "/v1/jobs/{id}"},  {"get", "/v1/jobs/{id}/result"}, {"get", "/v1/jobs/{id}/partial"},
    {"get", "/v1/environments"},  {"get", "/v1/environments/{id}"},
    {"get", "/v1/experiments"},   {"get", "/v1/experiments/{id}"},
    {"get", "/v1/datasets"},      {"get", "/v1/datasets/{id}"},
    {"post", "/v1/datasets"},     {"delete", "/v1/datasets/{id}"},  {"post", "/v1/datasets/tasks"},
    {"get", "/v1/datasets/{id}/download"}, {"get", "/v1/models/{id}/download"},
    {"get", "/v1/models"},        {"get", "/v1/models/{id}"},
};

TEST(Service, OpenApiDocumentListsEveryRoute) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  Json doc = s.get_json("/v1/openapi.json");
  EXPECT_EQ(doc["openapi"].get<std::string>().rfind("3.", 0), 0u);
  std::set<std::pair<std::string, std::string>> documented;
  for (const auto& [path, ops] : doc["paths"].items())
    for (const auto& [method, op] : ops.items()) {
      documented.insert({method, path});
      EXPECT_TRUE(op.contains("responses")) << method << " " << path;
      // every $ref resolves
      std::string text = op.dump();
      std::regex re("#/components/schemas/([A-Za-z]+)");
      for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
        EXPECT_TRUE(doc["components"]["schemas"].contains((*it)[1].str())) << (*it)[1].str();
    }
  // every $ref anywhere in the document resolves, and each job kind has its request schema
  {
    std::string text = doc.dump();
    std::regex re("#/components/schemas/([A-Za-z]+)");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
      EXPECT_TRUE(doc["components"]["schemas"].contains((*it)[1].str())) << (*it)[1].str();
    for (const std::string& kind : job_kind_names())
      EXPECT_TRUE(doc["components"]["schemas"]["JobRequest"]["discriminator"]["mapping"].contains(kind)) << kind;
  }
  std::set<std::pair<std::string, std::string>> expected(kRoutes.begin(), kRoutes.end());
  EXPECT_EQ(documented, expected);
  // and the server routes every documented operation (not "no route" 404, not 405)
  for (const auto& [method, path] : documented) {
    std::string p = std::regex_replace(path, std::regex("\\{id\\}"), "x");
    httplib::Result r = method == "get"      ? s.client->Get(p.c_str())
                        : method == "delete" ? s.client->Delete(p.c_str())
                                             : s.client->Post(p.c_str(), "{}", "application/json");
    ASSERT_TRUE(r) << method << " " << p;
    EXPECT_NE(r->status, 405) << method << " " << p;
    Json body = Json::parse(r->body, nullptr, false);
    if (r->status == 404) {
      EXPECT_FALSE(body.is_discarded());
      EXPECT_EQ(body["error"]["message"].get<std::string>().rfind("no route", 0), std::string::npos)
          << method << " " << p;
    }
  }
}

}  // namespace
}  // namespace rcnav::server
