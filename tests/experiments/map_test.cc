// The "map" kind (Setup (c)) in a reduced form: short data, small reservoirs, two runs; the
// qualitative findings that survive the reduction, determinism across thread counts, validation.
#include <gtest/gtest.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/exp/experiment.h"
#include "experiments/experiment_test_util.h"

namespace rcnav::exp {
namespace {

// A reduced map_e4: 600 training / 300 test samples at 1/30, N = 150, 2 runs.
Json reduced(const std::string& preset) {
  Json c = load_experiment(preset);
  c["runs"] = 2;
  c["simulation"]["steps"] = 30 * 1000;
  c["split"] = {{"train", 600}, {"test", 300}, {"washout", 30}};
  c["reservoir"]["size"] = 150;
  c["readout"]["cv"]["lambda_count"] = 3;
  return c;
}

using test_util::run;
using test_util::error_field;


TEST(MapKind, PresetsValidate) {
  for (const char* p : {"map_e4", "map_e4_arms", "map_e5_pose", "map_e5_location", "map_e4_targets_colour", "map_e4_targets_nocolour"}) {
    Json c = load_experiment(p);
    EXPECT_EQ(c["kind"], "map") << p;
    EXPECT_EQ(c["runs"], 30) << p;
  }
}

TEST(MapKind, ReducedE4LearnsTheMap) {
  Json r = run(reduced("map_e4"), 2);
  const Json& m = r["metrics"];
  // the recorded noise-free readings, projected from the true pose, lie on the walls
  EXPECT_GT(m["clean_map"]["within"].get<double>(), 0.99);
  // sensor noise (sigma 0.03 of the 300 d.u. range = 9 d.u.) spreads the real map by a few d.u.
  EXPECT_LT(m["real_map"]["within"].get<double>(), m["clean_map"]["within"].get<double>());
  EXPECT_GT(m["real_map"]["mean"].get<double>(), 3.0);
  EXPECT_LT(m["real_map"]["mean"].get<double>(), 12.0);
  // the readout beats the mean predictor teacher-forced, and the generated map (free-running sensors, true pose)
  // puts a share of its points on the walls and covers most of the outline the robot saw
  EXPECT_LT(m["train_nmse"]["max"].get<double>(), 1.0);
  EXPECT_GT(m["generated_map"]["within"]["min"].get<double>(), 0.1);
  EXPECT_GT(m["generated_map"]["coverage"]["min"].get<double>(), 0.5);
  EXPECT_GT(m["generated_map"]["points"]["min"].get<double>(), 100.0);
  ASSERT_EQ(r["per_run"].size(), 2u);
  EXPECT_TRUE(r["arrays"].contains("generated_map"));
  // the report and the figures render
  const auto& k = find_kind("map");
  EXPECT_NE(k.report_markdown(r).find("generated"), std::string::npos);
  auto figs = k.figures(r);
  EXPECT_EQ(figs.size(), 2u);
  EXPECT_NE(figs["generated_map"].find("<svg"), std::string::npos);
}

TEST(MapKind, SameNumbersWithOneAndTwoThreads) {
  Json c = reduced("map_e4");
  c["runs"] = 2;
  c["split"]["test"] = 100;
  Json a = run(c, 1), b = run(c, 2);
  EXPECT_EQ(a["per_run"].dump(), b["per_run"].dump());
  EXPECT_EQ(a["arrays"]["generated_map"].dump(), b["arrays"]["generated_map"].dump());
}

TEST(MapKind, LocationInputsRun) {
  Json c = reduced("map_e5_location");
  c["simulation"]["steps"] = 50 * 1000;
  c["reservoir"]["size"] = 120;
  Json r = run(c, 2);
  // one-hot width = 1 + the largest location id of e5
  EXPECT_GE(r["metrics"]["inputs"].get<int>(), 30);
  EXPECT_LT(r["metrics"]["test_nmse_clean"]["max"].get<double>(), 1.5);
}

// Fig. 11: on the e4_targets data (extra targets, motor noise) the colour sensors as extra inputs
// give better sensor predictions and a map closer to the walls than the pose alone.
TEST(MapKind, ColourInputsImproveTheFig11Map) {
  auto small = [](Json c) {
    c["runs"] = 2;
    c["simulation"]["steps"] = 30 * 1203;
    c["split"] = {{"train", 900}, {"test", 300}, {"washout", 30}};
    c["reservoir"]["size"] = 200;
    c["readout"]["cv"]["lambda_count"] = 3;
    return c;
  };
  Json with = run(small(load_experiment("map_e4_targets_colour")), 2);
  Json without = run(small(load_experiment("map_e4_targets_nocolour")), 2);
  EXPECT_EQ(with["metrics"]["inputs"].get<int>(), 3 + 17);
  EXPECT_EQ(without["metrics"]["inputs"].get<int>(), 3);
  EXPECT_LT(with["metrics"]["test_nmse"]["mean"].get<double>(), without["metrics"]["test_nmse"]["mean"].get<double>());
  EXPECT_LT(with["metrics"]["generated_map"]["p90"]["mean"].get<double>(),
            without["metrics"]["generated_map"]["p90"]["mean"].get<double>());
}

TEST(MapKind, ValidationNamesTheField) {
  Json c = load_experiment("map_e4");
  Json bad = c;
  bad["split"]["trian"] = 5;
  EXPECT_EQ(error_field(bad), "split.trian");
  bad = c;
  bad["inputs"] = {"x_norm", "colr"};
  EXPECT_EQ(error_field(bad), "inputs[1]");
  bad = c;
  bad["inputs"] = {"distance_17"};
  EXPECT_EQ(error_field(bad), "inputs[0]");
  bad = c;
  bad["map"]["tolerance"] = -1;
  EXPECT_EQ(error_field(bad), "map.tolerance");
  bad = c;
  bad["simulation"]["steps"] = 3000;
  EXPECT_EQ(error_field(bad), "simulation.steps");
  bad = c;
  bad["reservoir"]["inputs"] = 3;
  EXPECT_EQ(error_field(bad), "reservoir.inputs");
  bad = c;
  bad["extra"] = 1;
  EXPECT_EQ(error_field(bad), "extra");
  bad = c;
  bad["input_timing"] = "later";
  EXPECT_EQ(error_field(bad), "input_timing");
  bad = c;
  bad["split"]["washout"] = 900;
  EXPECT_EQ(error_field(bad), "split.washout");
}

}  // namespace
}  // namespace rcnav::exp
