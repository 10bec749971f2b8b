#include "rcnav/esn/tasks.h"

#include <cmath>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::esn {

namespace {
constexpr std::uint64_t kStreamTask = 0x7461736b;  // "task"
}

TaskData narma10(int length, std::uint64_t seed) {
  if (length < 20) throw Error("length", "NARMA-10 needs at least 20 steps");
  TaskData d;
  d.length = length;
  d.inputs = d.outputs = 1;
  // a draw whose output leaves [0, kNarmaBound] diverges (to inf for ~2.5% of seeds): the input is
  // drawn again from the next sub-stream, so every seed gives a bounded series, the same each time
  for (int attempt = 0; attempt < kNarmaAttempts; ++attempt) {
    d.u.resize(length);
    d.y.assign(length, 0.0);
    RngStream rng(make_key(seed, kStreamTask, 10, static_cast<std::uint64_t>(attempt)));
    for (int t = 0; t < length; ++t) d.u[t] = 0.5 * rng.uniform();
    // y(t+1) from y(t-9..t), u(t-9), u(t); the first 10 values stay 0
    bool bounded = true;
    for (int t = 9; t + 1 < length && bounded; ++t) {
      double s = 0;
      for (int i = 0; i < 10; ++i) s += d.y[t - i];
      d.y[t + 1] = 0.3 * d.y[t] + 0.05 * d.y[t] * s + 1.5 * d.u[t - 9] * d.u[t] + 0.1;
      bounded = d.y[t + 1] >= 0 && d.y[t + 1] <= kNarmaBound;
    }
    if (bounded) {
      d.redraws = attempt;
      return d;
    }
  }
  throw Error(ErrorCode::kNumerical, "seed", "NARMA-10 diverged for " + std::to_string(kNarmaAttempts) + " draws");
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

}  // namespace rcnav::esn
