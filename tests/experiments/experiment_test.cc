// Typed experiment configs (experiment.h): parse = validation, canonical JSON, equality, the one
// registry of kinds, errors naming the field, and the one readout-options reader.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "experiment_test_util.h"
#include "peak_rss.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/experiment.h"

namespace rcnav::exp {
namespace {

// every value of `written` (recursively through objects) is in `canonical`, the same
::testing::AssertionResult keeps_every_value(const Json& canonical, const Json& written, const std::string& at = "") {
  if (written.is_object()) {
    if (!canonical.is_object()) return ::testing::AssertionFailure() << at << " is not an object in the canonical JSON";
    for (const auto& [k, v] : written.items()) {
      if (!canonical.contains(k)) return ::testing::AssertionFailure() << at << "." << k << " is missing";
      auto r = keeps_every_value(canonical[k], v, at + "." + k);
      if (!r) return r;
    }
    return ::testing::AssertionSuccess();
  }
  if (canonical != written)
    return ::testing::AssertionFailure() << at << ": written " << written.dump() << ", canonical " << canonical.dump();
  return ::testing::AssertionSuccess();
}

// `written` with a "readout.cv" grid given as {"lambda_min", "lambda_max", "lambda_count"} written
// as the list of λ it stands for (the canonical form)
Json grid_as_list(Json written) {
  if (!written.contains("readout") || !written["readout"].contains("cv")) return written;
  Json& cv = written["readout"]["cv"];
  if (cv.is_object() && cv.contains("lambda_count")) {
    cv["lambdas"] = esn::CvOptions::log_grid(cv["lambda_min"].get<double>(), cv["lambda_max"].get<double>(),
                                             cv["lambda_count"].get<int>());
    for (const char* k : {"lambda_min", "lambda_max", "lambda_count"}) cv.erase(k);
  }
  return written;
}

Json reservoir_block() {
  return {{"size", 37},
          {"connectivity", 0.3},
          {"distribution", "normal"},
          {"spectral_radius", 0.7},
          {"input", {{"kind", "uniform"}, {"scale", 0.3}, {"p_minus", 0.1}, {"p_plus", 0.2}}},
          {"feedback_weights", {{"kind", "ternary"}, {"scale", 0.5}, {"p_minus", 0.25}, {"p_plus", 0.3}}},
          {"bias", 0.1},
          {"bias_scale", 0.05},
          {"leak_rate", 0.8},
          {"state_noise", 0.001},
          {"noise_in_free_run", true},
          {"state_noise_at", "activation"},
          {"activation", "identity"}};
}

Json readout_block(bool output_feature) {
  return {{"precision", "float"},
          {"features", {{"state", true}, {"input", false}, {"output", output_feature}, {"bias", false}}},
          {"ridge", {{"lambda", 0.5}, {"penalise_bias", true}, {"backend", "lapack"}, {"jitter", 1e-10}}},
          {"cv", {{"lambdas", {0.01, 0.1, 1.0}}, {"folds", 2}, {"validation", "free_run"}}},
          {"free_run_steps", 20},
          {"free_run_training", {{"rounds", 2}, {"anchor_every", 30}, {"horizon", 40}, {"validate_candidates", true}}}};
}

Json common(const std::string& kind) {
  return {{"name", "hand-" + kind}, {"kind", kind},   {"description", "every field away from its default"},
          {"seed", 9},              {"runs", 3},      {"threads", 2},
          {"paper", {{"source", "none"}, {"x", 1.5}}}};
}

Json noise_block() {
  return {{"distance_sigma", 0.3}, {"colour_sigma", 0.05}, {"contact_sigma", 0.01},
          {"clip", true},          {"seed", 5},            {"first_step", 7}};
}

Json resample_block() {
  return {{"p", 2}, {"q", 50}, {"per_episode", true}, {"unwrap_heading", false}, {"half_length_factor", 8}, {"kaiser_beta", 4.5}};
}

Json localisation_fields(Json j, bool training_state) {
  j["environment"] = "e4";
  j["simulation"] = {{"steps", 50000}};
  j["preprocessing"] = {{"noise", noise_block()}, {"resample", resample_block()}};
  j["protocol"] = {{"train_samples", 500}, {"test_samples", 200},  {"offset", 10},
                   {"washout", 20},        {"warmup", 10},         {"heading", "sincos"},
                   {"test_mode", "teacher_forced"}, {"feedback_noise", 0.01},
                   {"test_start", training_state ? "training_state" : "zero"}};
  j["reservoir"] = reservoir_block();
  j["readout"] = readout_block(true);
  return j;
}

// one config of every kind with every field set away from its default
std::vector<Json> hand_written() {
  Json t = common("tmaze");
  t["environment"] = "e1";
  t["simulation"] = {{"episodes", 12}};
  t["preprocessing"] = {{"noise", noise_block()}, {"resample", resample_block()}};
  t["reservoir"] = reservoir_block();
  t["readout"] = readout_block(false);
  t["protocol"] = {{"folds", 4}, {"shuffle", true}, {"arm_tolerance", 60}, {"tracks", 2}, {"inputs_only_baseline", true}};
  t["closed_loop"] = {{"enabled", true}, {"episodes", 3}, {"step_limit_factor", 1.2}, {"paths", 2}, {"path_every", 5}};
  t["sensitivity"] = {{"environments", {"e1_short"}}, {"runs", 2}};

  Json l = localisation_fields(common("localisation"), true);
  Json f = localisation_fields(common("faulty_sensors"), false);
  f["broken"] = {{"k", {0, 3, 5}}};

  Json m = common("map");
  m["environment"] = "e4";
  m["simulation"] = {{"steps", 90000}};
  m["preprocessing"] = {{"noise", noise_block()}, {"decimate", {{"factor", 20}, {"phase", 3}}}};
  m["inputs"] = {"x_norm", "y_norm", "colour_3"};
  m["input_timing"] = "same";
  m["split"] = {{"train", 1000}, {"test", 300}, {"washout", 30}};
  m["reservoir"] = reservoir_block();
  m["readout"] = readout_block(true);
  m["map"] = {{"tolerance", 12}, {"coverage_step", 8}, {"max_reading", 0.8}};

  Json p = m;
  p["name"] = "hand-path", p["kind"] = "path";
  p.erase("inputs"), p.erase("input_timing");
  p["heading"] = "sincos";
  p["dream"] = {{"steps", 400}, {"pose_threshold", 80}, {"windows", {50, 300}}, {"visit_radius", 120}};
  return {t, l, f, m, p};
}

TEST(ExperimentRegistry, ListsEveryKindOnce) {
  std::vector<std::string> names;
  for (const auto& [name, k] : kinds()) {
    if (name == "server_test") continue;
    names.push_back(name);
    EXPECT_EQ(k.name, name);
    EXPECT_TRUE(k.parse && k.run && k.report_markdown && k.figures) << name;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"faulty_sensors", "localisation", "map", "path", "tmaze"}));
  EXPECT_EQ(test_util::error_field({{"name", "x"}, {"kind", "nope"}}), "kind");
}

// every experiments/*.json preset (the 18 of the reproduction and the others)
std::vector<std::string> all_presets() {
  std::vector<std::string> names;
  for (const auto& f : std::filesystem::directory_iterator(experiments_dir()))
    if (f.path().extension() == ".json" && f.path().stem() != "reproduce") names.push_back(f.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(ExperimentConfig, EveryPresetRoundTrips) {
  const std::vector<std::string> presets = all_presets();
  EXPECT_EQ(preset_names().size(), 18u);
  EXPECT_GE(presets.size(), 21u);
  for (const std::string& name : presets) {
    SCOPED_TRACE(name);
    const Json written = read_experiment(name);
    const Experiment e = Experiment::parse(written);
    const Json canonical = e.to_json();
    const Experiment again = Experiment::parse(canonical);
    EXPECT_TRUE(again == e);
    EXPECT_EQ(again.to_json(), canonical);
    EXPECT_TRUE(keeps_every_value(canonical, grid_as_list(written)));
    EXPECT_EQ(e.name, name);
    EXPECT_GT(e.cost().work, 0.0);
  }
}

TEST(ExperimentConfig, HandWrittenConfigsOfEveryKindRoundTrip) {
  for (const Json& written : hand_written()) {
    SCOPED_TRACE(written["kind"].get<std::string>());
    const Experiment e = Experiment::parse(written);
    EXPECT_EQ(e.seed, 9u);
    EXPECT_EQ(e.runs, 3);
    EXPECT_EQ(e.threads, 2);
    EXPECT_EQ(e.description, "every field away from its default");
    const Json canonical = e.to_json();
    EXPECT_TRUE(keeps_every_value(canonical, written));
    EXPECT_TRUE(Experiment::parse(canonical) == e);
    EXPECT_EQ(Experiment::parse(canonical).to_json(), canonical);
  }
}

// equality sees a change in any block, common or kind-specific, down to nested fields
TEST(ExperimentConfig, EqualityNoticesEveryBlock) {
  const std::vector<Json> configs = hand_written();
  const std::vector<std::vector<std::string>> paths = {
      {"seed"}, {"reservoir", "leak_rate"}, {"readout", "ridge", "jitter"}, {"readout", "free_run_training", "horizon"},
      {"preprocessing", "noise", "first_step"}};
  for (const Json& base : configs) {
    const Experiment e = Experiment::parse(base);
    for (const auto& path : paths) {
      Json j = base;
      Json* v = &j;
      for (const std::string& k : path) v = &(*v)[k];
      if (v->is_number_integer()) *v = v->get<long long>() + 1;
      else *v = v->get<double>() * 0.9;
      EXPECT_FALSE(Experiment::parse(j) == e) << base["kind"] << " " << path.back();
    }
  }
  // kind-specific blocks
  auto changed = [&](int i, const std::vector<std::string>& path, const Json& value) {
    Json j = configs[static_cast<std::size_t>(i)];
    Json* v = &j;
    for (const std::string& k : path) v = &(*v)[k];
    *v = value;
    return !(Experiment::parse(j) == Experiment::parse(configs[static_cast<std::size_t>(i)]));
  };
  EXPECT_TRUE(changed(0, {"closed_loop", "path_every"}, 6));
  EXPECT_TRUE(changed(0, {"protocol", "arm_tolerance"}, 61));
  EXPECT_TRUE(changed(1, {"protocol", "feedback_noise"}, 0.02));
  EXPECT_TRUE(changed(2, {"broken", "k"}, Json{0, 3, 6}));
  EXPECT_TRUE(changed(3, {"map", "coverage_step"}, 9));
  EXPECT_TRUE(changed(4, {"dream", "windows"}, Json{51, 300}));
}

TEST(ExperimentConfig, ErrorsNameTheField) {
  // the config with `value` at `path`, and the field its parse error names
  auto with = [](Json j, const std::vector<std::string>& path, const Json& value) {
    Json* v = &j;
    for (const std::string& k : path) v = &(*v)[k];
    *v = value;
    return test_util::error_field(j);
  };
  const std::vector<std::pair<std::vector<std::string>, Json>> every_kind = {
      {{"bogus"}, 1},                    // unknown keys
      {{"readout", "bogus"}, 1},
      {{"runs"}, "many"},                // wrong types
      {{"reservoir", "size"}, "big"},
      {{"readout", "cv", "folds"}, true},
      {{"preprocessing", "noise", "clip"}, 3}};
  const std::vector<Json> c = hand_written();
  for (const Json& base : c) {
    for (const auto& [path, value] : every_kind) {
      std::string field = path[0];
      for (std::size_t i = 1; i < path.size(); ++i) field += "." + path[i];
      EXPECT_EQ(with(base, path, value), field) << base["kind"];
    }
  }
  EXPECT_EQ(with(c[0], {"protocol", "folds"}, "x"), "protocol.folds");
  EXPECT_EQ(with(c[0], {"closed_loop", "bogus"}, 1), "closed_loop.bogus");
  EXPECT_EQ(with(c[1], {"protocol", "warmup"}, "x"), "protocol.warmup");
  EXPECT_EQ(with(c[2], {"broken", "k"}, "x"), "broken.k");
  EXPECT_EQ(with(c[3], {"split", "train"}, "x"), "split.train");
  EXPECT_EQ(with(c[4], {"dream", "steps"}, true), "dream.steps");
}

TEST(ExperimentConfig, ANameTooLongForTheFileSystemIsNotFound) {
  // longer than NAME_MAX: std::filesystem would throw filesystem_error (found by fuzz_configs)
  for (const std::string& name : {std::string(300, 'x'), std::string(300, 'x') + ".json"}) {
    try {
      (void)read_experiment(name);
      FAIL() << name;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kNotFound);
      EXPECT_EQ(e.field(), "experiment");
    }
  }
}

TEST(ExperimentConfig, ResultDocumentCarriesTheCanonicalConfig) {
  Json j = read_experiment("map_e4");
  j["runs"] = 1;
  j["simulation"]["steps"] = 60000;
  j["split"] = {{"train", 600}, {"test", 200}, {"washout", 50}};
  j["reservoir"]["size"] = 40;
  j["readout"]["cv"]["lambda_count"] = 2;
  const Experiment e = Experiment::parse(j);
  const Json res = test_util::run(j, 1);
  EXPECT_EQ(res["config"], e.to_json());
  EXPECT_TRUE(Experiment::parse(res["config"]) == e);
  // the typed and the JSON entry points give the same numbers
  ExecutionContext ctx(1);
  RunContext rc;
  rc.ctx = &ctx;
  EXPECT_EQ(run_experiment(e, rc)["per_run"], res["per_run"]);
}

// ---- cost ----------------------------------------------------------------------------------------

// The memory estimate of a whole experiment is within 2x of its measured peak, at three lengths
// of the recording (the data dominates: the recording, its noisy copy and the resampled stream).
TEST(ExperimentCost, PeakMemoryIsWithinTwiceTheMeasuredPeak) {
  for (int steps : {150000, 300000, 600000}) {
    Json j = read_experiment("localisation_e4");
    j["runs"] = 1;
    j["threads"] = 1;
    j["simulation"]["steps"] = steps;
    j["reservoir"]["size"] = 50;
    j["protocol"]["train_samples"] = 600;
    j["protocol"]["test_samples"] = 200;
    const Experiment e = Experiment::parse(j);
    const double estimate = e.cost().peak_bytes;
    const double measured = testing_rss::child_peak_growth([&] {
      ExecutionContext ctx(1);
      RunContext rc;
      rc.ctx = &ctx;
      (void)run_experiment(e, rc);
    });
    std::printf("[ estimate ] localisation, %d raw steps: estimated %.1f MB (%s), measured peak growth %.1f MB\n", steps,
                estimate / 1e6, e.cost().dominant_memory_field().c_str(), measured / 1e6);
    ASSERT_GT(measured, 0);
    EXPECT_LT(estimate, 2.0 * measured) << steps;
    EXPECT_GT(estimate, 0.5 * measured) << steps;
    EXPECT_EQ(e.cost().dominant_memory_field(), "simulation.steps");
  }
}

// ---- the one readout-options reader --------------------------------------------------------------

TEST(ReadoutOptionsPaths, EmptyBlockGivesTheDocumentedDefaults) {
  const esn::ReadoutOptions d = esn::ReadoutOptions::from_json(Json::object());
  EXPECT_TRUE(d == esn::ReadoutOptions{});
  EXPECT_EQ(d.precision, esn::Precision::kDouble);
  EXPECT_EQ(d.cv.lambdas.size(), 10u);
  EXPECT_EQ(d.cv.lambdas, esn::CvOptions::log_grid(1e-8, 10.0, 10));
  const esn::ReadoutOptions fixed = esn::ReadoutOptions::from_json(Json{{"cv", nullptr}});
  EXPECT_TRUE(fixed.cv.lambdas.empty());
  EXPECT_TRUE(esn::ReadoutOptions::from_json(fixed.to_json()) == fixed);
}

// The same "readout" block through the engine reader, the trainer-options reader and an
// experiment config gives one value.
TEST(ReadoutOptionsPaths, EngineAndExperimentReadersAgree) {
  for (bool output : {false, true}) {
    const Json block = readout_block(output);
    const esn::ReadoutOptions engine = esn::ReadoutOptions::from_json(block, "readout");
    const esn::TrainOptions train = esn::TrainOptions::from_json(block, "readout");
    EXPECT_TRUE(static_cast<const esn::ReadoutOptions&>(train) == engine);
    // an experiment of every kind that takes this block
    for (const Json& c : hand_written()) {
      if (c["readout"] != block) continue;
      const Json through_experiment = Experiment::parse(c).to_json()["readout"];
      EXPECT_EQ(through_experiment, engine.to_json()) << c["kind"];
      EXPECT_TRUE(esn::ReadoutOptions::from_json(through_experiment, "readout") == engine) << c["kind"];
    }
  }
  // and the empty block: an experiment's defaults are the engine's
  Json loc = localisation_fields(common("localisation"), true);
  loc.erase("readout");
  EXPECT_EQ(Experiment::parse(loc).to_json()["readout"], esn::ReadoutOptions{}.to_json());
}

// The server's train job reads its "readout" block with esn::TrainOptions::from_json (branch
// `server`); this checks that reader against the engine's on a train request's block. Once the
// server is merged, extend it with the options server::prepare_job builds from a request body.
TEST(ReadoutOptionsPaths, ServerTrainJobBlock) {
  const Json request_readout = {{"features", {{"output", true}}}, {"cv", {{"lambda_count", 4}, {"lambda_min", 1e-6}, {"lambda_max", 1}}},
                                {"block_rows", 128}};
  const esn::TrainOptions t = esn::TrainOptions::from_json(request_readout, "readout");
  Json readout_only = request_readout;
  readout_only.erase("block_rows");
  EXPECT_TRUE(static_cast<const esn::ReadoutOptions&>(t) == esn::ReadoutOptions::from_json(readout_only, "readout"));
  EXPECT_EQ(t.block_rows, 128);
  EXPECT_EQ(t.precision, esn::Precision::kDouble);
  try {
    esn::TrainOptions::from_json(Json{{"block_rows", 128}, {"bogus", 1}}, "readout");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "readout.bogus");
  }
}

}  // namespace
}  // namespace rcnav::exp
