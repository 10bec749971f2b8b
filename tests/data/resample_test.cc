// Tests for rcnav/data/resample.h against scipy.signal.resample_poly golden data
// (gen_resample_golden.py), a naive upsample-filter-downsample reference and closed forms.
#include "rcnav/data/resample.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/core/npy.h"
#include "rcnav/core/rng.h"

namespace rcnav::data {
namespace {

const std::map<std::string, NpyArray>& golden() {
  static const auto g = read_npz(std::string(RCNAV_TEST_DATA) + "/resample_golden.npz");
  return g;
}

// plain Kaiser-windowed sinc, written from the textbook formulas
std::vector<double> plain_taps(int p, int q) {
  auto i0 = [](double x) {
    double s = 0.0, fact = 1.0;
    for (int k = 0; k < 60; ++k) {
      if (k > 0) fact *= k;
      double t = std::pow(x / 2.0, k) / fact;
      s += t * t;
    }
    return s;
  };
  int m = std::max(p, q);
  int len = 2 * 10 * m + 1;
  std::vector<double> h(len);
  double sum = 0.0;
  for (int n = 0; n < len; ++n) {
    double t = (n - 10.0 * m) / m;  // sinc argument
    double sinc = t == 0.0 ? 1.0 : std::sin(M_PI * t) / (M_PI * t);
    double r = 2.0 * n / (len - 1) - 1.0;
    double w = i0(5.0 * std::sqrt(1.0 - r * r)) / i0(5.0);
    h[n] = sinc * w;
    sum += h[n];
  }
  for (double& v : h) v = v * p / sum;
  return h;
}

// naive reference: insert p-1 zeros, full convolution with the taps, take every q-th sample
// starting at the filter delay
std::vector<double> naive_resample(const std::vector<double>& x, int p, int q) {
  std::vector<double> h = plain_taps(p, q);
  int half = (static_cast<int>(h.size()) - 1) / 2;
  std::vector<double> up(x.size() * p, 0.0);
  for (std::size_t i = 0; i < x.size(); ++i) up[i * p] = x[i];
  std::size_t n_out = (x.size() * p + q - 1) / q;
  std::vector<double> y(n_out, 0.0);
  for (std::size_t j = 0; j < n_out; ++j) {
    long c = static_cast<long>(j) * q + half;  // index into the full convolution
    double acc = 0.0;
    for (long k = 0; k < static_cast<long>(h.size()); ++k) {
      long n = c - k;
      if (n >= 0 && n < static_cast<long>(up.size())) acc += h[k] * up[n];
    }
    y[j] = acc;
  }
  return y;
}

TEST(BesselI0, ClosedFormValues) {
  EXPECT_DOUBLE_EQ(bessel_i0(0.0), 1.0);
  EXPECT_NEAR(bessel_i0(1.0), 1.2660658777520082, 1e-15);
  EXPECT_NEAR(bessel_i0(5.0), 27.239871823604442, 1e-12);
  EXPECT_NEAR(bessel_i0(10.0), 2815.716628466254, 1e-9);
}

TEST(KaiserWindow, MatchesScipy) {
  const NpyArray& ref = golden().at("kaiser_21");
  std::vector<double> r = ref.to_doubles();
  std::vector<double> w = kaiser_window(21, 5.0);
  ASSERT_EQ(w.size(), r.size());
  for (std::size_t i = 0; i < w.size(); ++i) EXPECT_NEAR(w[i], r[i], 1e-15) << i;
  EXPECT_DOUBLE_EQ(w[10], 1.0);
  EXPECT_NEAR(w[0], 1.0 / bessel_i0(5.0), 1e-16);
}

TEST(FirwinKaiser, MatchesScipyFirwin) {
  std::vector<double> r = golden().at("firwin_q30").to_doubles();
  std::vector<double> h = firwin_kaiser(601, 1.0 / 30, 5.0);
  ASSERT_EQ(h.size(), r.size());
  for (std::size_t i = 0; i < h.size(); ++i) EXPECT_NEAR(h[i], r[i], 1e-15) << i;
}

TEST(Resampler, TapsMatchPlainKaiserFormula) {
  for (auto [p, q] : std::vector<std::pair<int, int>>{{1, 2}, {1, 30}, {1, 100}, {3, 2}, {2, 5}}) {
    Resampler r(p, q);
    std::vector<double> ref = plain_taps(p, q);
    ASSERT_EQ(r.taps().size(), ref.size());
    ASSERT_EQ(static_cast<int>(r.taps().size()), 2 * 10 * std::max(p, q) + 1);
    double sum = 0.0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
      EXPECT_NEAR(r.taps()[i], ref[i], 1e-14) << p << "/" << q << " tap " << i;
      EXPECT_DOUBLE_EQ(r.taps()[i], r.taps()[ref.size() - 1 - i]);  // symmetric
      sum += r.taps()[i];
    }
    EXPECT_NEAR(sum, p, 1e-12);
  }
}

TEST(Resampler, ReducesFactor) {
  Resampler r(6, 4);
  EXPECT_EQ(r.p(), 3);
  EXPECT_EQ(r.q(), 2);
  EXPECT_EQ(r.half_length(), 30);
}

TEST(Resampler, OutputLengthIsCeil) {
  EXPECT_EQ(resample_length(1300, 1, 100), 13u);
  EXPECT_EQ(resample_length(1301, 1, 100), 14u);
  EXPECT_EQ(resample_length(320000, 1, 50), 6400u);
  EXPECT_EQ(resample_length(301, 3, 2), 452u);
  EXPECT_EQ(resample_length(0, 1, 3), 0u);
  EXPECT_EQ(Resampler(1, 30).centre_index(7), 210u);
  EXPECT_EQ(Resampler(3, 2).centre_index(5), 3u);
}

TEST(Resampler, MatchesScipyResamplePoly) {
  const auto& g = golden();
  for (const char* name : {"q2", "q3", "q30", "q100", "p3q2", "p2q3", "p6q4", "short_q30", "short_q100",
                           "single_q3", "const_q100", "multi_q30"}) {
    SCOPED_TRACE(name);
    std::string n(name);
    ASSERT_TRUE(g.count(n + "_x")) << "golden data lacks " << n;
    const NpyArray& xa = g.at(n + "_x");
    const NpyArray& ya = g.at(n + "_y");
    std::vector<double> pq = g.at(n + "_pq").to_doubles();
    std::size_t rows = xa.shape[0], cols = xa.shape[1];
    Resampler r(static_cast<int>(pq[0]), static_cast<int>(pq[1]));
    std::vector<double> x = xa.to_doubles();
    std::vector<double> y = r.apply(x, rows, cols);
    std::vector<double> ref = ya.to_doubles();
    ASSERT_EQ(ya.shape[0], r.output_length(rows));
    ASSERT_EQ(y.size(), ref.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < y.size(); ++i) worst = std::max(worst, std::abs(y[i] - ref[i]));
    EXPECT_LT(worst, 1e-12);
  }
}

TEST(Resampler, ConstantEpisodeEdgeEffect) {
  // the notes' warning: a constant 1 over a 1300-step episode resampled by 100 on its own
  std::vector<double> ones(1300, 1.0);
  std::vector<double> y = resample(ones, 1, 100);
  ASSERT_EQ(y.size(), 13u);
  EXPECT_NEAR(y[0], 0.505, 5e-4);
  EXPECT_NEAR(y[1], 1.088, 5e-4);
  EXPECT_NEAR(y[2], 0.956, 5e-4);
  // symmetric at the end: output 12 sits on input 1200, 99 samples before the end
  EXPECT_GT(std::abs(y[12] - 1.0), 0.01);
  // a long stream has unit gain far from the ends
  std::vector<double> long_ones(20000, 1.0);
  std::vector<double> z = resample(long_ones, 1, 100);
  for (std::size_t j = 11; j + 11 < z.size(); ++j) EXPECT_NEAR(z[j], 1.0, 1e-12) << j;
}

TEST(Resampler, MatchesNaiveReference) {
  RngStream rng(make_key(7));
  for (auto [p, q] : std::vector<std::pair<int, int>>{{1, 1}, {1, 4}, {1, 7}, {2, 1}, {5, 3}, {3, 7}}) {
    SCOPED_TRACE(std::to_string(p) + "/" + std::to_string(q));
    for (std::size_t len : {1u, 5u, 64u, 333u}) {
      std::vector<double> x(len);
      for (double& v : x) v = rng.normal();
      std::vector<double> y = resample(x, p, q);
      std::vector<double> ref = naive_resample(x, p, q);
      ASSERT_EQ(y.size(), ref.size());
      for (std::size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(y[i], ref[i], 1e-12) << len << " " << i;
    }
  }
}

TEST(Resampler, IdentityFactorReturnsInput) {
  // p = q: one sinc tap at every integer offset is zero except the centre
  std::vector<double> x{1.0, -2.0, 3.5, 0.25};
  std::vector<double> y = resample(x, 4, 4);
  ASSERT_EQ(y.size(), x.size());
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(y[i], x[i], 1e-15);
}

TEST(Resampler, ColumnsAreIndependentAndThreadCountInvariant) {
  RngStream rng(make_key(11));
  const std::size_t rows = 5000, cols = 5;
  std::vector<double> x(rows * cols);
  for (double& v : x) v = rng.normal();
  Resampler r(1, 30);
  std::vector<double> serial = r.apply(x, rows, cols);
  ExecutionContext ctx(2);
  std::vector<double> par = r.apply(x, rows, cols, &ctx);
  ASSERT_EQ(serial, par);  // bit-identical
  for (std::size_t c = 0; c < cols; ++c) {
    std::vector<double> col(rows);
    for (std::size_t t = 0; t < rows; ++t) col[t] = x[t * cols + c];
    std::vector<double> one = r.apply(col, rows, 1);
    for (std::size_t j = 0; j < one.size(); ++j) EXPECT_NEAR(serial[j * cols + c], one[j], 1e-13);
  }
}

TEST(Resampler, RejectsBadArguments) {
  try {
    Resampler r(0, 3);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "p");
  }
  try {
    Resampler r(1, -2);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "q");
  }
  ResampleOptions o;
  o.kaiser_beta = -1.0;
  EXPECT_THROW(Resampler(1, 2, o), Error);
  Resampler r(1, 2);
  std::vector<double> x(7);
  try {
    r.apply(x, 3, 2);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "x");
  }
}

}  // namespace
}  // namespace rcnav::data
