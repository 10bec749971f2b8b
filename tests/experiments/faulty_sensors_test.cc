// Tests of the faulty-sensor kind (experiments/src/faulty_sensors.cc): config validation and a
// reduced Fig. 7 run (Setup 2 degrades as sensors break, Setup 4 much less; same numbers with 1
// and 2 threads). The substituted model itself is checked against a plain loop in
// localisation_test.cc; broken_sensor_nmse against its closed form here.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "experiments/experiment_test_util.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/faulty_sensors.h"
#include "rcnav/data/dataset.h"

namespace rcnav::exp {
namespace {

using test_util::error_field;
using test_util::run;

TEST(FaultySensorsConfig, PresetValidatesAndErrorsNameTheField) {
  Json c = load_experiment("faulty_sensors_e5");
  EXPECT_EQ(c["broken"]["k"].size(), 18u);
  c["broken"]["k"] = Json::array({0, 18});
  EXPECT_EQ(error_field(c), "broken.k[1]");
  c["broken"]["k"] = Json::array({3, 2});
  EXPECT_EQ(error_field(c), "broken.k[1]");
  c["broken"] = Json{{"k", Json::array({1})}, {"sensors", 2}};
  EXPECT_EQ(error_field(c), "broken.sensors");
  c = load_experiment("faulty_sensors_e5");
  c["readout"]["precision"] = "half";
  EXPECT_EQ(error_field(c), "readout.precision");
}

// Setup 4's error on its broken sensors: desired sensor s reads t (t = 0 .. n-1, variance
// (n² - 1) / 12), the prediction is off by a constant c_s, so its NMSE is c_s² / ((n² - 1) / 12);
// the pose columns and the working sensors do not count.
TEST(FaultySensorsErrors, BrokenSensorNmseIsTheOffsetOverTheVariance) {
  const int n = 10, mp = 3, stride = mp + data::kSensors;
  std::vector<double> desired(static_cast<std::size_t>(n) * stride, 0.0), predicted = desired;
  for (int t = 0; t < n; ++t) {
    for (int j = 0; j < stride; ++j) {
      desired[t * stride + j] = t;
      predicted[t * stride + j] = t + 100.0;  // every column wrong ...
    }
    predicted[t * stride + mp + 2] = t + 0.5;   // ... except the broken sensors' offsets
    predicted[t * stride + mp + 9] = t - 2.0;
  }
  const double var = (n * n - 1) / 12.0;
  EXPECT_DOUBLE_EQ(loc::broken_sensor_nmse(predicted.data(), desired.data(), n, stride, mp, {2}), 0.25 / var);
  EXPECT_DOUBLE_EQ(loc::broken_sensor_nmse(predicted.data(), desired.data(), n, stride, mp, {2, 9}),
                   (0.25 / var + 4.0 / var) / 2.0);
  EXPECT_TRUE(std::isnan(loc::broken_sensor_nmse(predicted.data(), desired.data(), n, stride, mp, {})));
}

Json reduced() {
  Json c = load_experiment("faulty_sensors_e5");
  c["runs"] = 3;
  c["reservoir"]["size"] = 300;
  c["protocol"]["train_samples"] = 1500;
  c["protocol"]["test_samples"] = 300;
  c["protocol"]["washout"] = 30;
  c["protocol"]["warmup"] = 30;
  c["simulation"]["steps"] = (1500 + 300) * 50 + 100;
  c["readout"]["cv"]["lambda_count"] = 4;
  c["broken"]["k"] = Json::array({0, 6, 12});
  return c;
}

TEST(FaultySensorsReduced, Setup4CopesWhereSetup2Degrades) {
  Json c = reduced();
  Json a = run(c, 1);
  Json b = run(c, 2);
  EXPECT_EQ(a["per_run"], b["per_run"]);
  EXPECT_EQ(a["metrics"], b["metrics"]);
  const Json& curve = a["metrics"]["curve"];
  ASSERT_EQ(curve.size(), 3u);
  auto mean = [&](int i, const char* s) { return curve[i][s]["mean"].get<double>(); };
  // Setup 2 degrades as sensors break
  EXPECT_GT(mean(2, "setup2"), mean(0, "setup2"));
  // with 12 broken sensors Setup 4 (predicting them) beats Setup 2 (reading 0)
  EXPECT_LT(mean(2, "setup4"), mean(2, "setup2"));
  // and its increase over k = 0 is smaller than Setup 2's
  EXPECT_LT(mean(2, "setup4") - mean(0, "setup4"), mean(2, "setup2") - mean(0, "setup2"));
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(std::isfinite(mean(i, "setup4")));
}

// Both modes come from the same readouts: with no broken sensor, Setup 2's one-step and free-run
// errors (the substituted model in the engine's mixed mode) equal the localisation kind's (the
// engine's evaluate()) on the same data, reservoirs and readouts, run by run; Fig. 7 draws both
// setups in both modes against k.
TEST(FaultySensorsReduced, BothModesAtKZeroEqualTheLocalisationKind) {
  Json c = reduced();
  c["runs"] = 2;
  c["readout"]["precision"] = "double";
  c["broken"]["k"] = Json::array({0, 6});
  const Json a = run(c, 2);
  Json l = c;
  l.erase("broken");
  l["kind"] = "localisation";
  const Json b = run(l, 2);
  for (int r = 0; r < 2; ++r) {
    const Json& fr = a["per_run"][r];
    const Json& lr = b["per_run"][r];
    const double os = lr["one_step"]["nmse"].get<double>(), fe = lr["free_run"]["nmse"].get<double>();
    EXPECT_NEAR(fr["nmse_setup2_one_step"][0].get<double>(), os, 1e-9 * os) << r;
    EXPECT_NEAR(fr["nmse_setup2"][0].get<double>(), fe, 1e-7 * fe) << r;
    EXPECT_EQ(fr["nmse_setup4_one_step"].size(), 2u);
  }
  const Json& curve = a["metrics"]["curve"];
  for (const char* key : {"setup2", "setup4", "setup2_one_step", "setup4_one_step"}) {
    EXPECT_TRUE(curve[0].contains(key)) << key;
    EXPECT_EQ(a["arrays"][std::string(key) + "_mean"].size(), 2u) << key;
  }
  EXPECT_TRUE(curve[1].contains("setup4_broken_sensor_nmse_one_step"));
  EXPECT_FALSE(curve[0].contains("setup4_broken_sensor_nmse_one_step"));  // nothing broken at k = 0
  const auto figs = find_kind("faulty_sensors").figures(a);
  const std::string& svg = figs.at("curves");
  for (const char* label : {"Setup 2 (broken sensors read 0), free run", "Setup 2 (broken sensors read 0), one step",
                            "Setup 4 (broken sensors predicted), free run", "Setup 4 (broken sensors predicted), one step"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
  const std::string md = find_kind("faulty_sensors").report_markdown(a);
  EXPECT_NE(md.find("| k | Setup 2, one step | Setup 2, free run | Setup 4, one step | Setup 4, free run |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("from the zero state at the first test row, 30 warm-up steps"), std::string::npos) << md;
}

}  // namespace
}  // namespace rcnav::exp
