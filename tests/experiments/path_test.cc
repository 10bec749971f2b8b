// The "path" kind (Setup (d)) in a reduced form: short data, small reservoirs, two runs; the
// qualitative findings that survive the reduction, determinism across thread counts, validation.
#include <cmath>

#include <gtest/gtest.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/exp/experiment.h"
#include "experiments/experiment_test_util.h"
#include "experiments/plain_loop.h"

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

// The one step and the dream come from the same trained readouts: each run's one-step (all 20
// outputs teacher-forced) and dream (free run) NMSE of the sensors and the pose and mean position
// error over the test rows equal those of a plain dense loop continuing the kind's own reservoirs
// and readouts from x(train) (the data rebuilt through the public steps).
TEST(PathKind, OneStepAndDreamEqualAPlainLoopOverTheSameReadouts) {
  Json c = reduced();
  c["split"] = {{"train", 900}, {"test", 150}, {"washout", 30}};
  c["dream"] = {{"steps", 200}, {"pose_threshold", 100}, {"windows", {50, 150}}, {"visit_radius", 150}};
  c["reservoir"]["size"] = 80;
  c["readout"]["precision"] = "double";
  const Json res = run(c, 2);
  ExecutionContext ctx(2);
  const test_util::RecordedRun rr = test_util::recorded_run(c, ctx);
  const data::ChannelMatrix y =
      data::channel_matrix(rr.ds, {"distance", "x_norm", "y_norm", "heading_norm"}, rr.cmo);
  const int O = static_cast<int>(y.cols);
  ASSERT_EQ(O, 20);
  const test_util::TrainedReservoirs t =
      test_util::train_like_the_kind(c, 0, O, {nullptr, y.data.data(), static_cast<int>(y.rows)}, ctx);
  const std::vector<esn::Reservoir>& rs = t.res;
  const std::vector<esn::TrainedReadout>& tr = t.trained;
  const std::size_t r0 = 901, rows = 150;
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Map<const RowMat> desired(y.data.data() + r0 * O, rows, O);
  const data::PoseTransform& tf = *rr.cmo.pose;
  for (int k = 0; k < 2; ++k) {
    const Json& pr = res["per_run"][k];
    for (const bool one_step : {true, false}) {
      const std::vector<double> pred =
          test_util::plain_continuation(rs[k], tr[k].readout, nullptr, y.data.data(), 900, 1050,
                                        tr[k].final_states.back(), one_step);
      const Eigen::Map<const RowMat> P(pred.data(), rows, O);
      const double sensors = esn::compute_errors(P.leftCols(sim::kSensors), desired.leftCols(sim::kSensors)).nmse_mean;
      const double pose = esn::compute_errors(P.rightCols(3), desired.rightCols(3)).nmse_mean;
      double err = 0;
      for (std::size_t s = 0; s < rows; ++s)
        err += std::hypot(tf.world_x(P(s, 17)) - rr.ds.x[r0 + s], tf.world_y(P(s, 18)) - rr.ds.y[r0 + s]) / rows;
      const Json& m = pr[one_step ? "one_step" : "free_run"];
      const double tol = one_step ? 1e-9 : 1e-7;
      EXPECT_NEAR(m["test_nmse"]["sensors"].get<double>(), sensors, tol * sensors) << k << one_step;
      EXPECT_NEAR(m["test_nmse"]["pose"].get<double>(), pose, tol * pose) << k << one_step;
      EXPECT_NEAR(m["mean_pose_error"].get<double>(), err, tol * err) << k << one_step;
    }
    // the top level is the dream's; the two modes really differ (at this size, N = 80 on 900
    // training samples, not in the presets' direction: one step 560 against the dream's 380 d.u.;
    // path_e4 gives 118 against 733)
    EXPECT_EQ(pr["mean_pose_error"], pr["free_run"]["mean_pose_error"]) << k;
    EXPECT_EQ(pr["dream_nmse"]["50"]["pose"], pr["free_run"]["nmse"]["50"]["pose"]) << k;
    const double os = pr["one_step"]["mean_pose_error"].get<double>(), fr = pr["free_run"]["mean_pose_error"].get<double>();
    EXPECT_GT(std::abs(os - fr), 0.1 * fr) << k;
  }
  const Json& m = res["metrics"];
  EXPECT_EQ(m["mean_pose_error"], m["free_run"]["mean_pose_error"]);
  EXPECT_EQ(m["steps_close"], m["free_run"]["steps_close"]);
  EXPECT_TRUE(m["one_step"]["nmse"].contains("150"));
  const std::string md = find_kind("path").report_markdown(res);
  EXPECT_NE(md.find("| measure | one step (teacher-forced, the reference) | dream (free run) |"), std::string::npos) << md;
  EXPECT_NE(md.find("from the training state x(900)"), std::string::npos) << md;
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
