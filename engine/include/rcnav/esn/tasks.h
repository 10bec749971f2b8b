// rcnav/esn/tasks.h — standard reservoir-computing benchmark tasks, generated from a seed.
//
//  * NARMA-10 (Atiya & Parlos 2000, the form used by Jaeger 2003):
//      y(t+1) = 0.3 y(t) + 0.05 y(t) Σ_{i=0..9} y(t-i) + 1.5 u(t-9) u(t) + 0.1,  u(t) ~ U(0, 0.5)
//    Input u (T x 1), target y (T x 1), aligned so that the readout's y(t+1) is predicted from
//    u(0..t): target row t holds y(t). The recursion diverges (to inf) for some inputs (about
//    2.5% of seeds at T = 4000): a draw whose y leaves [0, 10] is redrawn from the next
//    sub-stream of the seed (TaskData::redraws counts them; Error(kNumerical) after 100).
//  * Memory capacity (Jaeger 2001): u(t) ~ U(-0.5, 0.5) i.i.d.; with the same alignment (the
//    readout at row t, the state after u(t), predicts row t+1), row t+1 column k-1 holds u(t-k),
//    k = 1..max_delay (zero before the start): delay 1 is the input before the current one.
//    MC = Σ_k r²(u(t-k), ŷ_k(t)) ≤ N.
//  * Sine generator: a pure sine y(t) = 0.5 sin(2π t / period), no input — a free-run task with
//    output feedback (the network must generate the signal itself).
#pragma once

#include <cstdint>
#include <vector>

namespace rcnav::esn {

struct TaskData {
  int length = 0;
  int inputs = 0, outputs = 0;
  std::vector<double> u;  // length x inputs, row-major
  std::vector<double> y;  // length x outputs, row-major
  int redraws = 0;        // NARMA-10: input draws discarded because the series diverged
};

inline constexpr double kNarmaBound = 10;   // a NARMA-10 series outside [0, 10] has diverged
inline constexpr int kNarmaAttempts = 100;

TaskData narma10(int length, std::uint64_t seed);
TaskData memory_capacity_task(int length, int max_delay, std::uint64_t seed);
TaskData sine_task(int length, double period);

}  // namespace rcnav::esn
