// tests/engine/reference_esn.h — a naive Echo State Network, written plainly, to check the
// batched engine against: dense matrices, std::tanh, double, one run at a time, no buffers
// shared between steps, the model of reservoir.h / run.h transcribed line by line.
//
// The state noise is recomputed from its definition (vmath.h: SplitMix64 word of pair p, then
// Box–Muller with std::log / std::cos / std::sin), independently of the vectorised generator.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "rcnav/core/rng.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"

namespace rcnav::esn::testing {

// j-th standard normal of the stream `key`, straight from the definition in vmath.h
inline double reference_normal(std::uint64_t key, std::size_t j) {
  const std::uint64_t w = mix64(key + static_cast<std::uint64_t>(j / 2) * 0x9E3779B97F4A7C15ull);
  const double u1 = (static_cast<double>(w >> 32) + 0.5) / 4294967296.0;
  const double theta = 2.0 * M_PI * (static_cast<double>(static_cast<std::uint32_t>(w)) + 0.5) / 4294967296.0;
  const double r = std::sqrt(-2.0 * std::log(u1));
  return j % 2 == 0 ? r * std::cos(theta) : r * std::sin(theta);
}

struct ReferenceResult {
  std::vector<std::vector<double>> states;       // x(t+1) per step
  std::vector<std::vector<double>> predictions;  // Wout z(t) per step (empty without readout)
  std::vector<std::vector<double>> features;     // emitted feature rows (after the washout)
  std::vector<std::vector<double>> targets;      // y_d(t+1) of each emitted row
  std::vector<int> feature_steps;                // t of each emitted row
};

// z(t) = [x(t+1); u(t); y(t); 1], blocks chosen by spec
inline std::vector<double> reference_features(const FeatureSpec& spec, const std::vector<double>& x,
                                              const std::vector<double>& u, const std::vector<double>& y) {
  std::vector<double> z;
  if (spec.state) z.insert(z.end(), x.begin(), x.end());
  if (spec.input) z.insert(z.end(), u.begin(), u.end());
  if (spec.output) z.insert(z.end(), y.begin(), y.end());
  if (spec.bias) z.push_back(1.0);
  return z;
}

// Runs one RunSpec naively. emit_spec / emit: the layout of feature rows to record, if any.
inline ReferenceResult reference_run(const Reservoir& res, const RunSpec& r,
                                     const FeatureSpec& emit_spec, bool emit) {
  const ReservoirParams& p = res.params;
  const int n = p.size, ni = p.inputs, no = p.outputs;
  const Eigen::MatrixXd wres = Eigen::MatrixXd(res.w_res);
  const int t_end = r.t_end == -1 ? r.seq.length - 1 : r.t_end;
  const bool noise = r.noise && p.state_noise > 0.0;  // only the runs that ask, in any mode

  auto data_u = [&](int t) {
    std::vector<double> u(ni);
    for (int j = 0; j < ni; ++j) u[j] = r.seq.u[t * ni + j];
    return u;
  };
  auto data_y = [&](int t, int o) { return r.seq.y[t * no + o]; };
  auto is_forced = [&](int o) {
    return r.mode == RunMode::kTeacherForced || (r.mode == RunMode::kMixed && r.forced[o] != 0);
  };

  std::vector<double> x(n, 0.0), y(no, 0.0);
  if (r.x0 != nullptr) for (int j = 0; j < n; ++j) x[j] = r.x0[j];
  for (int o = 0; o < no; ++o)
    y[o] = (is_forced(o) || r.y0 == nullptr) ? data_y(r.t_begin, o) : r.y0[o];

  ReferenceResult out;
  for (int t = r.t_begin; t < t_end; ++t) {
    const std::vector<double> u = data_u(t);
    std::vector<double> xn(n);
    for (int i = 0; i < n; ++i) {
      double a = res.bias[i];
      for (int j = 0; j < n; ++j) a += wres(i, j) * x[j];
      for (int c = 0; c < ni; ++c) a += res.w_in(i, c) * u[c];
      if (p.feedback) for (int c = 0; c < no; ++c) a += res.w_fb(i, c) * y[c];
      double nu = 0.0;
      if (noise) {
        const std::uint64_t key = make_key(p.seed, kStreamStateNoise, r.run_id, static_cast<std::uint64_t>(t));
        nu = p.state_noise * reference_normal(key, static_cast<std::size_t>(i));
      }
      const bool inside = p.state_noise_at == NoiseAt::kActivation;
      if (inside) a += nu;
      const double f = p.activation == Activation::kTanh ? std::tanh(a) : a;
      xn[i] = (1.0 - p.leak_rate) * x[i] + p.leak_rate * f;
      if (!inside) xn[i] += nu;
    }
    out.states.push_back(xn);
    std::vector<double> yhat(no, 0.0);
    if (r.readout != nullptr) {
      const std::vector<double> z = reference_features(r.readout->features, xn, u, y);
      for (int o = 0; o < no; ++o)
        for (std::size_t c = 0; c < z.size(); ++c) yhat[o] += r.readout->w_out(o, static_cast<Eigen::Index>(c)) * z[c];
      out.predictions.push_back(yhat);
    }
    if (emit && t - r.t_begin >= r.washout) {
      out.features.push_back(reference_features(emit_spec, xn, u, y));
      std::vector<double> target(no);
      for (int o = 0; o < no; ++o) target[o] = data_y(t + 1, o);
      out.targets.push_back(target);
      out.feature_steps.push_back(t);
    }
    x = xn;
    for (int o = 0; o < no; ++o) y[o] = is_forced(o) ? data_y(t + 1, o) : yhat[o];
  }
  return out;
}

}  // namespace rcnav::esn::testing
