// The resampling reader's hard caps (data/preprocess.h): p, q, half_length_factor and the filter
// length are bounded before any filter is designed; above a cap Error(kLimit) naming the field.
#include <gtest/gtest.h>

#include "rcnav/data/preprocess.h"

namespace rcnav::data {
namespace {

ErrorCode code_of(const Json& j, std::string* field) {
  try {
    (void)resample_options_from_json(j, "resample");
  } catch (const Error& e) {
    *field = e.field();
    return e.code();
  }
  *field = "(accepted)";
  return ErrorCode::kIo;
}

TEST(ResampleCaps, FactorsAndFilterLength) {
  std::string f;
  EXPECT_EQ(code_of({{"q", 100001}}, &f), ErrorCode::kLimit);
  EXPECT_EQ(f, "resample.q");
  EXPECT_EQ(code_of({{"p", 100001}}, &f), ErrorCode::kLimit);
  EXPECT_EQ(f, "resample.p");
  EXPECT_EQ(code_of({{"half_length_factor", 1001}}, &f), ErrorCode::kLimit);
  EXPECT_EQ(f, "resample.half_length_factor");
  // 1000 x 99991 / gcd 1 > 2^24: the filter would be 2e8 taps
  EXPECT_EQ(code_of({{"q", 99991}, {"half_length_factor", 1000}}, &f), ErrorCode::kLimit);
  EXPECT_EQ(f, "resample.q");
  // the same ratio in lowest terms is fine: 99990 / 99990 = 1
  EXPECT_EQ(code_of({{"p", 99990}, {"q", 99990}, {"half_length_factor", 1000}}, &f), ErrorCode::kIo);
  EXPECT_EQ(code_of({{"q", 0}}, &f), ErrorCode::kInvalidArgument);
  EXPECT_EQ(resample_options_from_json({{"q", 30}}, "resample").q, 30);
}

}  // namespace
}  // namespace rcnav::data
