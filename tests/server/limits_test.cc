// The limits of every request (docs/server.md, "Limits"): each size field is bounded when the
// request is parsed, before anything is allocated from it, and a request over a bound is
// Error(kLimit) (HTTP 422 limit_exceeded) naming the field — whether the engine's hard cap or the
// server's configured limit refused it; an experiment's estimate counts every field that
// multiplies its work; the memory estimates are at least the peaks measured on the service.
#include <gtest/gtest.h>

#include <chrono>

#include "peak_rss.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/server/job_configs.h"
#include "server_fixture.h"

namespace rcnav::server {
namespace {

using testing::TempDir;

struct Limited : ::testing::Test {
  TempDir dir;
  Store store{dir.str()};
  Limits limits;
  JobContext ctx{limits, store};

  void SetUp() override {
    store.insert_artifact("datasets", {"ds_e1", "job_1", 1, {{"steps", 5000}, {"environment", "e1"}}});
    store.insert_artifact("datasets", {"ds_big", "job_2", 2, {{"steps", 1'000'000}, {"environment", "e1"}}});
  }

  // prepare_job (parse, limits, cost) must throw Error(code) naming `field`
  void expect_error(const Json& body, const std::string& field, ErrorCode code = ErrorCode::kLimit,
                    const std::string& message_part = "") {
    try {
      prepare_job(body, limits, store);
      ADD_FAILURE() << "accepted: " << body.dump().substr(0, 400);
    } catch (const Error& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_EQ(e.code(), code) << e.what();
      if (!message_part.empty()) {
        EXPECT_NE(e.message().find(message_part), std::string::npos) << e.message();
      }
    }
  }
  static Json preset(const std::string& name, int runs = 1) {
    Json j = exp::load_experiment(name);
    j["runs"] = runs;
    return j;
  }
  static Json inline_job(const Json& config) { return {{"kind", "experiment"}, {"config", config}}; }
};

// ---- sizes that multiply an experiment's work

TEST_F(Limited, TmazeSensitivityRunsAndVariantsAreBounded) {
  Json c = preset("tmaze_e1");
  c["sensitivity"]["runs"] = 1'000'000'000;  // was clamped to runs silently
  expect_error(inline_job(c), "config.sensitivity.runs");
  c = preset("tmaze_e1");
  c["sensitivity"]["environments"] = std::vector<std::string>(21, "e1_short");
  expect_error(inline_job(c), "config.sensitivity.environments");
  c = preset("tmaze_e1");  // 17 stem lengths + the preset's 4 other points: over 20 together
  c["sensitivity"]["stem_lengths"] = std::vector<double>(17, 1000.0);
  expect_error(inline_job(c), "config.sensitivity");
  // within the caps the variants are part of the estimate, charged to the sensitivity fields
  c = preset("tmaze_e1", 20);
  c["closed_loop"]["enabled"] = false;
  c["readout"]["cv"] = nullptr;  // (with a grid its candidates, in every protocol, dominate)
  c["sensitivity"] = Json{{"runs", 20}, {"environments", std::vector<std::string>(20, "e1_short")}};
  const Cost k = prepare_job(inline_job(c), Limits{.max_job_work = 1e30, .max_job_memory = 1e30}, store).estimate;
  EXPECT_EQ(k.dominant_work_field(), "config.sensitivity.runs");
  limits.max_job_work = k.work / 2;
  expect_error(inline_job(c), "config.sensitivity.runs", ErrorCode::kLimit, "--max-job-work");
}

TEST_F(Limited, AHugeLambdaCountIsRefusedBeforeTheGridIsBuilt) {
  Json c = preset("localisation_e4");
  c["readout"]["cv"]["lambda_count"] = 1'000'000'000;  // 8 GB of grid
  const auto t0 = std::chrono::steady_clock::now();
  const double growth = rcnav::testing_rss::child_peak_growth([&] {
    try {
      prepare_job(inline_job(c), limits, store);
    } catch (const Error&) {
    }
  });
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
  EXPECT_GE(growth, 0.0);
  EXPECT_LT(growth, 100e6);
  expect_error(inline_job(c), "config.readout.cv.lambda_count");
  // the server's own limit (100) and the engine's hard cap (1000) for a list as for a count
  c["readout"]["cv"]["lambda_count"] = 101;
  expect_error(inline_job(c), "config.readout.cv.lambda_count", ErrorCode::kLimit, "server's limit");
  c["readout"]["cv"].erase("lambda_count");
  c["readout"]["cv"].erase("lambda_min");
  c["readout"]["cv"].erase("lambda_max");
  c["readout"]["cv"]["lambdas"] = std::vector<double>(1001, 1.0);
  expect_error(inline_job(c), "config.readout.cv.lambdas");
  // a train job's readout block is read by the same reader
  expect_error({{"kind", "train"}, {"dataset", "ds_e1"}, {"readout", {{"cv", {{"lambda_count", 1'000'000'000}}}}}},
               "readout.cv.lambda_count");
  // the faulty-sensor kind's readout (in its localisation base) is checked too
  Json f = preset("faulty_sensors_e5");
  f["readout"]["cv"]["lambda_count"] = 101;
  expect_error(inline_job(f), "config.readout.cv.lambda_count", ErrorCode::kLimit, "server's limit");
}

TEST_F(Limited, ExperimentStepsAreCheckedAgainstMaxSteps) {
  Json c = preset("localisation_e4");
  c["simulation"]["steps"] = 2'000'000;  // within the engine's cap, over --max-steps
  expect_error(inline_job(c), "config.simulation.steps", ErrorCode::kLimit, "server's limit");
  c["simulation"]["steps"] = 60'000'000;  // over the engine's cap: was a 400
  expect_error(inline_job(c), "config.simulation.steps");
  Json t = preset("tmaze_e1");
  t["simulation"]["episodes"] = 10001;
  expect_error(inline_job(t), "config.simulation.episodes");
}

TEST_F(Limited, ResampleFactorsAndFilterAreBounded) {
  Json c = preset("localisation_e4");
  c["preprocessing"]["resample"]["q"] = 100001;
  expect_error(inline_job(c), "config.preprocessing.resample.q");
  c["preprocessing"]["resample"]["q"] = 99991;  // a prime: 2·1000·99991 taps
  c["preprocessing"]["resample"]["half_length_factor"] = 1000;
  expect_error(inline_job(c), "config.preprocessing.resample.q", ErrorCode::kLimit, "2^25 taps");
  // the filter is part of the estimate's memory
  Json d = preset("localisation_e4");
  Json e = d;
  e["preprocessing"]["resample"]["half_length_factor"] = 100;
  const Limits open{.max_job_work = 1e30, .max_job_memory = 1e30};
  EXPECT_GT(prepare_job(inline_job(e), open, store).estimate.bytes_by_field.at("config.preprocessing.resample.q"),
            2 * 100 * 30 * 8.0);
}

TEST_F(Limited, MapAndPathSizesAreBounded) {
  Json m = preset("map_e4");
  m["map"] = {{"coverage_step", 1e-9}};  // 1e12 wall samples
  expect_error(inline_job(m), "config.map.coverage_step");
  m = preset("map_e4");
  m["inputs"] = std::vector<std::string>(65, m["inputs"][0].get<std::string>());
  expect_error(inline_job(m), "config.inputs");
  Json p = preset("path_e4");
  p["dream"]["windows"] = std::vector<int>(101, 200);
  expect_error(inline_job(p), "config.dream.windows");
  p = preset("path_e4");
  p["dream"]["steps"] = 1'000'001;
  expect_error(inline_job(p), "config.dream.steps");
}

// ---- the four sizes that answered 400 over their engine caps, now 422 like every limit

TEST_F(Limited, SizesOverTheEngineCapsAreLimitsNotInvalidArguments) {
  Json c = preset("localisation_e4");
  c["runs"] = 1001;
  expect_error(inline_job(c), "config.runs");
  expect_error({{"kind", "experiment"}, {"config", preset("localisation_e4")}, {"runs", 1001}}, "runs");
  expect_error({{"kind", "train"}, {"dataset", "ds_e1"}, {"reservoir", {{"size", 20001}}}}, "reservoir.size");
  expect_error(
      {{"kind", "train"}, {"dataset", "ds_e1"}, {"readout", {{"free_run_training", {{"rounds", 1001}}}}}},
      "readout.free_run_training.rounds");
  c = preset("localisation_e4");
  c["reservoir"]["size"] = 20001;
  expect_error(inline_job(c), "config.reservoir.size");
  // below a minimum is still an invalid argument
  expect_error({{"kind", "train"}, {"dataset", "ds_e1"}, {"reservoir", {{"size", 0}}}}, "reservoir.size",
               ErrorCode::kInvalidArgument);
  c["reservoir"]["size"] = 400;
  c["readout"]["cv"]["lambda_count"] = 0;
  expect_error(inline_job(c), "config.readout.cv.lambda_count", ErrorCode::kInvalidArgument);
}

TEST_F(Limited, OverLimitRequestsAnswer422OverHttp) {
  TempDir d;
  testing::TestServer s(testing::test_options(d.str()));
  auto expect_422 = [&](const Json& body, const std::string& field) {
    auto r = s.post("/v1/jobs", body.dump());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
    Json j = Json::parse(r->body);
    EXPECT_EQ(j["error"].value("code", ""), "limit_exceeded") << r->body;
    EXPECT_EQ(j["error"].value("field", ""), field) << r->body;
  };
  Json c = preset("localisation_e4");
  c["runs"] = 1001;
  expect_422(inline_job(c), "config.runs");
  c = preset("localisation_e4");
  c["reservoir"]["size"] = 20001;
  expect_422(inline_job(c), "config.reservoir.size");
  c = preset("localisation_e4");
  c["readout"]["free_run_training"] = {{"rounds", 1001}};
  expect_422(inline_job(c), "config.readout.free_run_training.rounds");
  c = preset("localisation_e4");
  c["simulation"]["steps"] = 60'000'000;
  expect_422(inline_job(c), "config.simulation.steps");
  c = preset("localisation_e4");
  c["readout"]["cv"]["lambda_count"] = 1'000'000'000;
  expect_422(inline_job(c), "config.readout.cv.lambda_count");
  Json t = preset("tmaze_e1");
  t["sensitivity"]["runs"] = 1'000'000'000;
  expect_422(inline_job(t), "config.sensitivity.runs");
  expect_422({{"kind", "simulate"}, {"environment", "e1"}, {"steps", 1'000'001}}, "steps");
}

// ---- memory estimates against the peaks measured on the service (docs/server.md, "Limits")

TEST_F(Limited, SimulateEstimatesAtLeastTheMeasuredPeaks) {
  struct Run {
    int robots;
    std::int64_t steps;
    double measured_mb;
  };
  for (const Run& m : {Run{1, 400'000, 774}, Run{1, 524'300, 982}, Run{1, 1'000'000, 1799}, Run{2, 1'000'000, 2328},
                       Run{4, 250'000, 875}, Run{8, 131'100, 975}}) {
    const Cost c = SimulateJob::from_json(
                       {{"kind", "simulate"}, {"environment", "e1"}, {"robots", m.robots}, {"steps", m.steps}}, ctx)
                       .cost();
    EXPECT_GE(c.peak_bytes, m.measured_mb * 1e6) << m.robots << " x " << m.steps;
    EXPECT_LE(c.peak_bytes, 1.5 * m.measured_mb * 1e6) << m.robots << " x " << m.steps;
  }
  // the largest simulate the row limits allow stays within the default memory limit
  EXPECT_NO_THROW(prepare_job({{"kind", "simulate"}, {"environment", "e1"}, {"robots", 2}, {"steps", 1'000'000}},
                              limits, store));
}

TEST_F(Limited, FreeRunTrainingCountsTheTeacherForcedStates) {
  // every training row's state is kept for the anchors: rows x N x 8 bytes
  const Json body = {{"kind", "train"},
                     {"dataset", "ds_big"},
                     {"reservoir", {{"size", 5000}, {"connectivity", 0.01}}},
                     {"readout", {{"cv", nullptr}, {"free_run_training", {{"rounds", 1}, {"horizon", 10}}}}}};
  const Cost c = TrainJob::from_json(body, ctx).cost();
  EXPECT_GE(c.peak_bytes, 1e6 * 5000 * 8.0);
  EXPECT_EQ(c.dominant_memory_field(), "end");
  // and a round's batch: a feature block of min(horizon, 256) rows per anchor
  Json long_runs = body;
  long_runs["readout"]["free_run_training"]["horizon"] = 1000;
  long_runs["readout"]["free_run_training"]["anchor_every"] = 100;
  const Cost b = TrainJob::from_json(long_runs, ctx).cost();
  EXPECT_GE(b.bytes_by_field.at("readout.free_run_training.horizon"), 1e4 * 256 * 5000 * 8.0);
  limits.max_job_work = 1e30;
  expect_error(body, "end", ErrorCode::kLimit, "--max-job-memory");
}

}  // namespace
}  // namespace rcnav::server
