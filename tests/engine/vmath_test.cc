// Vectorised tanh against std::tanh, normal draws against their definition and their moments.
#include "rcnav/esn/vmath.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "engine/reference_esn.h"
#include "rcnav/core/rng.h"

namespace rcnav::vmath {
namespace {

std::vector<double> grid() {
  std::vector<double> x;
  for (int i = -200000; i <= 200000; ++i) x.push_back(i * 1e-4);  // [-20, 20], step 1e-4
  for (double v : {1e-30, 1e-12, 1e-7, 3e-4, 0.55, 8.99, 9.0, 9.01, 19.4, 19.6, 25.0, 700.0, 1e300})
    x.push_back(v), x.push_back(-v);
  return x;
}

// the largest relative error of y[i] against std::tanh(x[i]) in double (absolute where tanh is 0)
template <class T>
double worst_tanh_error(const std::vector<T>& x, const std::vector<T>& y) {
  double worst = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double want = std::tanh(static_cast<double>(x[i])), got = static_cast<double>(y[i]);
    worst = std::max(worst, want == 0 ? std::abs(got) : std::abs(got - want) / std::abs(want));
  }
  return worst;
}

TEST(Vmath, TanhDoubleMatchesStdTanh) {
  const std::vector<double> x = grid();
  std::vector<double> y(x.size());
  tanh(x.data(), y.data(), x.size());
  const double worst = worst_tanh_error(x, y);
  std::printf("max relative error of vmath::tanh (double): %.3g\n", worst);
  EXPECT_LT(worst, 1e-14);
  EXPECT_EQ(y[200000], 0.0);  // tanh(0)
}

TEST(Vmath, TanhFloatMatchesStdTanh) {
  const std::vector<double> xd = grid();
  std::vector<float> x(xd.begin(), xd.end()), y(x.size());
  tanh(x.data(), y.data(), x.size());
  for (std::size_t i = 0; i < x.size(); ++i) ASSERT_LE(std::abs(y[i]), 1.0f) << x[i];
  const double worst = worst_tanh_error(x, y);
  std::printf("max relative error of vmath::tanh (float): %.3g\n", worst);
  // Eigen's rational approximation: 2.6e-7 measured with FMA (AVX2, AVX-512), 3.25e-7 in the
  // SSE2-only build (-DRCNAV_MARCH=, no FMA), i.e. about 2.2 and 2.7 float ulp
#if defined(__FMA__)
  EXPECT_LT(worst, 3e-7);
#else
  EXPECT_LT(worst, 4e-7);
#endif
}

TEST(Vmath, TanhIsOddAndInPlaceSafe) {
  std::vector<double> x = {-3.0, -0.5, 0.25, 4.0};
  std::vector<double> y(4);
  tanh(x.data(), y.data(), 4);
  tanh(x.data(), x.data(), 4);
  EXPECT_EQ(x, y);
  double three = 3.0, t3 = 0.0;
  tanh(&three, &t3, 1);
  EXPECT_EQ(y[0], -t3);
}

TEST(Vmath, TanhIsThePureFunctionOfEachElementWhateverTheSplit) {
  // the blocks (16 or 32 elements by the kernel) and the element-by-element tail give the same bits: an array's values do
  // not depend on where it starts, on its length or on in-place use
  const std::vector<double> x = grid();
  std::vector<double> whole(x.size());
  tanh(x.data(), whole.data(), x.size());
  for (std::size_t i = 0; i < x.size(); i += 7) {
    double one = 0;
    tanh(&x[i], &one, 1);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(one), std::bit_cast<std::uint64_t>(whole[i])) << "x = " << x[i];
  }
  for (std::size_t off : {1u, 5u, 15u, 17u}) {
    std::vector<double> part(x.begin() + off, x.end());
    tanh(part.data(), part.data(), part.size());  // in place, shifted against the blocks
    for (std::size_t i = 0; i < part.size(); ++i)
      ASSERT_EQ(std::bit_cast<std::uint64_t>(part[i]), std::bit_cast<std::uint64_t>(whole[i + off])) << off << " " << i;
  }
}

TEST(Vmath, NormalMatchesDefinition) {
  const std::uint64_t key = make_key(3, 4, 5);
  std::vector<double> z(1001);
  normal(key, z.data(), z.size());
  for (std::size_t j = 0; j < z.size(); ++j)
    ASSERT_NEAR(z[j], esn::testing::reference_normal(key, j), 1e-12 * std::max(1.0, std::abs(z[j]))) << j;
  // a prefix is the same draws; float rounds the same doubles
  std::vector<double> head(7);
  normal(key, head.data(), head.size());
  for (int j = 0; j < 7; ++j) EXPECT_EQ(head[j], z[j]);
  std::vector<float> zf(1001);
  normal(key, zf.data(), zf.size());
  for (std::size_t j = 0; j < z.size(); ++j) ASSERT_EQ(zf[j], static_cast<float>(z[j]));
  // different keys, different draws
  std::vector<double> other(8);
  normal(make_key(3, 4, 6), other.data(), other.size());
  EXPECT_NE(other[0], z[0]);
}

TEST(Vmath, NormalMoments) {
  const int n = 1 << 20;
  std::vector<double> z(n);
  normal(make_key(99), z.data(), z.size());
  double m1 = 0, m2 = 0, m3 = 0, m4 = 0, pair = 0;
  for (int i = 0; i < n; ++i) {
    m1 += z[i];
    m2 += z[i] * z[i];
    m3 += z[i] * z[i] * z[i];
    m4 += z[i] * z[i] * z[i] * z[i];
    if (i % 2 == 0) pair += z[i] * z[i + 1];
  }
  m1 /= n, m2 /= n, m3 /= n, m4 /= n, pair /= n / 2;
  // standard errors: 1/sqrt(n) = 0.001, sqrt(2/n) = 0.0014, sqrt(15/n) = 0.0038, sqrt(96/n) = 0.0096
  EXPECT_NEAR(m1, 0.0, 0.005);
  EXPECT_NEAR(m2, 1.0, 0.007);
  EXPECT_NEAR(m3, 0.0, 0.02);
  EXPECT_NEAR(m4, 3.0, 0.05);
  EXPECT_NEAR(pair, 0.0, 0.007);  // the two values of a Box–Muller pair are uncorrelated
  // tail mass beyond 3 sigma: 0.0027
  int tail = 0;
  for (double v : z) tail += std::abs(v) > 3.0;
  EXPECT_NEAR(static_cast<double>(tail) / n, 0.0026998, 0.0003);
}

// The double tanh's kernel follows the CPU, not the build: FMA wherever the CPU has it, so a build
// for an older -march still runs the FMA kernel here.
TEST(Vmath, TanhKernelFollowsTheCpu) {
  const std::string name = tanh_kernel_name();
  if (tanh_kernel_runs(TanhKernel::kFma8)) EXPECT_EQ(name, "fma, 8 lanes");
  else if (tanh_kernel_runs(TanhKernel::kFma4)) EXPECT_EQ(name, "fma, 4 lanes");
  else EXPECT_EQ(name.rfind("plain", 0), 0u) << name;
#if defined(__x86_64__)
  EXPECT_EQ(tanh_kernel_runs(TanhKernel::kFma4), __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"));
#endif
}

// Every kernel this CPU runs, not only the dispatched one: each within 1e-14 of std::tanh and the
// same bits for the block and the tail; the two FMA kernels (4 and 8 lanes) the same bits as each
// other (what "the same bits on every x86 CPU with FMA" rests on), the plain one within 2e-15
// relative of them (8.9e-16 measured, next to ±1).
TEST(Vmath, EveryTanhKernelIsAccurateAndTheFmaOnesAgreeBitForBit) {
  const std::vector<double> x = grid();
  std::vector<std::vector<double>> out;
  for (TanhKernel k : {TanhKernel::kPlain, TanhKernel::kFma4, TanhKernel::kFma8}) {
    if (!tanh_kernel_runs(k)) {
      out.emplace_back();
      continue;
    }
    std::vector<double> y(x.size()), tail(x.size());
    tanh_with(k, x.data(), y.data(), x.size());
    EXPECT_LT(worst_tanh_error(x, y), 1e-14) << static_cast<int>(k);
    for (std::size_t i = 0; i < x.size(); ++i) tanh_with(k, x.data() + i, tail.data() + i, 1);  // the tail path
    EXPECT_EQ(std::memcmp(y.data(), tail.data(), y.size() * sizeof(double)), 0) << static_cast<int>(k);
    out.push_back(y);
  }
  if (!out[1].empty() && !out[2].empty()) {
    EXPECT_EQ(std::memcmp(out[1].data(), out[2].data(), out[1].size() * sizeof(double)), 0);
  }
  if (!out[1].empty()) {
    int differ = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      differ += out[0][i] != out[1][i];
      ASSERT_LE(std::abs(out[0][i] - out[1][i]), 2e-15 * std::abs(out[1][i])) << x[i];
    }
    std::printf("plain and FMA tanh differ in %d of %zu values\n", differ, x.size());
  }
}

}  // namespace
}  // namespace rcnav::vmath
