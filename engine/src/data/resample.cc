// resample.cc — Kaiser-windowed sinc design and polyphase evaluation of resample(x, p, q).
#include "rcnav/data/resample.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"

namespace rcnav::data {

double bessel_i0(double x) {
  // Σ_k ((x/2)^k / k!)²; terms shrink quickly once k > x/2
  const double h = 0.5 * x;
  double term = 1.0, sum = 1.0;
  for (int k = 1; k < 500; ++k) {
    term *= (h / k) * (h / k);
    sum += term;
    if (term < sum * 1e-17) break;
  }
  return sum;
}

std::vector<double> kaiser_window(int length, double beta) {
  if (length < 1) throw Error("length", "must be >= 1");
  std::vector<double> w(static_cast<std::size_t>(length));
  if (length == 1) {
    w[0] = 1.0;
    return w;
  }
  const double i0b = bessel_i0(beta);
  const double alpha = 0.5 * (length - 1);
  for (int n = 0; n < length; ++n) {
    double r = (n - alpha) / alpha;  // exact in sign, so the window is exactly symmetric
    w[n] = bessel_i0(beta * std::sqrt(std::max(0.0, 1.0 - r * r))) / i0b;
  }
  return w;
}

std::vector<double> firwin_kaiser(int length, double cutoff, double beta) {
  if (length < 1) throw Error("length", "must be >= 1");
  if (!(cutoff > 0.0 && cutoff <= 1.0)) throw Error("cutoff", "must be in (0, 1]");
  std::vector<double> h = kaiser_window(length, beta);
  const double alpha = 0.5 * (length - 1);
  for (int n = 0; n < length; ++n) {
    double m = cutoff * std::abs(n - alpha);
    double s = m == 0.0 ? 1.0 : std::sin(M_PI * m) / (M_PI * m);
    h[n] *= cutoff * s;
  }
  double sum = std::accumulate(h.begin(), h.end(), 0.0);
  for (double& v : h) v /= sum;
  return h;
}

std::size_t resample_length(std::size_t n, int p, int q) {
  std::uint64_t up = static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(p);
  return static_cast<std::size_t>((up + q - 1) / q);
}

Resampler::Resampler(int p, int q, const ResampleOptions& options) {
  if (p < 1) throw Error("p", "must be an integer >= 1");
  if (q < 1) throw Error("q", "must be an integer >= 1");
  if (options.half_length_factor < 1) throw Error("options.half_length_factor", "must be >= 1");
  if (!(options.kaiser_beta >= 0.0) || !std::isfinite(options.kaiser_beta))
    throw Error("options.kaiser_beta", "must be finite and >= 0");
  int g = std::gcd(p, q);
  p_ = p / g;
  q_ = q / g;
  const int m = std::max(p_, q_);
  if (static_cast<long long>(options.half_length_factor) * m > (1 << 24))
    throw Error(ErrorCode::kLimit, "q", "filter would exceed 2^25 taps");
  half_ = options.half_length_factor * m;
  taps_ = firwin_kaiser(2 * half_ + 1, 1.0 / m, options.kaiser_beta);
  for (double& v : taps_) v *= p_;
}

namespace {
// ceil(a / b) for b > 0
inline std::int64_t ceil_div(std::int64_t a, std::int64_t b) { return a >= 0 ? (a + b - 1) / b : -((-a) / b); }
// floor(a / b) for b > 0
inline std::int64_t floor_div(std::int64_t a, std::int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
}  // namespace

void Resampler::apply_rows(const double* x, std::size_t rows, std::size_t cols, double* out,
                           std::size_t j0, std::size_t j1) const {
  if (j0 >= j1) return;
  // output j sits on upsampled index q·j; input i (at upsampled i·p) meets tap q·j + half - i·p,
  // for |q·j - i·p| <= half
  const std::int64_t p = p_, q = q_, half = half_, last = static_cast<std::int64_t>(rows) - 1;
  const double* h = taps_.data();
  if (cols == 1) {
    // one channel: a dot product per output
    for (std::size_t j = j0; j < j1; ++j) {
      const std::int64_t c = q * static_cast<std::int64_t>(j);
      const std::int64_t i_lo = std::max<std::int64_t>(ceil_div(c - half, p), 0);
      const std::int64_t i_hi = std::min(floor_div(c + half, p), last);
      double acc = 0.0;
      for (std::int64_t i = i_lo; i <= i_hi; ++i) acc += h[c + half - i * p] * x[i];
      out[j] = acc;
    }
    return;
  }
  // several channels: walk the inputs once and add each row into the ~L/q outputs it reaches;
  // those output rows stay in L1 while the input streams by. Every output still sums its
  // inputs in increasing i, as the one-channel loop does.
  const std::int64_t jb = static_cast<std::int64_t>(j0), je = static_cast<std::int64_t>(j1) - 1;
  std::fill(out + j0 * cols, out + j1 * cols, 0.0);
  const std::int64_t i_first = std::max<std::int64_t>(ceil_div(q * jb - half, p), 0);
  const std::int64_t i_last = std::min(floor_div(q * je + half, p), last);
  for (std::int64_t i = i_first; i <= i_last; ++i) {
    const std::int64_t u = i * p;
    const std::int64_t j_lo = std::max(ceil_div(u - half, q), jb);
    const std::int64_t j_hi = std::min(floor_div(u + half, q), je);
    const double* xi = x + static_cast<std::size_t>(i) * cols;
    for (std::int64_t j = j_lo; j <= j_hi; ++j) {
      const double w = h[q * j + half - u];
      double* o = out + static_cast<std::size_t>(j) * cols;
      for (std::size_t k = 0; k < cols; ++k) o[k] += w * xi[k];
    }
  }
}

void Resampler::apply(const double* x, std::size_t rows, std::size_t cols, double* out,
                      ExecutionContext* ctx) const {
  const std::size_t n_out = output_length(rows);
  if (ctx == nullptr || ctx->threads() <= 1 || n_out < 64) {
    apply_rows(x, rows, cols, out, 0, n_out);
    return;
  }
  constexpr std::size_t kBlock = 32;
  const std::size_t blocks = (n_out + kBlock - 1) / kBlock;
  ctx->parallel_for(blocks, [&](std::size_t b) {
    apply_rows(x, rows, cols, out, b * kBlock, std::min(n_out, (b + 1) * kBlock));
  });
}

std::vector<double> Resampler::apply(std::span<const double> x, std::size_t rows, std::size_t cols,
                                     ExecutionContext* ctx) const {
  if (cols == 0) throw Error("cols", "must be >= 1");
  if (x.size() != rows * cols)
    throw Error("x", "has " + std::to_string(x.size()) + " values, expected rows * cols = " +
                         std::to_string(rows * cols));
  std::vector<double> out(output_length(rows) * cols);
  apply(x.data(), rows, cols, out.data(), ctx);
  return out;
}

std::vector<double> resample(std::span<const double> x, int p, int q, const ResampleOptions& options) {
  Resampler r(p, q, options);
  return r.apply(x, x.size(), 1);
}

}  // namespace rcnav::data
