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
//  * NARMA-n (narma): the same recursion with a window of n values and the input n-1 steps
//    back, y(t+1) = α y(t) + β y(t) Σ_{i=0..n-1} y(t-i) + γ u(t-n+1) u(t) + δ, u(t) ~ U(0, 0.5);
//    (α, β, γ, δ) = (0.3, 0.05, 1.5, 0.1) for n < 20 (NARMA-10 above) and (0.2, 0.04, 1.5, 0.001)
//    for n >= 20, the coefficients the NARMA-20/30 literature uses because the NARMA-10 ones make
//    longer windows diverge for almost every draw. The same divergence guard and redraws.
//  * Sine generator: a pure sine y(t) = 0.5 sin(2π t / period), no input — a free-run task with
//    output feedback (the network must generate the signal itself).
//  * Mackey-Glass (Mackey & Glass 1977), dx/dt = β x(t-τ) / (1 + x(t-τ)^10) - γ x(t), β = 0.2,
//    γ = 0.1, τ = 17 (chaotic): classical RK4 with step dt = 0.1 (τ / dt = 170 history steps; the
//    delayed value at a half step is the mean of its two neighbours), the history on [-τ, 0] the
//    constant 1.2 + 0.1 U(-1, 1) drawn from the seed, 1000 time units of transient dropped (the
//    `transient` argument), then one sample every `sample_every` time units (1: the usual
//    sampling). u(t) = y(t) = x(t): the readout at row t predicts x one sample ahead; a free run
//    generates the series. Memory: the τ / dt + 1 values of the delay, whatever the length.
//  * Lorenz-63, dx/dt = σ (y - x), dy/dt = x (ρ - z) - y, dz/dt = x y - β z, σ = 10, ρ = 28,
//    β = 8/3: RK4 with step dt = 0.01 from (1, 1, 1) + 0.1 U(-1, 1)^3 (seeded), 50 time units
//    (5000 steps, `transient`) dropped, one sample every `sample_every` × dt.
//    u(t) = y(t) = (x, y, z)(t). Its largest Lyapunov exponent is ≈ 0.906 per time unit
//    (kLorenzLyapunov), so a Lyapunov time is ≈ 1.10 time units: valid_time() below measures
//    free runs in it.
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
TaskData narma(int order, int length, std::uint64_t seed);  // order in [2, 100]; narma(10, ...) == narma10
// sample_every in time units; transient: time units dropped first (row 0 is x at that time)
TaskData mackey_glass(int length, std::uint64_t seed, int sample_every = 1, int transient = 1000);
// sample_every in steps of kLorenzDt; transient: steps dropped first (row 0 is the state then)
TaskData lorenz63(int length, std::uint64_t seed, int sample_every = 1, int transient = 5000);

inline constexpr double kLorenzDt = 0.01;
inline constexpr double kLorenzLyapunov = 0.9056;  // largest Lyapunov exponent (Sprott 2003)

// Valid time of a free run: the number of leading rows before the normalised error
// ||pred(t) - desired(t)|| / sqrt(mean_t ||desired(t) - mean||^2) first exceeds `threshold`
// (0.4 is the usual choice); pred and desired are rows x dims, row-major. Multiply by the
// sample interval and the Lyapunov exponent for Lyapunov times.
int valid_time(const double* pred, const double* desired, int rows, int dims, double threshold = 0.4);
TaskData memory_capacity_task(int length, int max_delay, std::uint64_t seed);
TaskData sine_task(int length, double period);

}  // namespace rcnav::esn
