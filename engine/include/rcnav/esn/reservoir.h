// rcnav/esn/reservoir.h — Echo State Network reservoirs: parameters, weights, construction.
//
// The model (Antonelo et al. 2008, eq. 1–2), with leak rate a (a = 1: the paper's plain tanh units):
//
//   x(t+1) = (1 - a) x(t) + a f( Wres x(t) + Win u(t) + Wfb y(t) + b ) [+ state noise ν(t), training only]
//   (or, with state_noise_at = kActivation, the noise inside the nonlinearity:
//    x(t+1) = (1 - a) x(t) + a f( Wres x(t) + Win u(t) + Wfb y(t) + b + ν(t) ))
//   y(t+1) = Wout z(t),   z(t) = [ x(t+1) ; u(t) ; y(t) ; 1 ]
//
// Time indexing, exactly as in the paper: the state x(t+1) is computed from the input u(t) and
// the output y(t) of the same step t, and the readout maps x(t+1) together with u(t) and y(t) to
// y(t+1). In a sequence of T samples (u(0..T-1), y_d(0..T-1)) step t = 0..T-2 produces x(t+1)
// and predicts y(t+1); with teacher forcing y(t) := y_d(t). The initial state x(0) is zero
// unless a saved state is given. Each block of z and the feedback path Wfb can be switched off
// (FeatureSpec, ReservoirParams::feedback).
//
// A Reservoir is built once and then shared read-only (immutable model, mutable batch state):
// every run keeps its states in its own buffers. The same parameters and seed give
// bit-identical weights on any machine and any thread count.
#pragma once

#include <compare>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "rcnav/core/json_read.h"

namespace rcnav::esn {

enum class Activation { kTanh, kIdentity };
// Where the state noise ν(t) enters: added to the new state (the default) or to the
// pre-activation, inside f.
enum class NoiseAt { kState, kActivation };

// How the entries of an input-side matrix (Win, Wfb) are drawn.
struct InputWeights {
  enum class Kind { kTernary, kUniform };
  Kind kind = Kind::kTernary;  // ternary: -scale w.p. p_minus, +scale w.p. p_plus, 0 otherwise (the paper)
  double scale = 0.2;          // a of the ternary law; half-width of the uniform law U(-scale, scale)
  double p_minus = 0.15;       // ternary only
  double p_plus = 0.15;        // ternary only
  bool operator==(const InputWeights&) const = default;
};

struct ReservoirParams {
  int size = 400;                  // N, number of units (1 ... 20000)
  int inputs = 0;                  // dimension of u (0 allowed: no external input; <= 100000)
  int outputs = 1;                 // dimension of y (readout outputs; fed back when feedback; <= 100000)
  double connectivity = 0.1;       // fraction of non-zero entries of Wres, (0, 1]
  enum class Distribution { kUniform, kNormal, kTernary };
  Distribution distribution = Distribution::kUniform;  // law of the non-zero Wres entries before scaling
  double spectral_radius = 0.9;    // target max |eigenvalue| of Wres (0 leaves Wres unscaled, >= 0)
  InputWeights input;              // Win (N x inputs)
  bool feedback = false;           // use Wfb (N x outputs)
  InputWeights feedback_weights{InputWeights::Kind::kTernary, 0.4, 0.2, 0.2};
  double bias = 0.0;               // b: constant bias on every unit (0 = none)
  double bias_scale = 0.0;         // plus per-unit bias drawn from U(-bias_scale, bias_scale)
  double leak_rate = 1.0;          // a in (0, 1]
  double state_noise = 0.0;        // standard deviation of ν in training: the teacher-forced harvests
                                   // (evaluations, warm-ups and dreams are noise-free unless asked, run.h)
  bool noise_in_free_run = false;  // also add it in the free runs of training (free-run training rounds)
  NoiseAt state_noise_at = NoiseAt::kState;  // JSON "state" (x(t+1) += ν) or "activation" (f(· + ν))
  Activation activation = Activation::kTanh;
  std::uint64_t seed = 1;

  // throws rcnav::Error naming the field (prefix + "." + name) when a value is out of range;
  // a size over its hard cap (size, inputs, outputs above; nnz(Wres) = size x round(connectivity x
  // size) <= 5e7) is Error(kLimit) (core/size_check.h)
  void validate(const std::string& prefix = "reservoir") const;
  // strict JSON conversion (unknown keys are errors); field names as in this struct
  static ReservoirParams from_json(const Json& j, const std::string& prefix = "reservoir");
  Json to_json() const;
  bool operator==(const ReservoirParams&) const = default;
};

// An immutable reservoir. Wres is stored as CSR (row-major sparse), Win and Wfb dense.
struct Reservoir {
  ReservoirParams params;
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> w_res;  // N x N, scaled
  Eigen::MatrixXd w_in;     // N x inputs
  Eigen::MatrixXd w_fb;     // N x outputs (0 columns when !params.feedback)
  Eigen::VectorXd bias;     // N
  double unscaled_radius = 0.0;  // spectral radius of Wres before scaling (as computed)

  int size() const { return params.size; }
};

// Builds the weights from the parameters (validates them first). Deterministic for the seed.
Reservoir build_reservoir(const ReservoirParams& params);
// The same, given Wres's spectral radius before scaling (Reservoir::unscaled_radius of an earlier
// build with the same size, connectivity, distribution and seed: Wres before scaling depends on
// nothing else, see UnscaledKey): the same bits without the Arnoldi iteration (a sweep over the
// spectral radius, leak rate or scales builds each seed's Wres once per shape, not once per point).
Reservoir build_reservoir(const ReservoirParams& params, double unscaled_radius);

// What Wres before scaling depends on (the key of a cache of unscaled radii).
struct UnscaledKey {
  int size = 0;
  double connectivity = 0;
  ReservoirParams::Distribution distribution{};
  std::uint64_t seed = 0;
  explicit UnscaledKey(const ReservoirParams& p)
      : size(p.size), connectivity(p.connectivity), distribution(p.distribution), seed(p.seed) {}
  auto operator<=>(const UnscaledKey&) const = default;
};

// Largest |eigenvalue| of a sparse square matrix. Up to kDenseRadiusMax rows: every eigenvalue of
// the dense matrix (Eigen's Hessenberg QR; it costs more than Arnoldi from N ≈ 150 on). Larger: an implicitly restarted Arnoldi method
// (Spectra) on the sparse matrix, tracking the kArnoldiEigenvalues eigenvalues of largest modulus
// in a Krylov space of kArnoldiSubspace vectors (doubled up to twice if it does not converge in
// 1000 restarts) to a Ritz residual of kArnoldiTolerance relative. The eigenvalues of a random
// reservoir crowd the rim of a disc, so tracking only the top few lets Arnoldi settle on the
// second or third ring and miss the largest by up to ~1 % (measured against LAPACK's dense
// eigenvalues: 8 of 54 random reservoirs, N = 500-4000, with 3 tracked; docs/engine-reservoir.md);
// with 12 tracked in 50 vectors every one is within 1.1e-12 relative. Throws Error(kNumerical)
// when it does not converge.
constexpr int kDenseRadiusMax = 100;
constexpr int kArnoldiEigenvalues = 12;
constexpr int kArnoldiSubspace = 50;
constexpr double kArnoldiTolerance = 1e-10;
double spectral_radius(const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& w);

}  // namespace rcnav::esn
