// The "path" kind (Setup (d)) in a reduced form: short data, small reservoirs, two runs; the
// qualitative findings that survive the reduction, determinism across thread counts, validation.
#include <gtest/gtest.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/exp/experiment.h"
#include "experiments/experiment_test_util.h"

namespace rcnav::exp {
namespace {

Json reduced() {
  Json c = load_experiment("path_e4");
  c["runs"] = 2;
  c["simulation"]["steps"] = 30 * 1300;
  c["split"] = {{"train", 900}, {"test", 300}, {"washout", 30}};
  c["dream"] = {{"steps", 600}, {"pose_threshold", 100}, {"windows", {50, 300}}, {"visit_radius", 150}};
  c["reservoir"]["size"] = 200;
  c["readout"]["cv"]["lambda_count"] = 3;
  return c;
}

using test_util::run;
using test_util::error_field;


TEST(PathKind, ReducedDreamAndTeacherForcedVariants) {
  Json r = run(reduced(), 2);
  const Json& m = r["metrics"];
  ASSERT_EQ(r["per_run"].size(), 2u);
  // the dream starts from the training state at the true pose: its first step is close
  EXPECT_GE(m["steps_close"]["min"].get<double>(), 1.0);
  // forcing the sensors localises better than dreaming the pose
  EXPECT_LT(m["force_sensors_mean_pose_error"]["max"].get<double>(), m["mean_pose_error"]["min"].get<double>());
  EXPECT_GT(m["dream_map"]["within"]["n"].get<int>(), 0);
  EXPECT_EQ(r["arrays"]["dream_path"]["x"].size(), 600u);
  const auto& k = find_kind("path");
  EXPECT_NE(k.report_markdown(r).find("dream"), std::string::npos);
  auto figs = k.figures(r);
  EXPECT_EQ(figs.size(), 3u);
  EXPECT_NE(figs["path"].find("<svg"), std::string::npos);
}

TEST(PathKind, SameNumbersWithOneAndTwoThreads) {
  Json c = reduced();
  c["reservoir"]["size"] = 100;
  Json a = run(c, 1), b = run(c, 2);
  EXPECT_EQ(a["per_run"].dump(), b["per_run"].dump());
  EXPECT_EQ(a["arrays"]["dream_path"].dump(), b["arrays"]["dream_path"].dump());
}

TEST(PathKind, ValidationNamesTheField) {
  Json c = load_experiment("path_e4");
  EXPECT_EQ(c["runs"], 30);
  EXPECT_EQ(load_experiment("path_e4_arms")["environment"], "e4_arms");  // the geometry-sensitivity preset loads
  {
    // the periodic-target-order diagnostic: path_e4 with only the environment changed
    Json cyc = load_experiment("path_e4_cycle");
    EXPECT_EQ(cyc["environment"], "e4_cycle");
    EXPECT_EQ(error_field(cyc), "(no error)");
    Json base = c;
    for (const char* k : {"name", "description", "environment"}) {
      cyc.erase(k);
      base.erase(k);
    }
    EXPECT_EQ(cyc, base);
  }
  {
    // the beyond-the-paper row: sin/cos heading, fixed λ, free-run training, 10 reservoirs; the
    // rest is path_e4
    Json frt = load_experiment("path_e4_free_run_training");
    EXPECT_EQ(error_field(frt), "(no error)");
    EXPECT_EQ(frt["heading"], "sincos");
    EXPECT_EQ(frt["readout"]["free_run_training"]["rounds"], 30);
    Json base = c;
    for (Json* j : {&frt, &base}) {
      for (const char* k : {"name", "description", "runs", "heading"}) j->erase(k);
      for (const char* k : {"cv", "ridge", "free_run_training"}) (*j)["readout"].erase(k);
    }
    EXPECT_EQ(frt, base);
    // its validated variant: path_e4's λ grid and validation instead of the fixed λ
    Json val = load_experiment("path_e4_free_run_training_validated");
    EXPECT_EQ(error_field(val), "(no error)");
    EXPECT_EQ(val["readout"]["cv"], c["readout"]["cv"]);
    EXPECT_TRUE(val["readout"]["free_run_training"]["validate_candidates"].get<bool>());
    Json fixed = load_experiment("path_e4_free_run_training");
    for (Json* j : {&val, &fixed}) {
      for (const char* k : {"name", "description"}) j->erase(k);
      for (const char* k : {"cv", "ridge"}) (*j)["readout"].erase(k);
      (*j)["readout"]["free_run_training"].erase("validate_candidates");
    }
    EXPECT_EQ(val, fixed);
  }
  Json bad = c;
  bad["dream"]["steps"] = 10;  // shorter than the test window
  EXPECT_EQ(error_field(bad), "dream.steps");
  bad = c;
  bad["dream"]["windows"] = {200, 5000};
  EXPECT_EQ(error_field(bad), "dream.windows[1]");
  bad = c;
  bad["heading"] = "degrees";
  EXPECT_EQ(error_field(bad), "heading");
  bad = c;
  bad["dream"]["pose_treshold"] = 1;
  EXPECT_EQ(error_field(bad), "dream.pose_treshold");
  bad = c;
  bad["reservoir"]["outputs"] = 20;
  EXPECT_EQ(error_field(bad), "reservoir.outputs");
  bad = c;
  bad["simulation"] = {{"episodes", 10}};
  EXPECT_EQ(error_field(bad), "simulation.steps");
}

}  // namespace
}  // namespace rcnav::exp
