#include "rcnav/esn/tasks.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::esn {

namespace {
constexpr std::uint64_t kStreamTask = 0x7461736b;  // "task"
}

TaskData narma10(int length, std::uint64_t seed) { return narma(10, length, seed); }

TaskData narma(int order, int length, std::uint64_t seed) {
  if (order < 2 || order > 100) throw Error("order", "must be in [2, 100], got " + std::to_string(order));
  if (length < 2 * order) throw Error("length", "NARMA-" + std::to_string(order) + " needs at least " +
                                                    std::to_string(2 * order) + " steps");
  const bool long_window = order >= 20;
  const double alpha = long_window ? 0.2 : 0.3, beta = long_window ? 0.04 : 0.05, gamma = 1.5,
               delta = long_window ? 0.001 : 0.1;
  TaskData d;
  d.length = length;
  d.inputs = d.outputs = 1;
  // a draw whose output leaves [0, kNarmaBound] diverges (to inf for ~2.5% of seeds): the input is
  // drawn again from the next sub-stream, so every seed gives a bounded series, the same each time
  for (int attempt = 0; attempt < kNarmaAttempts; ++attempt) {
    d.u.resize(length);
    d.y.assign(length, 0.0);
    RngStream rng(make_key(seed, kStreamTask, static_cast<std::uint64_t>(order), static_cast<std::uint64_t>(attempt)));
    for (int t = 0; t < length; ++t) d.u[t] = 0.5 * rng.uniform();
    // y(t+1) from y(t-n+1..t), u(t-n+1), u(t); the first n values stay 0
    bool bounded = true;
    for (int t = order - 1; t + 1 < length && bounded; ++t) {
      double s = 0;
      for (int i = 0; i < order; ++i) s += d.y[t - i];
      d.y[t + 1] = alpha * d.y[t] + beta * d.y[t] * s + gamma * d.u[t - order + 1] * d.u[t] + delta;
      bounded = d.y[t + 1] >= 0 && d.y[t + 1] <= kNarmaBound;
    }
    if (bounded) {
      d.redraws = attempt;
      return d;
    }
  }
  throw Error(ErrorCode::kNumerical, "seed",
              "NARMA-" + std::to_string(order) + " diverged for " + std::to_string(kNarmaAttempts) + " draws");
}

TaskData memory_capacity_task(int length, int max_delay, std::uint64_t seed) {
  if (length < 2 || max_delay < 1 || max_delay >= length) throw Error("max_delay", "must be in [1, length)");
  TaskData d;
  d.length = length;
  d.inputs = 1;
  d.outputs = max_delay;
  d.u.resize(length);
  d.y.assign(static_cast<std::size_t>(length) * max_delay, 0.0);
  RngStream rng(make_key(seed, kStreamTask, 1));
  for (int t = 0; t < length; ++t) d.u[t] = rng.uniform(-0.5, 0.5);
  // the readout at row t (the state after u(t)) predicts row t + 1: that row holds u(t - k)
  for (int t = 1; t < length; ++t)
    for (int k = 1; k <= max_delay; ++k)
      if (t - 1 - k >= 0) d.y[static_cast<std::size_t>(t) * max_delay + (k - 1)] = d.u[t - 1 - k];
  return d;
}

TaskData sine_task(int length, double period) {
  if (length < 2) throw Error("length", "must be >= 2");
  if (!(period > 1)) throw Error("period", "must be > 1");
  TaskData d;
  d.length = length;
  d.inputs = 0;
  d.outputs = 1;
  d.y.resize(length);
  for (int t = 0; t < length; ++t) d.y[t] = 0.5 * std::sin(2 * M_PI * t / period);
  return d;
}

TaskData mackey_glass(int length, std::uint64_t seed, int sample_every, int transient) {
  if (length < 2 || length > 10'000'000) throw Error("length", "must be in [2, 1e7]");
  if (sample_every < 1 || sample_every > 100) throw Error("sample_every", "must be in [1, 100] time units");
  if (transient < 0 || transient > 100000) throw Error("transient", "must be in [0, 100000] time units");
  constexpr double kBeta = 0.2, kGamma = 0.1, kDt = 0.1;
  constexpr int kDelay = 170, kPerUnit = 10;  // τ / dt; steps per time unit
  RngStream rng(make_key(seed, kStreamTask, 17));
  // the last τ / dt + 1 grid values x(t - τ) ... x(t) in a ring (grid index i in slot i mod 171),
  // starting with the constant history on [-τ, 0] (grid indices 0 ... kDelay)
  constexpr std::size_t kRing = kDelay + 1;
  std::vector<double> ring(kRing, 1.2 + 0.1 * rng.uniform(-1.0, 1.0));
  std::size_t i = kDelay;  // grid index of x(t); x(t - τ) is i - kDelay, in the slot after i's
  auto f = [](double xt, double xd) { return kBeta * xd / (1.0 + std::pow(xd, 10)) - kGamma * xt; };
  auto step = [&] {
    const double xt = ring[i % kRing], d0 = ring[(i + 1) % kRing], d1 = ring[(i + 2) % kRing];
    const double dh = 0.5 * (d0 + d1);
    const double k1 = f(xt, d0), k2 = f(xt + 0.5 * kDt * k1, dh), k3 = f(xt + 0.5 * kDt * k2, dh),
                 k4 = f(xt + kDt * k3, d1);
    ++i;
    ring[i % kRing] = xt + kDt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);  // over x(t - τ), read above
  };
  for (std::size_t s = 0; s < static_cast<std::size_t>(transient) * kPerUnit; ++s) step();
  TaskData d;
  d.length = length;
  d.inputs = d.outputs = 1;
  d.u.resize(length);
  for (int t = 0; t < length; ++t) {
    if (t > 0)
      for (int s = 0; s < sample_every * kPerUnit; ++s) step();
    d.u[t] = ring[i % kRing];
  }
  d.y = d.u;
  return d;
}

TaskData lorenz63(int length, std::uint64_t seed, int sample_every, int transient) {
  if (length < 2 || length > 10'000'000) throw Error("length", "must be in [2, 1e7]");
  if (sample_every < 1 || sample_every > 1000) throw Error("sample_every", "must be in [1, 1000] steps of 0.01");
  if (transient < 0 || transient > 10'000'000) throw Error("transient", "must be in [0, 1e7] steps");
  constexpr double kSigma = 10.0, kRho = 28.0, kB = 8.0 / 3.0, kDt = kLorenzDt;
  RngStream rng(make_key(seed, kStreamTask, 63));
  double s[3];
  for (double& v : s) v = 1.0 + 0.1 * rng.uniform(-1.0, 1.0);
  auto f = [](const double* a, double* out) {
    out[0] = kSigma * (a[1] - a[0]);
    out[1] = a[0] * (kRho - a[2]) - a[1];
    out[2] = a[0] * a[1] - kB * a[2];
  };
  auto step = [&] {
    double k1[3], k2[3], k3[3], k4[3], tmp[3];
    f(s, k1);
    for (int j = 0; j < 3; ++j) tmp[j] = s[j] + 0.5 * kDt * k1[j];
    f(tmp, k2);
    for (int j = 0; j < 3; ++j) tmp[j] = s[j] + 0.5 * kDt * k2[j];
    f(tmp, k3);
    for (int j = 0; j < 3; ++j) tmp[j] = s[j] + kDt * k3[j];
    f(tmp, k4);
    for (int j = 0; j < 3; ++j) s[j] += kDt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
  };
  for (int i = 0; i < transient; ++i) step();
  TaskData d;
  d.length = length;
  d.inputs = d.outputs = 3;
  d.u.resize(static_cast<std::size_t>(length) * 3);
  for (int t = 0; t < length; ++t) {
    if (t > 0)
      for (int i = 0; i < sample_every; ++i) step();
    for (int j = 0; j < 3; ++j) d.u[static_cast<std::size_t>(t) * 3 + j] = s[j];
  }
  d.y = d.u;
  return d;
}

int valid_time(const double* pred, const double* desired, int rows, int dims, double threshold) {
  if (rows < 1 || dims < 1) return 0;
  std::vector<double> mean(dims, 0.0);
  for (int t = 0; t < rows; ++t)
    for (int j = 0; j < dims; ++j) mean[j] += desired[static_cast<std::size_t>(t) * dims + j] / rows;
  double var = 0.0;
  for (int t = 0; t < rows; ++t)
    for (int j = 0; j < dims; ++j) {
      const double e = desired[static_cast<std::size_t>(t) * dims + j] - mean[j];
      var += e * e / rows;
    }
  const double scale = std::sqrt(std::max(var, 1e-300));
  for (int t = 0; t < rows; ++t) {
    double e2 = 0.0;
    for (int j = 0; j < dims; ++j) {
      const double e = pred[static_cast<std::size_t>(t) * dims + j] - desired[static_cast<std::size_t>(t) * dims + j];
      e2 += e * e;
    }
    if (!(std::sqrt(e2) / scale <= threshold)) return t;  // NaN counts as exceeded
  }
  return rows;
}

}  // namespace rcnav::esn
