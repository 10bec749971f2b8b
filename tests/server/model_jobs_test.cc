// The simulate / train / evaluate / dream jobs through the service, checked against direct calls
// of the simulator and engine, and their request validation.
#include <optional>

#include "rcnav/esn/metrics.h"
#include "rcnav/esn/model_io.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/server/store.h"
#include "rcnav/data/dataset_io.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/simulation.h"
#include "server_fixture.h"

namespace rcnav::server {
namespace {

using testing::TempDir;
using testing::TestServer;
using testing::test_options;

void expect_field(const httplib::Result& r, int status, const std::string& field) {
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(Json::parse(r->body)["error"]["field"], field) << r->body;
}

TEST(ModelJobs, SimulateStoresTheDatasetOfADirectRun) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  std::string id = s.submit({{"kind", "simulate"}, {"environment", "e1"}, {"seed", 9}, {"steps", 4500}, {"robots", 2}});
  Json job = s.wait_for(id);
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  EXPECT_EQ(job["metrics"]["robots"], 2);
  EXPECT_EQ(job["metrics"]["steps"], 9000);
  Json result = s.get_json("/v1/jobs/" + id + "/result");
  ASSERT_EQ(result["datasets"].size(), 2u);

  // the same robots simulated directly
  sim::SimulateOptions o;
  o.seed = 9;
  o.steps = 4500;
  o.robots = 2;
  ExecutionContext ctx(2);
  std::vector<data::Dataset> direct = sim::simulate(sim::load_environment("e1"), o, ctx);
  for (int r = 0; r < 2; ++r) {
    std::string ds_id = result["datasets"][r];
    Json meta = s.get_json("/v1/datasets/" + ds_id)["meta"];
    EXPECT_EQ(meta["steps"], 4500);
    EXPECT_EQ(meta["robot"], r);
    data::Dataset stored = data::read_dataset(s.service->store().dataset_path(ds_id));
    EXPECT_EQ(stored.x, direct[r].x) << "robot " << r;
    EXPECT_EQ(stored.y, direct[r].y);
    EXPECT_EQ(stored.distance, direct[r].distance);
    EXPECT_EQ(stored.actuator, direct[r].actuator);
  }
  // the plotted trajectory is the stored one, thinned
  auto px = result["arrays"]["trajectories"][0]["x"].get<std::vector<double>>();
  // an ordered subsequence of the stored x, evenly strided, at least half the 4000 points
  std::size_t j = 0;
  for (double v : px) {
    while (j < direct[0].x.size() && direct[0].x[j] != v) ++j;
    ASSERT_LT(j, direct[0].x.size()) << "a plotted point that is not in the dataset";
  }
  EXPECT_GE(px.size(), 2000u);
  EXPECT_EQ(px.front(), direct[0].x.front());
  EXPECT_EQ(px.back(), direct[0].x.back());
  EXPECT_LE(px.size(), 4000u);
}

TEST(ModelJobs, TrainEvaluateDreamChain) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  std::string sim_id = s.submit({{"kind", "simulate"}, {"environment", "e1"}, {"seed", 4}, {"steps", 3000}});
  Json sim_job = s.wait_for(sim_id);
  ASSERT_EQ(sim_job["state"], "succeeded");
  std::string ds = s.get_json("/v1/jobs/" + sim_id + "/result")["datasets"][0];

  // request validation of the model kinds
  expect_field(s.post("/v1/jobs", Json{{"kind", "train"}, {"dataset", ds}, {"inputs", {"distance", "smell"}}}.dump()),
               400, "inputs[1]");
  expect_field(s.post("/v1/jobs", Json{{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"inputs", 3}}}}.dump()),
               400, "reservoir.inputs");
  expect_field(s.post("/v1/jobs", Json{{"kind", "train"}, {"dataset", ds}, {"end", 5000}}.dump()), 400, "end");
  expect_field(s.post("/v1/jobs", Json{{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 6000}}}}.dump()),
               422, "reservoir.size");

  // the old top-level readout fields are refused, naming their place in the readout block
  auto old_field = s.post("/v1/jobs", Json{{"kind", "train"}, {"dataset", ds}, {"lambda", 1e-3}}.dump());
  expect_field(old_field, 400, "lambda");
  EXPECT_NE(Json::parse(old_field->body)["error"]["message"].get<std::string>().find("readout.ridge.lambda"),
            std::string::npos);
  // a λ grid far over the server's limit is refused before anything is built or stored
  expect_field(s.post("/v1/jobs", Json{{"kind", "train"}, {"dataset", ds},
                                       {"readout", {{"cv", {{"lambda_count", 4000000}}}}}}.dump()),
               422, "readout.cv.lambda_count");

  // the default readout: double precision, λ by 3-fold CV over the engine's 10-λ grid
  std::string train = s.submit({{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 80}, {"seed", 3}}},
                                {"washout", 50}, {"end", 2000}});
  Json tj = s.wait_for(train);
  ASSERT_EQ(tj["state"], "succeeded") << tj.dump();
  std::string model = tj["metrics"]["model"];
  EXPECT_TRUE(tj["metrics"]["cross_validated"].get<bool>());
  // the stored request is the canonical typed config; the estimate is shown with the job
  EXPECT_EQ(tj["request"]["readout"]["precision"], "double");
  EXPECT_EQ(tj["request"]["readout"]["cv"]["lambdas"].size(), 10u);
  EXPECT_EQ(tj["request"]["end"], 2000);
  EXPECT_EQ(tj["estimate"]["reservoir_unit_steps"], 80.0 * 2000);
  EXPECT_EQ(tj["estimate"]["ridge_solves"], 31.0);
  double nmse = tj["metrics"]["train_nmse"];
  EXPECT_GT(nmse, 0.0);
  EXPECT_LT(nmse, 1.0);  // the position is learnable from the sensors far better than its mean
  Json meta = s.get_json("/v1/models/" + model)["meta"];
  EXPECT_EQ(meta["reservoir"]["size"], 80);
  EXPECT_EQ(meta["reservoir"]["inputs"], 34);
  EXPECT_EQ(meta["output_columns"], Json({"x_norm", "y_norm"}));
  esn::Model m = esn::load_model(s.service->store().model_path(model));
  EXPECT_EQ(m.reservoir.size(), 80);
  EXPECT_EQ(m.readout.w_out.rows(), 2);
  EXPECT_EQ(m.readout.lambda, tj["metrics"]["lambda"].get<double>());

  // free-run training (trainer.h): validated, capped by the server's limits, and it changes the
  // readout of the same request (same λ, chosen by the same CV)
  Json frt_req = {{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 80}, {"seed", 3}}},
                  {"washout", 50}, {"end", 2000}};
  auto with_frt = [&](Json o) {
    Json r = frt_req;
    r["readout"]["free_run_training"] = std::move(o);
    return r.dump();
  };
  expect_field(s.post("/v1/jobs", with_frt({{"round", 2}})), 400, "readout.free_run_training.round");
  expect_field(s.post("/v1/jobs", with_frt({{"rounds", -1}})), 400, "readout.free_run_training.rounds");
  expect_field(s.post("/v1/jobs", with_frt({{"rounds", 51}})), 422, "readout.free_run_training.rounds");
  expect_field(s.post("/v1/jobs", with_frt({{"rounds", 6}, {"validate_candidates", true}})), 400,
               "readout.free_run_training.validate_candidates");  // needs free-run CV
  Json frcv = Json::parse(with_frt({{"rounds", 6}, {"validate_candidates", true}}));
  frcv["readout"]["cv"] = {{"validation", "free_run"}};
  expect_field(s.post("/v1/jobs", frcv.dump()), 422, "readout.free_run_training.rounds");  // 50 / 10 with it
  expect_field(s.post("/v1/jobs", with_frt({{"rounds", 2}, {"anchor_every", 10}, {"horizon", 101}})), 422,
               "readout.free_run_training.horizon");
  Json exp_cfg = exp::load_experiment("localisation_e4_free_run_training");
  exp_cfg["readout"]["free_run_training"]["rounds"] = 60;
  expect_field(s.post("/v1/jobs", Json{{"kind", "experiment"}, {"config", exp_cfg}}.dump()), 422,
               "config.readout.free_run_training.rounds");
  Json fj = s.wait_for(s.submit(Json::parse(with_frt({{"rounds", 2}, {"anchor_every", 100}, {"horizon", 50}}))));
  ASSERT_EQ(fj["state"], "succeeded") << fj.dump();
  EXPECT_EQ(fj["metrics"]["lambda"], tj["metrics"]["lambda"]);
  esn::Model mf = esn::load_model(s.service->store().model_path(fj["metrics"]["model"]));
  EXPECT_GT((mf.readout.w_out - m.readout.w_out).norm(), 1e-6 * m.readout.w_out.norm());

  expect_field(s.post("/v1/jobs", Json{{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"broken_sensors", {3, 17}}}.dump()),
               400, "broken_sensors[1]");
  expect_field(s.post("/v1/jobs", Json{{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"mode", "dreamy"}}.dump()),
               400, "mode");
  expect_field(s.post("/v1/jobs", Json{{"kind", "dream"}, {"model", "mdl_nope"}, {"dataset", ds}}.dump()), 404, "model");
  // the default train job feeds nothing back: its dream and free evaluate are 422 with the reason
  auto refused = s.post("/v1/jobs", Json{{"kind", "dream"}, {"model", model}, {"dataset", ds}}.dump());
  expect_field(refused, 422, "model");
  EXPECT_EQ(Json::parse(refused->body)["error"]["code"], "unprocessable");
  expect_field(s.post("/v1/jobs", Json{{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"mode", "free"}}.dump()),
               422, "mode");
  // a model with output feedback dreams (the paper's generative setup)
  Json fbj = s.wait_for(s.submit({{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 80}, {"seed", 3}, {"feedback", true}}},
                                  {"washout", 50}, {"end", 2000}, {"readout", {{"cv", nullptr}}}}));
  ASSERT_EQ(fbj["state"], "succeeded") << fbj.dump();
  const std::string fb_model = fbj["metrics"]["model"];
  expect_field(s.post("/v1/jobs", Json{{"kind", "dream"}, {"model", fb_model}, {"dataset", ds}, {"prefix", 2000}, {"steps", 1000}}.dump()),
               400, "steps");

  std::string ev = s.submit({{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"begin", 2000}, {"warmup", 50}});
  std::string ev_broken = s.submit({{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"begin", 2000},
                                    {"warmup", 50}, {"broken_sensors", {6, 7, 8, 9, 10}}});
  std::string dream = s.submit({{"kind", "dream"}, {"model", fb_model}, {"dataset", ds}, {"prefix", 500}, {"steps", 400}});
  Json ej = s.wait_for(ev), bj = s.wait_for(ev_broken), dj = s.wait_for(dream);
  ASSERT_EQ(ej["state"], "succeeded") << ej.dump();
  ASSERT_EQ(bj["state"], "succeeded") << bj.dump();
  ASSERT_EQ(dj["state"], "succeeded") << dj.dump();
  EXPECT_EQ(ej["metrics"]["samples"], 999 - 50);  // rows 2000..2999: 999 steps, 50 of warm-up
  EXPECT_NE(ej["metrics"]["nmse"], bj["metrics"]["nmse"]);  // the broken sensors change the predictions

  // the evaluate arrays: the desired outputs are the dataset's normalised pose
  Json er = s.get_json("/v1/jobs/" + ev + "/result");
  Json env = s.get_json("/v1/environments/e1");
  data::Dataset d = data::read_dataset(s.service->store().dataset_path(ds));
  double x0 = env["bounds"]["x_min"], x1 = env["bounds"]["x_max"];
  auto desired_x = er["arrays"]["desired"]["x_norm"].get<std::vector<double>>();
  ASSERT_FALSE(desired_x.empty());
  // first scored row predicts y_d(t+1) at t = 2000 + warmup
  EXPECT_NEAR(desired_x[0], (d.x[2000 + 50 + 1] - x0) / (x1 - x0), 1e-12);
  EXPECT_NEAR(er["arrays"]["path"]["real"]["x"][0].get<double>(), d.x[2000 + 50 + 1], 1e-9);

  Json dr = s.get_json("/v1/jobs/" + dream + "/result");
  EXPECT_EQ(dr["arrays"]["generated"]["x_norm"].size(), 400u);
  EXPECT_EQ(dr["arrays"]["real"]["y_norm"].size(), 400u);
  EXPECT_NEAR(dr["arrays"]["path"]["real"]["x"][0].get<double>(), d.x[501], 1e-9);
  // diverged_at: null, or the first dream row far outside the real outputs' range (metrics.h)
  ASSERT_TRUE(dj["metrics"].contains("diverged_at")) << dj.dump();
  {
    const Json at = dj["metrics"]["diverged_at"];
    Eigen::MatrixXd gen(400, 2), real(400, 2);
    for (int t = 0; t < 400; ++t)
      for (int o = 0; o < 2; ++o) {
        const char* name = o == 0 ? "x_norm" : "y_norm";
        gen(t, o) = dr["arrays"]["generated"][name][t].get<double>();
        real(t, o) = dr["arrays"]["real"][name][t].get<double>();
      }
    const long want = esn::divergence_row(gen, real);
    if (want < 0) EXPECT_TRUE(at.is_null()) << at;
    else EXPECT_EQ(at, want);
  }
  EXPECT_FALSE(ej["metrics"].contains("diverged_at"));  // teacher-forced: nothing to diverge
  EXPECT_EQ(s.get_json("/v1/models")["total"], 3);  // with and without free-run training, with feedback
  EXPECT_EQ(s.get_json("/v1/datasets")["total"], 1);
}

// A model's state noise is a training regulariser: evaluate (teacher-forced with its warm-up,
// free) and dream (its prefix and free run) of a noisy model give exactly the numbers of the same
// model stored with state_noise 0, unless the request asks for the noise ("state_noise": true).
TEST(ModelJobs, EvaluateAndDreamOfANoisyModelAreNoiseFree) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  Json sim_job = s.wait_for(s.submit({{"kind", "simulate"}, {"environment", "e1"}, {"seed", 6}, {"steps", 2500}}));
  ASSERT_EQ(sim_job["state"], "succeeded") << sim_job.dump();
  const std::string ds = s.get_json("/v1/jobs/" + sim_job["id"].get<std::string>() + "/result")["datasets"][0];
  Json tj = s.wait_for(s.submit({{"kind", "train"},
                                 {"dataset", ds},
                                 {"reservoir",
                                  {{"size", 60}, {"seed", 5}, {"feedback", true}, {"state_noise", 0.05},
                                   {"noise_in_free_run", true}}},
                                 {"readout", {{"cv", nullptr}}},
                                 {"washout", 50},
                                 {"end", 1500}}));
  ASSERT_EQ(tj["state"], "succeeded") << tj.dump();
  const std::string noisy = tj["metrics"]["model"];

  // the same weights and readout stored as a second model without state noise
  Store& store = s.service->store();
  esn::Model m = esn::load_model(store.model_path(noisy));
  ASSERT_EQ(m.reservoir.params.state_noise, 0.05);
  m.reservoir.params.state_noise = 0.0;
  m.reservoir.params.noise_in_free_run = false;
  const std::string clean = new_id("mdl");
  store.write_file(store.model_path(clean), [&](const std::string& tmp) { esn::save_model(m, tmp); });
  ArtifactRecord rec = *store.get_artifact("models", noisy);
  rec.id = clean;
  rec.meta["reservoir"]["state_noise"] = 0.0;
  rec.meta["reservoir"]["noise_in_free_run"] = false;
  store.insert_artifact("models", rec);

  const std::vector<Json> requests = {
      {{"kind", "evaluate"}, {"dataset", ds}, {"begin", 1500}, {"warmup", 50}},
      {{"kind", "evaluate"}, {"dataset", ds}, {"begin", 1500}, {"warmup", 50}, {"mode", "free"}},
      {{"kind", "dream"}, {"dataset", ds}, {"prefix", 1500}, {"steps", 300}}};
  auto result = [&](Json req, const std::string& model, std::optional<bool> noise) {
    req["model"] = model;
    if (noise) req["state_noise"] = *noise;
    const Json job = s.wait_for(s.submit(req));
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["request"]["state_noise"], noise.value_or(false));
    return s.get_json("/v1/jobs/" + job["id"].get<std::string>() + "/result");
  };
  for (const Json& req : requests) {
    const std::string what = req.dump();
    const Json want = result(req, clean, std::nullopt);
    const Json by_default = result(req, noisy, std::nullopt), off = result(req, noisy, false);
    const Json asked = result(req, noisy, true);
    EXPECT_EQ(by_default["arrays"], want["arrays"]) << what;  // bit for bit: the same doubles
    EXPECT_EQ(by_default["metrics"]["nmse"], want["metrics"]["nmse"]) << what;
    EXPECT_EQ(off["arrays"], want["arrays"]) << what;
    EXPECT_EQ(by_default["metrics"]["state_noise"], false) << what;
    // asked for: the model's noise, in every step here (noise_in_free_run)
    EXPECT_EQ(asked["metrics"]["state_noise"], true) << what;
    EXPECT_NE(asked["metrics"]["nmse"], want["metrics"]["nmse"]) << what;
    // the noise is keyed: the same request gives the same numbers
    EXPECT_EQ(result(req, noisy, true)["arrays"], asked["arrays"]) << what;
  }

  // anything but a boolean is refused, naming the field
  for (const Json& req : requests)
    for (const Json& bad : {Json("model"), Json(0.05), Json(nullptr)}) {
      Json r = req;
      r["model"] = noisy;
      r["state_noise"] = bad;
      expect_field(s.post("/v1/jobs", r.dump()), 400, "state_noise");
    }
  // the OpenAPI document the server serves lists it for both kinds
  const Json schemas = s.get_json("/v1/openapi.json")["components"]["schemas"];
  for (const char* kind : {"EvaluateRequest", "DreamRequest"}) {
    EXPECT_EQ(schemas[kind]["properties"]["state_noise"]["type"], "boolean") << kind;
    EXPECT_EQ(schemas[kind]["properties"]["state_noise"]["default"], false) << kind;
  }
}

}  // namespace
}  // namespace rcnav::server
