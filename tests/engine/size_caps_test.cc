// The readers' hard caps on size fields (core/size_check.h): above a cap Error(kLimit) naming the
// field, checked before anything is built from the value; below a minimum Error(kInvalidArgument).
#include <gtest/gtest.h>

#include <chrono>

#include "peak_rss.h"
#include "rcnav/esn/cv.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"

namespace rcnav::esn {
namespace {

template <class F>
void expect_code(F read, const std::string& field, ErrorCode code) {
  try {
    read();
    ADD_FAILURE() << "accepted; expected an error naming " << field;
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_EQ(e.code(), code) << e.what();
  }
}

TEST(SizeCaps, LambdaCountIsCheckedBeforeTheGridIsBuilt) {
  const Json j = {{"lambda_count", 1'000'000'000}};  // 8 GB of grid
  const auto t0 = std::chrono::steady_clock::now();
  const double growth = testing_rss::child_peak_growth([&] {
    try {
      (void)CvOptions::from_json(j, "cv");
    } catch (const Error&) {
    }
  });
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  EXPECT_GE(growth, 0.0);
  EXPECT_LT(growth, 50e6);
  expect_code([&] { (void)CvOptions::from_json(j, "cv"); }, "cv.lambda_count", ErrorCode::kLimit);
  expect_code([&] { (void)CvOptions::from_json({{"lambda_count", CvOptions::kMaxLambdas + 1}}, "cv"); },
              "cv.lambda_count", ErrorCode::kLimit);
  EXPECT_EQ(CvOptions::from_json({{"lambda_count", CvOptions::kMaxLambdas}}, "cv").lambdas.size(),
            static_cast<std::size_t>(CvOptions::kMaxLambdas));
  expect_code([&] { (void)CvOptions::from_json({{"lambda_count", 0}}, "cv"); }, "cv.lambda_count",
              ErrorCode::kInvalidArgument);
  expect_code([&] { (void)CvOptions::from_json({{"lambdas", std::vector<double>(1001, 1.0)}}, "cv"); }, "cv.lambdas",
              ErrorCode::kLimit);
  expect_code([&] { (void)CvOptions::from_json({{"folds", 1001}}, "cv"); }, "cv.folds", ErrorCode::kLimit);
  expect_code([&] { (void)CvOptions::from_json({{"folds", 1}}, "cv"); }, "cv.folds", ErrorCode::kInvalidArgument);
  // through the readout block
  expect_code([&] { (void)ReadoutOptions::from_json({{"cv", j}}); }, "readout.cv.lambda_count", ErrorCode::kLimit);
}

TEST(SizeCaps, ReservoirAndReadoutSizes) {
  expect_code([] { (void)ReservoirParams::from_json({{"size", 20001}}); }, "reservoir.size", ErrorCode::kLimit);
  expect_code([] { (void)ReservoirParams::from_json({{"size", 0}}); }, "reservoir.size", ErrorCode::kInvalidArgument);
  expect_code([] { (void)ReservoirParams::from_json({{"inputs", 100001}}); }, "reservoir.inputs", ErrorCode::kLimit);
  expect_code([] { (void)ReadoutOptions::from_json({{"free_run_training", {{"rounds", 1001}}}}); },
              "readout.free_run_training.rounds", ErrorCode::kLimit);
  expect_code([] { (void)ReadoutOptions::from_json({{"free_run_training", {{"horizon", 1'000'001}}}}); },
              "readout.free_run_training.horizon", ErrorCode::kLimit);
  expect_code([] { (void)ReadoutOptions::from_json({{"free_run_training", {{"horizon", 0}}}}); },
              "readout.free_run_training.horizon", ErrorCode::kInvalidArgument);
  expect_code([] { (void)ReadoutOptions::from_json({{"free_run_steps", 100'000'001}}); }, "readout.free_run_steps",
              ErrorCode::kLimit);
}

}  // namespace
}  // namespace rcnav::esn
