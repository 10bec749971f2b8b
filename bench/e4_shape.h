// bench/e4_shape.h — the reservoir of the paper's E4 localisation setup (Antonelo et al. 2008,
// section 4), shared by the benchmarks: 17 inputs, 3 outputs fed back, spectral radius 0.9, Win
// and Wfb ternary ±0.4 with p = 0.2 / 0.2, state noise of variance 0.001. The paper's N = 400 at
// 10 % connectivity is e4_params(400, 0.1, seed); the step benchmarks sweep n and connectivity.
// E4Sequence is the synthetic data of the same shape the workload benchmarks train on.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "rcnav/core/rng.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"

namespace rcnav::bench {

inline esn::ReservoirParams e4_params(int n, double connectivity, std::uint64_t seed) {
  using esn::InputWeights;
  esn::ReservoirParams p;
  p.size = n;
  p.inputs = 17;
  p.outputs = 3;
  p.connectivity = connectivity;
  p.spectral_radius = 0.9;
  p.input = {InputWeights::Kind::kTernary, 0.4, 0.2, 0.2};
  p.feedback = true;
  p.feedback_weights = {InputWeights::Kind::kTernary, 0.4, 0.2, 0.2};
  p.state_noise = std::sqrt(0.001);
  p.seed = seed;
  return p;
}

// A robot-like loop of period 300 steps: `outputs` pose-like channels in [0, 1] (x, y, heading,
// then further periodic channels) and `inputs` "distance" readings, all periodic functions of the
// loop phase, plus sensor noise N(0, 0.02²) on the readings. Sequence `index` is shifted in phase
// and draws its own noise; index 0 with 17 inputs and 3 outputs is e4_workload_bench's data.
// Layout: u is length x inputs, y is length x outputs, row-major (SequenceView, run.h).
struct E4Sequence {
  int length = 0, inputs = 0, outputs = 0;
  std::vector<double> u, y;

  E4Sequence(int length_, int inputs_, int outputs_, std::uint64_t index = 0)
      : length(length_),
        inputs(inputs_),
        outputs(outputs_),
        u(static_cast<std::size_t>(length_) * inputs_),
        y(static_cast<std::size_t>(length_) * outputs_) {
    RngStream rng(make_key(2008, 4, index));
    const double phase = 0.7 * static_cast<double>(index);
    for (std::size_t t = 0; t < static_cast<std::size_t>(length); ++t) {
      const double a = 2.0 * M_PI * static_cast<double>(t) / 300.0 + phase;
      for (int o = 0; o < outputs; ++o) y[t * outputs + o] = pose_channel(o, a);
      for (int i = 0; i < inputs; ++i)
        u[t * inputs + i] =
            std::clamp(0.5 + 0.35 * std::sin((1 + i % 3) * a + 0.37 * i) + 0.02 * rng.normal(), 0.0, 1.0);
    }
  }
  esn::SequenceView view() const { return esn::SequenceView{u.data(), y.data(), length}; }

 private:
  static double pose_channel(int o, double a) {
    switch (o) {
      case 0: return 0.5 + 0.4 * std::cos(a);
      case 1: return 0.5 + 0.3 * std::sin(2.0 * a);
      case 2: return 0.5 + 0.4 * std::sin(a + 0.5);
      default: return 0.5 + 0.3 * std::sin((1 + o % 4) * a + 0.9 * o);
    }
  }
};

}  // namespace rcnav::bench
