#include "rcnav/core/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rcnav {

TEST(Rng, KeysAreDistinctAndCounterBased) {
  EXPECT_NE(make_key(1, 0, 0), make_key(1, 0, 1));
  EXPECT_NE(make_key(1, 1, 0), make_key(1, 0, 1));
  EXPECT_NE(make_key(1), make_key(2));
  RngStream a(make_key(7, 3)), b(make_key(7, 3));
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
  RngStream c(make_key(7, 3));
  EXPECT_EQ(c.at(5), RngStream(make_key(7, 3)).at(5));
}

TEST(Rng, UniformAndNormalMoments) {
  RngStream r(make_key(42));
  const int n = 200000;
  double s = 0, s2 = 0, ns = 0, ns2 = 0, ns4 = 0;
  for (int i = 0; i < n; ++i) {
    double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    s += u;
    s2 += u * u;
    double z = r.normal();
    ns += z;
    ns2 += z * z;
    ns4 += z * z * z * z;
  }
  // closed forms: U(0,1) mean 1/2, var 1/12; N(0,1) mean 0, var 1, fourth moment 3
  EXPECT_NEAR(s / n, 0.5, 0.005);
  EXPECT_NEAR(s2 / n - 0.25, 1.0 / 12, 0.002);
  EXPECT_NEAR(ns / n, 0.0, 0.01);
  EXPECT_NEAR(ns2 / n, 1.0, 0.01);
  EXPECT_NEAR(ns4 / n, 3.0, 0.06);
}

TEST(Rng, BelowIsInRangeAndRoughlyUniform) {
  RngStream r(make_key(9));
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 70000; ++i) {
    auto v = r.below(7);
    ASSERT_LT(v, 7u);
    counts[v]++;
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);
}

}  // namespace rcnav
