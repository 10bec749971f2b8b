// rcnav/data/resample.h — Matlab-compatible rational resampling, resample(x, p, q).
//
// The paper downsampled its simulator streams with Matlab's resample(x, 1, q) (q = 100, 30, 50).
// This reproduces that function (and scipy.signal.resample_poly, which designs the same filter):
//  * p/q is reduced by its gcd; m = max(p, q).
//  * filter: L = 2·N·m + 1 taps (N = 10), an ideal low-pass with cut-off 1/(2m) of the upsampled
//    rate — a truncated sinc h[k] = sinc((k - N·m) / m) / m — times a Kaiser window with β = 5,
//    then scaled so that the taps sum to p (unit DC gain after upsampling by p).
//  * alignment: output sample j is centred on upsampled index q·j, i.e. on input q·j / p
//    (for p = 1: on input q·j, the phase of x(1:q:end)); output length ceil(len·p / q).
//  * the input is zero-padded at both ends, so the first and last ~N·m/p inputs' worth of output
//    see the padding (a constant 1 resampled by 100 over 1300 samples becomes 0.505, 1.088, ...).
//  * polyphase evaluation: only the needed outputs are computed, each from the ≈ L/p input
//    samples under the filter, so the cost is O(len·p/q · L/p) per channel.
//
// Layout: a multi-channel block is T x C row-major (channel c of row t is x[t * C + c]); every
// column is resampled independently, the output is ceil(T·p/q) x C row-major.
//
//   Resampler r(1, 100);                        // filter designed once
//   std::vector<double> y = r.apply(x, T, C);   // y.size() == r.output_length(T) * C
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace rcnav {
class ExecutionContext;
}

namespace rcnav::data {

struct ResampleOptions {
  int half_length_factor = 10;  // N: the filter spans ±N·max(p, q) upsampled samples (Matlab's n)
  double kaiser_beta = 5.0;     // Kaiser window shape β (Matlab's beta)
  bool operator==(const ResampleOptions&) const = default;
};

// Modified Bessel function of the first kind, order 0, by its power series Σ ((x/2)^k / k!)².
double bessel_i0(double x);
// Kaiser window of `length` points: w[n] = I0(β·sqrt(1 - (2n/(length-1) - 1)²)) / I0(β).
std::vector<double> kaiser_window(int length, double beta);
// Windowed-sinc low-pass (scipy.signal.firwin(length, cutoff, window=('kaiser', beta)) with
// scale=True): cutoff relative to Nyquist in (0, 1], taps normalised to sum 1.
std::vector<double> firwin_kaiser(int length, double cutoff, double beta);

// ceil(n·p/q) for p, q > 0 (after reduction the value is the same)
std::size_t resample_length(std::size_t n, int p, int q);

class Resampler {
 public:
  // Designs the filter for factor p/q (p, q >= 1). Error("p"/"q"/"options...") on bad values.
  Resampler(int p, int q, const ResampleOptions& options = {});

  int p() const { return p_; }  // reduced
  int q() const { return q_; }  // reduced
  // taps, already scaled to sum p; length 2·half_length() + 1
  const std::vector<double>& taps() const { return taps_; }
  int half_length() const { return half_; }

  std::size_t output_length(std::size_t n) const { return resample_length(n, p_, q_); }
  // input index under the centre of output j: floor(q·j / p) (p = 1: q·j)
  std::size_t centre_index(std::size_t j) const {
    return static_cast<std::size_t>((static_cast<std::uint64_t>(q_) * j) / p_);
  }

  // Resamples each column of x (rows x cols, row-major) into out (output_length(rows) x cols).
  // Unchecked: out must hold output_length(rows) * cols values and must not alias x.
  // With a context, output rows are shared among its workers (bit-identical for any count).
  void apply(const double* x, std::size_t rows, std::size_t cols, double* out,
             ExecutionContext* ctx = nullptr) const;
  std::vector<double> apply(std::span<const double> x, std::size_t rows, std::size_t cols,
                            ExecutionContext* ctx = nullptr) const;

  // output rows [j0, j1) only (the kernel apply() runs)
  void apply_rows(const double* x, std::size_t rows, std::size_t cols, double* out, std::size_t j0,
                  std::size_t j1) const;

 private:
  int p_, q_, half_;
  std::vector<double> taps_;
};

// One-channel convenience: Matlab's resample(x, p, q).
std::vector<double> resample(std::span<const double> x, int p, int q, const ResampleOptions& options = {});

}  // namespace rcnav::data
