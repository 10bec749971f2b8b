// Test helpers: an in-process job service on a free loopback port, a client, and a tiny
// experiment kind ("server_test") whose work is slow, cancellable and checkable.
#pragma once

#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "rcnav/core/rng.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/server/service.h"

namespace rcnav::server::testing {

// A fresh temporary folder, removed at the end.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() / ("rcnav_server_test_" + std::to_string(::getpid()) + "_" +
                                                     std::to_string(counter()++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::string str() const { return path.string(); }
};

inline ServiceOptions test_options(const std::string& data_dir) {
  ServiceOptions o;
  o.host = "127.0.0.1";
  o.port = 0;
  o.data_dir = data_dir;
  o.workers = 1;
  o.job_threads = 1;
  o.http_threads = 4;
  o.queue_capacity = 8;
  o.shutdown_grace_s = 0;
  o.log_requests = false;
  o.log_jobs = false;
  return o;
}

// The service running on a thread, and a client talking to it.
struct TestServer {
  std::unique_ptr<Service> service;
  std::unique_ptr<httplib::Client> client;
  int port = 0;

  explicit TestServer(const ServiceOptions& o) {
    service = std::make_unique<Service>(o);
    port = service->start();
    client = std::make_unique<httplib::Client>("127.0.0.1", port);
    client->set_read_timeout(20, 0);
    if (!o.token.empty()) client->set_bearer_token_auth(o.token.c_str());
  }
  ~TestServer() { stop(); }
  void stop() {
    client.reset();
    if (service) service->stop();
    service.reset();
  }

  Json get_json(const std::string& path, int expect_status = 200) {
    auto r = client->Get(path.c_str());
    EXPECT_TRUE(r) << path;
    if (!r) return Json();
    EXPECT_EQ(r->status, expect_status) << path << ": " << r->body;
    return Json::parse(r->body);
  }
  httplib::Result post(const std::string& path, const std::string& body) {
    return client->Post(path.c_str(), body, "application/json");
  }
  // submits and returns the job id (expects 202)
  std::string submit(const Json& body) {
    auto r = post("/v1/jobs", body.dump());
    EXPECT_TRUE(r);
    if (!r) return "";
    EXPECT_EQ(r->status, 202) << r->body;
    return Json::parse(r->body).value("id", "");
  }
  // polls until the job is in `state` (or any terminal state when state is empty); returns it
  Json wait_for(const std::string& id, const std::string& state = "", double timeout_s = 30) {
    auto t0 = std::chrono::steady_clock::now();
    Json j;
    for (;;) {
      j = get_json("/v1/jobs/" + id);
      std::string s = j.value("state", "");
      bool terminal = s == "succeeded" || s == "failed" || s == "cancelled";
      if (state.empty() ? terminal : s == state) return j;
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
        ADD_FAILURE() << "job " << id << " did not reach '" << state << "': " << j.dump();
        return j;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
};

// An experiment config of the test kind: `work_ms` of cancellable work per run.
inline Json test_experiment(int runs, int work_ms, std::uint64_t seed = 7, bool fail = false) {
  return {{"name", "server-test"}, {"kind", "server_test"}, {"seed", seed},
          {"runs", runs},          {"work_ms", work_ms},     {"fail", fail}};
}


// The "server_test" kind: per run, `work_ms` of sleeping in 1 ms slices (polling the cancel flag,
// reporting progress), then the mean of 1000 uniform draws keyed by (seed, run). "fail": true
// makes it throw an Error naming "fail".
struct TestKindConfig {
  std::uint64_t seed = 1;
  int runs = 1;
  int work_ms = 0;
  bool fail = false;
  static TestKindConfig parse(JsonReader& r, const exp::Experiment& e) {
    TestKindConfig c;
    c.seed = e.seed;
    c.runs = e.runs;
    c.work_ms = r.get_or<int>("work_ms", 0);
    if (c.work_ms < 0) throw Error("work_ms", "must be >= 0");
    c.fail = r.get_or<bool>("fail", false);
    return c;
  }
  Json to_json() const { return {{"work_ms", work_ms}, {"fail", fail}}; }
  Cost cost(const exp::Experiment&) const {
    Cost c;
    c.add_work("work_ms", runs * 1000.0 * 2);
    return c;
  }
  bool operator==(const TestKindConfig&) const = default;
};

inline exp::KindOutput run_test_kind(const exp::Experiment&, const TestKindConfig& c, const exp::RunContext& rc) {
  exp::KindOutput out;
  const int runs = c.runs, ms = c.work_ms;
  if (c.fail) throw Error("fail", "asked to fail");
  std::vector<double> means;
  for (int r = 0; r < runs; ++r) {
    for (int t = 0; t < ms; ++t) {
      rc.check_cancel();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      rc.report("work", (r + double(t) / std::max(1, ms)) / runs);
    }
    RngStream s(make_key(c.seed, 99, static_cast<std::uint64_t>(r)));
    double m = 0;
    for (int i = 0; i < 1000; ++i) m += s.uniform();
    means.push_back(m / 1000);
    out.per_run.push_back({{"run", r}, {"mean", m / 1000}});
  }
  out.metrics["mean"] = exp::summary(means);
  out.arrays["curve"] = {{"x", std::vector<double>{0, 1, 2}}, {"y", means}};
  return out;
}

inline exp::ExperimentKind make_test_kind() {
  return exp::typed_kind<TestKindConfig>("server_test", "a slow, cancellable test kind", run_test_kind);
}
inline exp::KindRegistrar test_kind_registrar{make_test_kind()};

}  // namespace rcnav::server::testing
