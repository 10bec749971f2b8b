// The "map" kind (Setup (c)) in a reduced form: short data, small reservoirs, two runs; the
// qualitative findings that survive the reduction, determinism across thread counts, validation.
#include <gtest/gtest.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/map_quality.h"
#include "experiments/experiment_test_util.h"
#include "experiments/plain_loop.h"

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

// Both test modes come from the same trained readouts: each run's one-step and free-run sensor NMSE
// (against the recorded and the noise-free readings) and generated-map quality equal those of a
// plain dense loop continuing the kind's own reservoirs and readouts from x(train) over the same
// rows (the data rebuilt through the public steps: simulate, preprocess, channel_matrix,
// build_reservoirs, train_from_start).
TEST(MapKind, BothModesEqualAPlainLoopOverTheSameReadouts) {
  Json c = reduced("map_e4");
  c["split"] = {{"train", 600}, {"test", 150}, {"washout", 30}};
  c["reservoir"]["size"] = 80;
  c["readout"]["precision"] = "double";
  const Json res = run(c, 2);
  ExecutionContext ctx(2);
  const test_util::RecordedRun rr = test_util::recorded_run(c, ctx), clean = test_util::recorded_run(c, ctx, false);
  data::ChannelMatrix u = data::channel_matrix(rr.ds, {"x_norm", "y_norm", "heading_norm"}, rr.cmo);
  std::copy(u.data.begin() + 3, u.data.end(), u.data.begin());  // "input_timing": "lead": u(t) = pose of row t + 1
  const data::ChannelMatrix y = data::channel_matrix(rr.ds, {"distance"}, rr.cmo);
  const test_util::TrainedReservoirs t = test_util::train_like_the_kind(
      c, 3, sim::kSensors, {u.data.data(), y.data.data(), static_cast<int>(y.rows)}, ctx);
  const std::vector<esn::Reservoir>& rs = t.res;
  const std::vector<esn::TrainedReadout>& tr = t.trained;
  ProjectionOptions proj;
  MapQualityOptions qo;
  read_map_options(&c["map"], "map", &proj, &qo);
  proj.radius = rr.env.robot.radius;
  proj.range = rr.env.robot.range;
  const MapGeometry geo = MapGeometry::from_world(rr.env.world);
  const std::size_t r0 = 601, rows = 150;
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Map<const RowMat> desired(y.data.data() + r0 * sim::kSensors, rows, sim::kSensors);
  const Eigen::Map<const RowMat> desired_clean(clean.ds.distance.data() + r0 * sim::kSensors, rows, sim::kSensors);
  double mean_os = 0;
  for (int k = 0; k < 2; ++k) {
    const Json& pr = res["per_run"][k];
    for (const bool one_step : {true, false}) {
      const std::vector<double> pred = test_util::plain_continuation(rs[k], tr[k].readout, u.data.data(), y.data.data(),
                                                                     600, 750, tr[k].final_states.back(), one_step);
      const Eigen::Map<const RowMat> P(pred.data(), rows, sim::kSensors);
      const double nmse = esn::compute_errors(P, desired).nmse_mean;
      const double nmse_clean = esn::compute_errors(P, desired_clean).nmse_mean;
      const MapQuality q = map_quality(
          geo, project_readings(pred.data(), rr.ds.x.data() + r0, rr.ds.y.data() + r0, rr.ds.heading.data() + r0, rows, proj),
          qo);
      const Json& m = pr[one_step ? "one_step" : "free_run"];
      const double tol = one_step ? 1e-9 : 1e-7;
      EXPECT_NEAR(m["test_nmse"].get<double>(), nmse, tol * nmse) << k << one_step;
      EXPECT_NEAR(m["test_nmse_clean"].get<double>(), nmse_clean, tol * nmse_clean) << k << one_step;
      EXPECT_EQ(m["map"]["points"].get<std::size_t>(), q.points) << k << one_step;
      EXPECT_NEAR(m["map"]["mean"].get<double>(), q.mean, 1e-6 * q.mean) << k << one_step;
      EXPECT_NEAR(m["map"]["within"].get<double>(), q.within, 1e-12) << k << one_step;
      if (one_step) mean_os += q.mean / 2;
    }
    // the top level of a per-run entry is the free run's; the modes really differ (here, at N = 80
    // on 600 training samples, one step 0.65-0.68 against free run 0.97-1.05)
    EXPECT_EQ(pr["test_nmse"], pr["free_run"]["test_nmse"]) << k;
    EXPECT_EQ(pr["map"], pr["free_run"]["map"]) << k;
    EXPECT_LT(pr["one_step"]["test_nmse"].get<double>(), 0.8 * pr["free_run"]["test_nmse"].get<double>()) << k;
  }
  const Json& m = res["metrics"];
  EXPECT_NEAR(m["one_step"]["generated_map"]["mean"]["mean"].get<double>(), mean_os, 1e-6 * mean_os);
  EXPECT_EQ(m["generated_map"], m["free_run"]["generated_map"]);
  EXPECT_EQ(m["test_nmse"], m["free_run"]["test_nmse"]);
  // the report shows both modes side by side and says how they start
  const std::string md = find_kind("map").report_markdown(res);
  EXPECT_NE(md.find("| measure | one step (teacher-forced) | free run (the generated map) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| generated, one step (teacher-forced; mean ± std over runs) |"), std::string::npos) << md;
  EXPECT_NE(md.find("from the training state x(600)"), std::string::npos) << md;
  EXPECT_NE(md.find("feeds back the recorded distances of row 600"), std::string::npos) << md;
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
