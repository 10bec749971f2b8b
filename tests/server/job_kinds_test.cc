// The job kinds without HTTP: the registry, each kind's parse (defaults, an error naming every
// field, size limits as kLimit), the canonical round trip parse(to_json(c)) == c with default and
// non-default values, and the cost estimate (closed forms, the dominant field of a limit error).
// The store holds dataset and model rows only (parsing reads their metadata, never the files).
#include <gtest/gtest.h>

#include <cmath>

#include "rcnav/exp/experiment.h"
#include "rcnav/exp/localisation.h"
#include "rcnav/server/job_configs.h"
#include "rcnav/server/service.h"
#include "rcnav/data/preprocess.h"
#include "server_fixture.h"
#include "store_rows.h"

namespace rcnav::server {
namespace {

using testing::TempDir;

struct Kinds : ::testing::Test {
  TempDir dir;
  Store store{dir.str()};
  Limits limits;
  JobContext ctx{limits, store};

  void SetUp() override { testing::insert_job_rows(store); }  // store_rows.h

  // parse_job (and the cost check) must throw Error(code) naming `field`
  void expect_error(const Json& body, const std::string& field, ErrorCode code = ErrorCode::kInvalidArgument,
                    const std::string& message_part = "") {
    try {
      prepare_job(body, limits, store);
      ADD_FAILURE() << "accepted: " << body.dump();
    } catch (const Error& e) {
      EXPECT_EQ(e.field(), field) << body.dump() << ": " << e.what();
      EXPECT_EQ(e.code(), code) << body.dump() << ": " << e.what();
      if (!message_part.empty()) {
        EXPECT_NE(e.message().find(message_part), std::string::npos) << e.message();
      }
    }
  }
  template <class C>
  void expect_round_trip(const Json& body) {
    C c = C::from_json(body, ctx);
    Json canonical = c.to_json();
    C again = C::from_json(canonical, ctx);
    EXPECT_TRUE(again == c) << canonical.dump();
    EXPECT_EQ(again.to_json(), canonical);
    // and through the registry, as a recovered job is parsed
    EXPECT_EQ(parse_job(canonical, ctx)->to_json(), canonical);
  }
};

TEST_F(Kinds, RegistryListsEveryKindOnceAndTheOpenApiDocumentAgrees) {
  EXPECT_EQ(job_kind_names(), (std::vector<std::string>{"simulate", "train", "sweep", "evaluate", "dream", "experiment"}));
  Json doc = openapi_document();
  Json mapping = doc["components"]["schemas"]["JobRequest"]["discriminator"]["mapping"];
  EXPECT_EQ(mapping.size(), job_kinds().size());
  // every field of each kind's canonical request is a property of its schema
  const std::vector<Json> bodies = {
      {{"kind", "simulate"}, {"environment", "e1"}},
      {{"kind", "train"}, {"dataset", "ds_e1"}},
      {{"kind", "sweep"}, {"dataset", "ds_e1"}, {"end", 4000}, {"grid", {{"spectral_radius", {0.8, 0.9}}}}},
      {{"kind", "evaluate"}, {"model", "mdl_1"}, {"dataset", "ds_e1"}},
      {{"kind", "dream"}, {"model", "mdl_fb"}, {"dataset", "ds_e1"}},
      {{"kind", "experiment"}, {"config", testing::test_experiment(1, 0)}}};
  for (const Json& b : bodies) {
    std::string kind = b["kind"];
    ASSERT_TRUE(mapping.contains(kind)) << kind;
    std::string ref = mapping[kind];
    Json props = doc["components"]["schemas"][ref.substr(ref.rfind('/') + 1)]["properties"];
    const Json canonical = parse_job(b, ctx)->to_json();
    for (const auto& [k, v] : canonical.items()) EXPECT_TRUE(props.contains(k)) << kind << "." << k;
  }
  expect_error({{"kind", "nope"}}, "kind");
  expect_error({{"steps", 5}}, "kind");
  expect_error({{"kind", 5}}, "kind");
}

// The channel names a train job checks without data are the columns channel_matrix builds
TEST(ChannelColumns, EqualTheColumnsOfAChannelMatrix) {
  data::Dataset one;  // one row, labels within the widths below
  one.distance.assign(sim::kSensors, 1.0);
  one.colour.assign(sim::kSensors, 0.0);
  one.contact.assign(sim::kSensors, 0.0);
  one.actuator = {0.0};
  one.x = {0.0};
  one.y = {0.0};
  one.heading = {0.0};
  one.location = {2};
  one.target = {1};
  one.episode = {0};
  data::ChannelMatrixOptions o;
  o.pose = data::PoseTransform::from_box(0, 10, 0, 5);
  o.num_locations = 4;
  o.num_targets = 3;
  const std::vector<std::string> channels = {"distance", "colour_16", "actuator", "pose_norm", "heading_sin",
                                             "location_onehot", "target_onehot", "episode", "x"};
  std::vector<std::string> cols = data::channel_columns(channels, o);
  EXPECT_EQ(cols, data::channel_matrix(one, channels, o).column_names);
  EXPECT_EQ(cols.size(), 17u + 1 + 1 + 3 + 1 + 4 + 3 + 1 + 1);
  EXPECT_EQ(cols[17], "colour_16");
  EXPECT_EQ(cols[26], "location_onehot_3");
  try {
    data::channel_columns({"x", "smell"}, o);
    ADD_FAILURE() << "an unknown channel was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "channels[1]");
  }
  o.num_targets = 0;  // without data a one-hot width must be given
  EXPECT_THROW(data::channel_columns({"target_onehot"}, o), Error);
  o.pose.reset();
  EXPECT_THROW(data::channel_columns({"y_norm"}, o), Error);
}

// ---- simulate

TEST_F(Kinds, SimulateDefaultsErrorsAndRoundTrip) {
  SimulateJob d = SimulateJob::from_json({{"kind", "simulate"}, {"environment", "e1"}}, ctx);
  EXPECT_EQ(d.seed, 1u);
  EXPECT_EQ(d.steps, 20000);
  EXPECT_EQ(d.episodes, 0);
  EXPECT_EQ(d.robots, 1);
  EXPECT_FALSE(d.sensor_noise);
  // with episodes the steps are the per-robot cap, as many as the row limit allows
  SimulateJob e = SimulateJob::from_json({{"kind", "simulate"}, {"environment", "e1"}, {"episodes", 3}, {"robots", 4}}, ctx);
  EXPECT_EQ(e.steps, 500000);

  const Json base = {{"kind", "simulate"}, {"environment", "e1"}};
  auto with = [&](const char* k, Json v) {
    Json b = base;
    b[k] = std::move(v);
    return b;
  };
  expect_error({{"kind", "simulate"}}, "environment");
  expect_error(with("environment", "atlantis"), "environment", ErrorCode::kNotFound);
  expect_error(with("environment", "../etc"), "environment");
  expect_error(with("seed", "x"), "seed");
  expect_error(with("steps", 0), "steps");
  expect_error(with("steps", 1.5), "steps");
  expect_error(with("steps", 1000001), "steps", ErrorCode::kLimit);
  expect_error(with("episodes", -1), "episodes");
  expect_error(with("episodes", 10001), "episodes", ErrorCode::kLimit);
  expect_error(with("robots", 0), "robots");
  expect_error(with("robots", 65), "robots", ErrorCode::kLimit);
  expect_error(with("sensor_noise", "yes"), "sensor_noise");
  expect_error(with("colour", 1), "colour");
  Json many = with("steps", 1000000);
  many["robots"] = 3;
  expect_error(many, "steps", ErrorCode::kLimit, "robots x steps");

  expect_round_trip<SimulateJob>(base);
  expect_round_trip<SimulateJob>({{"kind", "simulate"}, {"environment", "e2"}, {"seed", 99}, {"episodes", 6},
                                  {"steps", 70000}, {"robots", 5}, {"sensor_noise", true}});
}

TEST_F(Kinds, SimulateCost) {
  SimulateJob c = SimulateJob::from_json({{"kind", "simulate"}, {"environment", "e1"}, {"steps", 1000}, {"robots", 4}}, ctx);
  Cost k = c.cost();
  EXPECT_EQ(k.robot_steps, 4000);
  EXPECT_EQ(k.work, 4000 * 2e4);
  EXPECT_EQ(k.peak_bytes, 4000 * 850.0 + 1000 * 1500.0);  // every robot's rows, one robot's copy while stored
  EXPECT_EQ(k.dominant_work_field(), "steps");
  limits.max_job_memory = 1e9;  // 2,000,000 rows x 850 B + 1,000,000 x 1500 B = 3.2 GB
  expect_error({{"kind", "simulate"}, {"environment", "e1"}, {"steps", 1000000}, {"robots", 2}}, "steps",
               ErrorCode::kLimit, "--max-job-memory");
}

// ---- train

TEST_F(Kinds, TrainDefaults) {
  TrainJob c = TrainJob::from_json({{"kind", "train"}, {"dataset", "ds_e1"}}, ctx);
  EXPECT_EQ(c.inputs, (std::vector<std::string>{"distance", "colour"}));
  EXPECT_EQ(c.outputs, (std::vector<std::string>{"x_norm", "y_norm"}));
  EXPECT_EQ(c.input_columns.size(), 34u);
  EXPECT_EQ(c.input_columns[17], "colour_0");
  EXPECT_EQ(c.output_columns, (std::vector<std::string>{"x_norm", "y_norm"}));
  EXPECT_EQ(c.reservoir.size, 400);
  EXPECT_EQ(c.reservoir.inputs, 34);
  EXPECT_EQ(c.reservoir.outputs, 2);
  // the readout defaults: double precision and the engine's 10-λ CV grid over 3 folds
  EXPECT_EQ(c.readout.precision, esn::Precision::kDouble);
  ASSERT_EQ(c.readout.cv.lambdas.size(), 10u);
  EXPECT_DOUBLE_EQ(c.readout.cv.lambdas.front(), 1e-8);
  EXPECT_DOUBLE_EQ(c.readout.cv.lambdas.back(), 10.0);
  EXPECT_EQ(c.readout.cv.folds, 3);
  EXPECT_EQ(c.readout.free_run_training.rounds, 0);
  EXPECT_EQ(c.washout, 100);
  EXPECT_EQ(c.begin, 0);
  EXPECT_EQ(c.end, 5000);
  EXPECT_EQ(c.environment, "e1");
  EXPECT_EQ(c.dataset_rows, 5000);
  // "cv": null is the fixed ridge.lambda
  TrainJob f = TrainJob::from_json(
      {{"kind", "train"}, {"dataset", "ds_e1"}, {"readout", {{"cv", nullptr}, {"ridge", {{"lambda", 1e-3}}}}}}, ctx);
  EXPECT_TRUE(f.readout.cv.lambdas.empty());
  EXPECT_EQ(f.readout.ridge.lambda, 1e-3);
}

// The same "readout" block through the three paths that read one: the engine's reader, an
// experiment config (a localisation preset with the block replaced) and a train request.
TEST_F(Kinds, ReadoutBlockIsTheSameThroughEngineExperimentAndTrainJob) {
  for (const Json& block : {Json::object(),
                            Json{{"precision", "float"}, {"features", {{"input", false}}}, {"cv", nullptr},
                                 {"ridge", {{"lambda", 0.25}}}},
                            Json{{"cv", {{"lambda_count", 4}, {"lambda_min", 1e-6}, {"lambda_max", 1}, {"folds", 2}}},
                                 {"free_run_steps", 50},
                                 {"free_run_training", {{"rounds", 2}, {"anchor_every", 50}, {"horizon", 20}}}}}) {
    const esn::ReadoutOptions engine = esn::ReadoutOptions::from_json(block, "readout");
    Json cfg = exp::load_experiment("localisation_e4");
    cfg["readout"] = block;
    const exp::Experiment e = exp::Experiment::parse(cfg);
    const esn::ReadoutOptions experiment = e.typed<exp::loc::Config>().readout;
    const TrainJob t = TrainJob::from_json({{"kind", "train"}, {"dataset", "ds_e1"}, {"readout", block}}, ctx);
    const esn::ReadoutOptions train = t.readout;
    EXPECT_TRUE(engine == experiment) << block.dump();
    EXPECT_TRUE(engine == train) << block.dump();
    EXPECT_EQ(engine.to_json(), train.to_json()) << block.dump();
  }
}

TEST_F(Kinds, TrainErrorsNameTheirField) {
  const Json base = {{"kind", "train"}, {"dataset", "ds_e1"}};
  auto with = [&](const char* k, Json v) {
    Json b = base;
    b[k] = std::move(v);
    return b;
  };
  auto readout = [&](Json r) { return with("readout", std::move(r)); };
  expect_error({{"kind", "train"}}, "dataset");
  expect_error(with("dataset", "ds_missing"), "dataset", ErrorCode::kNotFound);
  expect_error(with("inputs", {"distance", "smell"}), "inputs[1]");
  expect_error(with("inputs", "distance"), "inputs");
  expect_error(with("outputs", Json::array()), "outputs");
  expect_error(with("outputs", {"location_onehot", "nose"}), "outputs[1]");
  expect_error(with("inputs", std::vector<std::string>(257, "actuator")), "inputs", ErrorCode::kLimit);
  expect_error(with("reservoir", {{"inputs", 3}}), "reservoir.inputs");
  expect_error(with("reservoir", {{"sise", 5}}), "reservoir.sise");
  expect_error(with("reservoir", {{"size", 0}}), "reservoir.size");
  expect_error(with("reservoir", {{"size", 5001}}), "reservoir.size", ErrorCode::kLimit);
  expect_error(with("reservoir", 5), "reservoir");
  // the readout block and the fields it replaced
  expect_error(with("lambda", 1e-3), "lambda", ErrorCode::kInvalidArgument, "readout.ridge.lambda");
  expect_error(with("cv", {{"folds", 3}}), "cv", ErrorCode::kInvalidArgument, "readout.cv");
  expect_error(with("features", Json::object()), "features", ErrorCode::kInvalidArgument, "readout.features");
  expect_error(with("free_run_training", Json::object()), "free_run_training", ErrorCode::kInvalidArgument,
               "readout.free_run_training");
  expect_error(readout({{"precision", "half"}}), "readout.precision");
  expect_error(readout({{"block_rows", 64}}), "readout.block_rows");
  expect_error(readout({{"keep_final_states", true}}), "readout.keep_final_states");
  expect_error(readout({{"ridge", {{"lambda", -1}}}}), "readout.ridge.lambda");
  expect_error(readout({{"features", {{"stat", true}}}}), "readout.features.stat");
  expect_error(readout({{"cv", {{"folds", 1}}}}), "readout.cv.folds");
  expect_error(readout({{"cv", {{"validation", "vibes"}}}}), "readout.cv.validation");
  expect_error(readout({{"cv", {{"lambda_count", 4000000}}}}), "readout.cv.lambda_count", ErrorCode::kLimit);
  expect_error(readout({{"cv", {{"lambdas", std::vector<double>(101, 1e-3)}}}}), "readout.cv.lambdas",
               ErrorCode::kLimit);
  expect_error(readout({{"cv", {{"folds", 21}}}}), "readout.cv.folds", ErrorCode::kLimit);
  expect_error(readout({{"free_run_steps", 2000000}}), "readout.free_run_steps", ErrorCode::kLimit);
  expect_error(readout({{"free_run_training", {{"rounds", 51}}}}), "readout.free_run_training.rounds",
               ErrorCode::kLimit);
  expect_error(readout({{"free_run_training", {{"rounds", 2}, {"anchor_every", 10}, {"horizon", 101}}}}),
               "readout.free_run_training.horizon", ErrorCode::kLimit);
  expect_error(readout({{"free_run_training", {{"round", 2}}}}), "readout.free_run_training.round");
  expect_error(with("washout", 5000), "washout");
  expect_error(with("washout", -1), "washout");
  expect_error(with("begin", -1), "begin");
  expect_error(with("end", 6000), "end");
  expect_error(with("end", 1), "end");
  Json short_folds = with("end", 400);
  short_folds["readout"] = {{"cv", {{"folds", 4}}}};  // 100 rows a fold, washout 100
  expect_error(short_folds, "readout.cv.folds");
  limits.max_steps = 1000;
  expect_error(base, "end", ErrorCode::kLimit);
}

TEST_F(Kinds, TrainRoundTrip) {
  expect_round_trip<TrainJob>({{"kind", "train"}, {"dataset", "ds_e1"}});
  expect_round_trip<TrainJob>(
      {{"kind", "train"},
       {"dataset", "ds_e1"},
       {"inputs", {"distance_3", "actuator", "location_onehot"}},
       {"outputs", {"pose_norm"}},
       {"reservoir", {{"size", 120}, {"seed", 9}, {"spectral_radius", 0.8}, {"feedback", true}, {"leak_rate", 0.5}}},
       {"readout",
        {{"precision", "float"},
         {"features", {{"output", true}, {"bias", false}}},
         {"ridge", {{"lambda", 1e-4}, {"penalise_bias", true}}},
         {"cv", {{"lambda_min", 1e-6}, {"lambda_max", 1.0}, {"lambda_count", 5}, {"folds", 4}, {"validation", "free_run"}}},
         {"free_run_steps", 40},
         {"free_run_training", {{"rounds", 2}, {"anchor_every", 50}, {"horizon", 25}}}}},
       {"washout", 20},
       {"begin", 100},
       {"end", 3000}});
  expect_round_trip<TrainJob>({{"kind", "train"}, {"dataset", "ds_e1"}, {"readout", {{"cv", nullptr}}}});
  // different values are different configs
  TrainJob a = TrainJob::from_json({{"kind", "train"}, {"dataset", "ds_e1"}}, ctx);
  TrainJob b = TrainJob::from_json({{"kind", "train"}, {"dataset", "ds_e1"}, {"readout", {{"precision", "float"}}}}, ctx);
  EXPECT_FALSE(a == b);
}

TEST_F(Kinds, TrainCostClosedFormAndDominantFields) {
  // fixed λ, N = 100 (connectivity 0.1), 34 inputs, 2 outputs, F = 100 + 34 + 1, 2000 rows
  TrainJob c = TrainJob::from_json({{"kind", "train"}, {"dataset", "ds_e1"}, {"reservoir", {{"size", 100}}},
                                    {"readout", {{"cv", nullptr}}}, {"begin", 1000}, {"end", 3000}},
                                   ctx);
  const double N = 100, F = 135, O = 2, T = 2000;
  const double step = 2 * 0.1 * N * N + 2 * N * 34 + 10 * N;
  const double solve = F * F * F / 3 + 2 * F * F * O + 2 * F * F;
  Cost k = c.cost();
  EXPECT_DOUBLE_EQ(k.reservoir_unit_steps, N * T);
  EXPECT_DOUBLE_EQ(k.ridge_solves, 1);
  EXPECT_DOUBLE_EQ(k.work, T * (step + F * F + 2 * F * O) + solve);
  const double weights = 0.1 * N * N * 12 + N * 34 * 8 + 64 * N;
  EXPECT_DOUBLE_EQ(k.peak_bytes, 5000 * 2 * 452.0 + T * 36 * 8 + weights + 4 * F * F * 8);
  EXPECT_EQ(k.dominant_work_field(), "end");
  EXPECT_EQ(k.dominant_memory_field(), "dataset");

  // the default grid: 10 λ x 3 folds candidates and the refit
  TrainJob g = TrainJob::from_json({{"kind", "train"}, {"dataset", "ds_e1"}, {"reservoir", {{"size", 100}}}}, ctx);
  EXPECT_DOUBLE_EQ(g.cost().ridge_solves, 31);

  // a large grid on a large reservoir: the λ count dominates the work, the Gram matrices the memory
  Json big = {{"kind", "train"},
              {"dataset", "ds_e1"},
              {"reservoir", {{"size", 2000}}},
              {"readout", {{"cv", {{"lambda_count", 100}}}}}};
  Cost bk = TrainJob::from_json(big, ctx).cost();
  EXPECT_EQ(bk.dominant_work_field(), "readout.cv.lambda_count");
  EXPECT_EQ(bk.dominant_memory_field(), "reservoir.size");
  limits.max_job_work = bk.work / 2;
  expect_error(big, "readout.cv.lambda_count", ErrorCode::kLimit, "--max-job-work");
  limits.max_job_work = 1e30;
  limits.max_job_memory = bk.peak_bytes / 2;
  expect_error(big, "reservoir.size", ErrorCode::kLimit, "--max-job-memory");

  // free-run training rounds with every candidate: the rounds dominate
  Json frt = {{"kind", "train"},
              {"dataset", "ds_e1"},
              {"reservoir", {{"size", 200}}},
              {"readout",
               {{"cv", {{"validation", "free_run"}}},
                {"free_run_training", {{"rounds", 5}, {"horizon", 1000}, {"validate_candidates", true}}}}}};
  EXPECT_EQ(TrainJob::from_json(frt, ctx).cost().dominant_work_field(), "readout.free_run_training.rounds");
}

// ---- evaluate and dream

TEST_F(Kinds, EvaluateDefaultsErrorsRoundTripCost) {
  EvaluateJob c = EvaluateJob::from_json({{"kind", "evaluate"}, {"model", "mdl_1"}, {"dataset", "ds_e1"}}, ctx);
  EXPECT_FALSE(c.free_run);
  EXPECT_EQ(c.warmup, 100);
  EXPECT_EQ(c.begin, 0);
  EXPECT_EQ(c.end, 5000);
  EXPECT_TRUE(c.broken_sensors.empty());
  EXPECT_FALSE(c.state_noise);  // noise-free unless asked
  EXPECT_EQ(c.stored.reservoir.size, 50);
  EXPECT_EQ(c.stored.output_columns, (std::vector<std::string>{"x_norm", "y_norm"}));

  const Json base = {{"kind", "evaluate"}, {"model", "mdl_1"}, {"dataset", "ds_e1"}};
  auto with = [&](const char* k, Json v) {
    Json b = base;
    b[k] = std::move(v);
    return b;
  };
  expect_error({{"kind", "evaluate"}, {"dataset", "ds_e1"}}, "model");
  expect_error({{"kind", "evaluate"}, {"model", "mdl_1"}}, "dataset");
  expect_error(with("model", "mdl_nope"), "model", ErrorCode::kNotFound);
  expect_error(with("dataset", "ds_nope"), "dataset", ErrorCode::kNotFound);
  expect_error(with("dataset", "ds_other"), "dataset");  // another environment
  expect_error(with("mode", "dreamy"), "mode");
  expect_error(with("warmup", -1), "warmup");
  expect_error(with("broken_sensors", {3, 17}), "broken_sensors[1]");
  expect_error(with("broken_sensors", std::vector<int>(18, 1)), "broken_sensors", ErrorCode::kLimit);
  expect_error(with("begin", 5000), "begin");
  expect_error(with("end", 5001), "end");
  expect_error(with("extra", 1), "extra");
  expect_error(with("state_noise", "model"), "state_noise");
  expect_error(with("state_noise", 0.01), "state_noise");

  expect_round_trip<EvaluateJob>(base);
  // a free run of a model whose outputs reach no later step is refused, with the reason
  expect_error(with("mode", "free"), "mode", ErrorCode::kUnprocessable, "neither feeds its outputs back");
  expect_round_trip<EvaluateJob>({{"kind", "evaluate"}, {"model", "mdl_fb"}, {"dataset", "ds_e1"}, {"mode", "free"},
                                  {"warmup", 7}, {"begin", 10}, {"end", 900}, {"broken_sensors", {1, 16}},
                                  {"state_noise", true}});
  EXPECT_TRUE(EvaluateJob::from_json(with("state_noise", true), ctx).state_noise);

  Cost k = EvaluateJob::from_json(with("end", 1000), ctx).cost();
  EXPECT_DOUBLE_EQ(k.reservoir_unit_steps, 50.0 * 1000);
  const double F = 50 + 34 + 1;
  EXPECT_DOUBLE_EQ(k.work, 1000 * (2 * 0.1 * 2500 + 2 * 50 * 34 + 500 + 2 * F * 2));
  EXPECT_EQ(k.dominant_work_field(), "end");
}

TEST_F(Kinds, DreamDefaultsErrorsRoundTripCost) {
  DreamJob c = DreamJob::from_json({{"kind", "dream"}, {"model", "mdl_fb"}, {"dataset", "ds_e1"}}, ctx);
  EXPECT_EQ(c.prefix, 500);
  EXPECT_EQ(c.steps, 1000);
  EXPECT_FALSE(c.state_noise);
  // dreaming a model without output feedback (nor outputs in its readout): 422 saying why
  expect_error({{"kind", "dream"}, {"model", "mdl_1"}, {"dataset", "ds_e1"}}, "model", ErrorCode::kUnprocessable,
               "neither feeds its outputs back");
  const Json base = {{"kind", "dream"}, {"model", "mdl_fb"}, {"dataset", "ds_e1"}};
  auto with = [&](const char* k, Json v) {
    Json b = base;
    b[k] = std::move(v);
    return b;
  };
  expect_error(with("model", "mdl_nope"), "model", ErrorCode::kNotFound);
  expect_error(with("prefix", 0), "prefix");
  expect_error(with("steps", 0), "steps");
  expect_error(with("steps", 4600), "steps");  // prefix 500 + steps > 4999 rows after the first
  expect_error(with("steps", 2000000), "steps", ErrorCode::kLimit);
  expect_error(with("prefix", "long"), "prefix");
  expect_error(with("state_noise", "yes"), "state_noise");
  expect_round_trip<DreamJob>(base);
  expect_round_trip<DreamJob>({{"kind", "dream"}, {"model", "mdl_fb"}, {"dataset", "ds_e1"}, {"prefix", 10}, {"steps", 20},
                               {"state_noise", true}});
  Cost k = DreamJob::from_json(with("steps", 4000), ctx).cost();
  EXPECT_DOUBLE_EQ(k.reservoir_unit_steps, 50.0 * 4500);
  EXPECT_EQ(k.dominant_work_field(), "steps");
  EXPECT_EQ(DreamJob::from_json(with("prefix", 3900), ctx).cost().dominant_work_field(), "prefix");
}

// ---- experiment

TEST_F(Kinds, ExperimentPresetInlineErrorsRoundTrip) {
  std::vector<std::string> presets = exp::preset_names();
  ASSERT_FALSE(presets.empty());
  ExperimentJob p = ExperimentJob::from_json({{"kind", "experiment"}, {"preset", presets[0]}}, ctx);
  EXPECT_EQ(p.source, "preset:" + presets[0]);
  EXPECT_EQ(p.experiment.threads, 0);
  EXPECT_EQ(p.experiment.kind, exp::load_experiment(presets[0])["kind"].get<std::string>());
  expect_round_trip<ExperimentJob>({{"kind", "experiment"}, {"preset", presets[0]}});
  expect_round_trip<ExperimentJob>({{"kind", "experiment"}, {"config", testing::test_experiment(2, 1)}, {"runs", 3}});
  ExperimentJob i = ExperimentJob::from_json(
      {{"kind", "experiment"}, {"config", testing::test_experiment(2, 1)}, {"runs", 3}}, ctx);
  EXPECT_EQ(i.experiment.runs, 3);
  EXPECT_EQ(i.source, "inline");

  Json cfg = testing::test_experiment(1, 1);
  expect_error({{"kind", "experiment"}}, "preset");
  expect_error({{"kind", "experiment"}, {"preset", presets[0]}, {"config", cfg}}, "preset");
  expect_error({{"kind", "experiment"}, {"preset", "no_such"}}, "preset", ErrorCode::kNotFound);
  expect_error({{"kind", "experiment"}, {"preset", "reproduce"}}, "preset", ErrorCode::kNotFound);
  expect_error({{"kind", "experiment"}, {"config", cfg}, {"runs", 0}}, "runs");
  expect_error({{"kind", "experiment"}, {"config", cfg}, {"runs", 101}}, "runs", ErrorCode::kLimit);
  expect_error({{"kind", "experiment"}, {"config", 5}}, "config");
  Json bad = cfg;
  bad["work_ms"] = -1;
  expect_error({{"kind", "experiment"}, {"config", bad}}, "config.work_ms");
  expect_error({{"kind", "experiment"}, {"preset", presets[0]}, {"source", "x"}}, "source");
  expect_error({{"kind", "experiment"}, {"config", cfg}, {"source", ""}}, "source");
  // a preset's estimate is its kind's, from the typed config, charged to "config.<field>"
  const Cost pc = p.cost();
  EXPECT_GT(pc.work, 0);
  EXPECT_GT(pc.peak_bytes, 0);
  EXPECT_DOUBLE_EQ(pc.work, p.experiment.cost().work);
  EXPECT_EQ(pc.dominant_work_field().rfind("config.", 0), 0u) << pc.dominant_work_field();
  EXPECT_EQ(pc.dominant_memory_field().rfind("config.", 0), 0u) << pc.dominant_memory_field();
}

}  // namespace
}  // namespace rcnav::server
