// bench/e4_shape.h — the reservoir of the paper's E4 localisation setup (Antonelo et al. 2008,
// section 4), shared by the benchmarks: 17 inputs, 3 outputs fed back, spectral radius 0.9, Win
// and Wfb ternary ±0.4 with p = 0.2 / 0.2, state noise of variance 0.001. The paper's N = 400 at
// 10 % connectivity is e4_params(400, 0.1, seed); the step benchmarks sweep n and connectivity.
#pragma once

#include <cmath>
#include <cstdint>

#include "rcnav/esn/reservoir.h"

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

}  // namespace rcnav::bench
