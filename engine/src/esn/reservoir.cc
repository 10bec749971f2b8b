// Reservoir parameters (validation, JSON) and construction of the weights.
//
// Wres: every row gets exactly m = max(1, round(connectivity * N)) non-zeros in distinct,
// uniformly chosen columns (Floyd's sampling, then sorted), so nnz = N * m ~ connectivity * N^2
// and every row has the same length (the run kernels exploit this). Non-zero values: U(-1, 1),
// N(0, 1) or +-1 with probability 1/2 each ("ternary"), then the whole matrix is scaled to the
// target spectral radius. Win / Wfb: ternary law of the paper or dense U(-scale, scale).
// Bias: bias + U(-bias_scale, bias_scale) per unit.
//
// Every row of every matrix draws from its own counter-based stream
// RngStream(make_key(seed, stream_id, row)), one stream id per matrix, so a matrix never depends
// on the sizes of the others (changing the number of inputs does not change Wres).
#include "rcnav/esn/reservoir.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Spectra/GenEigsSolver.h>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "rcnav/core/size_check.h"

namespace rcnav::esn {
namespace {

constexpr std::uint64_t kStreamWres = 0x57726573;  // "Wres"
constexpr std::uint64_t kStreamWin = 0x57696e;     // "Win"
constexpr std::uint64_t kStreamWfb = 0x576662;     // "Wfb"
constexpr std::uint64_t kStreamBias = 0x62696173;  // "bias"

constexpr int kMaxSize = 20000;
constexpr int kMaxDim = 100000;
constexpr double kMaxNonZeros = 5e7;  // 400 MB of CSR in double

const char* distribution_name(ReservoirParams::Distribution d) {
  switch (d) {
    case ReservoirParams::Distribution::kUniform: return "uniform";
    case ReservoirParams::Distribution::kNormal: return "normal";
    case ReservoirParams::Distribution::kTernary: return "ternary";
  }
  return "uniform";
}

const char* activation_name(Activation a) { return a == Activation::kTanh ? "tanh" : "identity"; }

void validate_input_weights(const InputWeights& w, const std::string& prefix) {
  check_finite(join_field(prefix, "scale"), w.scale);
  check_nonnegative(join_field(prefix, "scale"), w.scale);
  check_range(join_field(prefix, "p_minus"), w.p_minus, 0.0, 1.0);
  check_range(join_field(prefix, "p_plus"), w.p_plus, 0.0, 1.0);
  if (w.p_minus + w.p_plus > 1.0 + 1e-12)
    throw Error(join_field(prefix, "p_plus"), "p_minus + p_plus must be <= 1");
}

InputWeights input_weights_from_json(JsonReader r, InputWeights w) {
  std::string kind;
  if (r.get("kind", kind)) {
    if (kind == "ternary") w.kind = InputWeights::Kind::kTernary;
    else if (kind == "uniform") w.kind = InputWeights::Kind::kUniform;
    else throw Error(r.field("kind"), "must be \"ternary\" or \"uniform\", got \"" + kind + "\"");
  }
  r.get("scale", w.scale);
  r.get("p_minus", w.p_minus);
  r.get("p_plus", w.p_plus);
  r.finish();
  return w;
}

Json input_weights_to_json(const InputWeights& w) {
  return Json{{"kind", w.kind == InputWeights::Kind::kTernary ? "ternary" : "uniform"},
              {"scale", w.scale},
              {"p_minus", w.p_minus},
              {"p_plus", w.p_plus}};
}

// one row of an input-side matrix (Win or Wfb), drawn from its own stream
void draw_input_matrix(const InputWeights& law, std::uint64_t seed, std::uint64_t stream,
                       Eigen::MatrixXd& m) {
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    RngStream rng(make_key(seed, stream, static_cast<std::uint64_t>(i)));
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      double u = rng.uniform();
      if (law.kind == InputWeights::Kind::kTernary) {
        m(i, c) = u < law.p_minus ? -law.scale : (u < law.p_minus + law.p_plus ? law.scale : 0.0);
      } else {
        m(i, c) = law.scale * (2.0 * u - 1.0);
      }
    }
  }
}

// x rounded to 10 significant digits (through its decimal representation, which is exact and
// the same on every machine)
double round_significant(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9e", x);
  return std::strtod(buf, nullptr);
}

}  // namespace

void ReservoirParams::validate(const std::string& prefix) const {
  auto f = [&](const char* name) { return join_field(prefix, name); };
  check_size(f("size"), size, 1, kMaxSize);
  check_size(f("inputs"), inputs, 0, kMaxDim);
  check_size(f("outputs"), outputs, 1, kMaxDim);
  check_finite(f("connectivity"), connectivity);
  if (!(connectivity > 0.0 && connectivity <= 1.0))
    throw Error(f("connectivity"), "must be in (0, 1]");
  const double m = std::max(1.0, std::round(connectivity * size));
  if (m * size > kMaxNonZeros)
    throw Error(ErrorCode::kLimit, f("connectivity"),
                "Wres would have more than 5e7 non-zeros (size * connectivity * size)");
  check_finite(f("spectral_radius"), spectral_radius);
  check_range(f("spectral_radius"), spectral_radius, 0.0, 1e3);
  validate_input_weights(input, f("input"));
  if (feedback) validate_input_weights(feedback_weights, f("feedback_weights"));
  check_finite(f("bias"), bias);
  check_finite(f("bias_scale"), bias_scale);
  check_nonnegative(f("bias_scale"), bias_scale);
  check_finite(f("leak_rate"), leak_rate);
  if (!(leak_rate > 0.0 && leak_rate <= 1.0)) throw Error(f("leak_rate"), "must be in (0, 1]");
  check_finite(f("state_noise"), state_noise);
  check_nonnegative(f("state_noise"), state_noise);
}

ReservoirParams ReservoirParams::from_json(const Json& j, const std::string& prefix) {
  ReservoirParams p;
  JsonReader r(j, prefix);
  r.get("size", p.size);
  r.get("inputs", p.inputs);
  r.get("outputs", p.outputs);
  r.get("connectivity", p.connectivity);
  std::string s;
  if (r.get("distribution", s)) {
    if (s == "uniform") p.distribution = Distribution::kUniform;
    else if (s == "normal") p.distribution = Distribution::kNormal;
    else if (s == "ternary") p.distribution = Distribution::kTernary;
    else throw Error(r.field("distribution"), "must be \"uniform\", \"normal\" or \"ternary\", got \"" + s + "\"");
  }
  r.get("spectral_radius", p.spectral_radius);
  if (r.has("input")) p.input = input_weights_from_json(r.object("input"), p.input);
  r.get("feedback", p.feedback);
  if (r.has("feedback_weights"))
    p.feedback_weights = input_weights_from_json(r.object("feedback_weights"), p.feedback_weights);
  r.get("bias", p.bias);
  r.get("bias_scale", p.bias_scale);
  r.get("leak_rate", p.leak_rate);
  r.get("state_noise", p.state_noise);
  r.get("noise_in_free_run", p.noise_in_free_run);
  if (r.get("state_noise_at", s)) {
    if (s == "state") p.state_noise_at = NoiseAt::kState;
    else if (s == "activation") p.state_noise_at = NoiseAt::kActivation;
    else throw Error(r.field("state_noise_at"), "must be \"state\" or \"activation\", got \"" + s + "\"");
  }
  if (r.get("activation", s)) {
    if (s == "tanh") p.activation = Activation::kTanh;
    else if (s == "identity") p.activation = Activation::kIdentity;
    else throw Error(r.field("activation"), "must be \"tanh\" or \"identity\", got \"" + s + "\"");
  }
  r.get("seed", p.seed);
  r.finish();
  p.validate(prefix);
  return p;
}

Json ReservoirParams::to_json() const {
  return Json{{"size", size},
              {"inputs", inputs},
              {"outputs", outputs},
              {"connectivity", connectivity},
              {"distribution", distribution_name(distribution)},
              {"spectral_radius", spectral_radius},
              {"input", input_weights_to_json(input)},
              {"feedback", feedback},
              {"feedback_weights", input_weights_to_json(feedback_weights)},
              {"bias", bias},
              {"bias_scale", bias_scale},
              {"leak_rate", leak_rate},
              {"state_noise", state_noise},
              {"noise_in_free_run", noise_in_free_run},
              {"state_noise_at", state_noise_at == NoiseAt::kState ? "state" : "activation"},
              {"activation", activation_name(activation)},
              {"seed", seed}};
}

namespace {

// y = W x for Spectra on the compressed rows: four independent sums per row (1.4x faster than
// Eigen's sparse product here, which the Arnoldi iteration spends ~70 % of its time in)
struct CsrProduct {
  using Scalar = double;
  const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& w;
  Eigen::Index rows() const { return w.rows(); }
  Eigen::Index cols() const { return w.cols(); }
  void perform_op(const double* x, double* y) const {
    const int* outer = w.outerIndexPtr();
    const int* inner = w.innerIndexPtr();
    const double* v = w.valuePtr();
    for (Eigen::Index i = 0; i < w.rows(); ++i) {
      double a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
      int k = outer[i];
      const int end = outer[i + 1];
      for (; k + 4 <= end; k += 4) {
        a0 += v[k] * x[inner[k]];
        a1 += v[k + 1] * x[inner[k + 1]];
        a2 += v[k + 2] * x[inner[k + 2]];
        a3 += v[k + 3] * x[inner[k + 3]];
      }
      for (; k < end; ++k) a0 += v[k] * x[inner[k]];
      y[i] = (a0 + a1) + (a2 + a3);
    }
  }
};

}  // namespace

double spectral_radius(const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& w) {
  RCNAV_ASSERT(w.rows() == w.cols());
  if (!w.isCompressed()) {  // CsrProduct reads the compressed arrays
    Eigen::SparseMatrix<double, Eigen::RowMajor, int> c = w;
    c.makeCompressed();
    return spectral_radius(c);
  }
  const Eigen::Index n = w.rows();
  bool all_zero = true;
  for (Eigen::Index k = 0; k < w.nonZeros(); ++k) {
    if (w.valuePtr()[k] != 0.0) {
      all_zero = false;
      break;
    }
  }
  if (n == 0 || all_zero) return 0.0;
  if (n <= kDenseRadiusMax) {
    // every eigenvalue of the dense matrix: exact to rounding, and cheap at this size
    Eigen::EigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(w), /*computeEigenvectors=*/false);
    if (es.info() == Eigen::Success) return es.eigenvalues().cwiseAbs().maxCoeff();
    throw Error(ErrorCode::kNumerical, "reservoir.spectral_radius", "the dense eigenvalue iteration did not converge");
  }
  // Arnoldi tracking the top kArnoldiEigenvalues (reservoir.h), growing the subspace if needed
  CsrProduct op{w};
  for (int ncv : {kArnoldiSubspace, 2 * kArnoldiSubspace, 4 * kArnoldiSubspace}) {
    const int k = static_cast<int>(std::min<Eigen::Index>(ncv, n));
    Spectra::GenEigsSolver<CsrProduct> solver(op, kArnoldiEigenvalues, k);
    solver.init();  // Spectra's fixed-seed start vector: deterministic
    try {
      solver.compute(Spectra::SortRule::LargestMagn, 1000, kArnoldiTolerance);
    } catch (const std::exception&) {
      continue;
    }
    if (solver.info() == Spectra::CompInfo::Successful) return solver.eigenvalues().cwiseAbs().maxCoeff();
    if (k == n) break;
  }
  throw Error(ErrorCode::kNumerical, "reservoir.spectral_radius",
              "the Arnoldi iteration for the spectral radius of Wres did not converge");
}

namespace {

Reservoir build(const ReservoirParams& params, const double* known_radius) {
  params.validate();
  Reservoir r;
  r.params = params;
  const int n = params.size;
  const int m = static_cast<int>(std::max(1.0, std::round(params.connectivity * n)));

  // Wres: m distinct columns per row (Floyd), sorted, then the values in column order
  std::vector<int> outer(n + 1), inner(static_cast<std::size_t>(n) * m);
  std::vector<double> values(inner.size());
  std::vector<char> taken(n, 0);
  std::vector<int> cols;
  cols.reserve(m);
  for (int i = 0; i < n; ++i) {
    RngStream rng(make_key(params.seed, kStreamWres, static_cast<std::uint64_t>(i)));
    cols.clear();
    for (int j = n - m; j < n; ++j) {
      int c = static_cast<int>(rng.below(static_cast<std::uint64_t>(j) + 1));
      if (taken[c]) c = j;
      taken[c] = 1;
      cols.push_back(c);
    }
    std::sort(cols.begin(), cols.end());
    outer[i] = i * m;
    for (int k = 0; k < m; ++k) {
      taken[cols[k]] = 0;
      double v = 0.0;
      switch (params.distribution) {
        case ReservoirParams::Distribution::kUniform: v = rng.uniform(-1.0, 1.0); break;
        case ReservoirParams::Distribution::kNormal: v = rng.normal(); break;
        case ReservoirParams::Distribution::kTernary: v = rng.uniform() < 0.5 ? -1.0 : 1.0; break;
      }
      inner[static_cast<std::size_t>(i) * m + k] = cols[k];
      values[static_cast<std::size_t>(i) * m + k] = v;
    }
  }
  outer[n] = n * m;
  r.w_res = Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor, int>>(
      n, n, static_cast<Eigen::Index>(inner.size()), outer.data(), inner.data(), values.data());
  r.w_res.makeCompressed();

  // scale to the target radius. The radius is rounded to 10 significant digits first: the last
  // bits of an Arnoldi result depend on the BLAS/ISA in use, the rounded value does not (except
  // when the exact value lies within ~1e-16 of a rounding boundary), so the weights come out
  // bit-identical on every machine.
  r.unscaled_radius = known_radius ? *known_radius : spectral_radius(r.w_res);
  if (params.spectral_radius > 0.0) {
    const double rounded = round_significant(r.unscaled_radius);
    if (!(rounded > 0.0))
      throw Error(ErrorCode::kNumerical, "reservoir.spectral_radius",
                  "Wres has spectral radius 0 and cannot be scaled to the target");
    r.w_res *= params.spectral_radius / rounded;
  }

  r.w_in.resize(n, params.inputs);
  draw_input_matrix(params.input, params.seed, kStreamWin, r.w_in);
  r.w_fb.resize(n, params.feedback ? params.outputs : 0);
  if (params.feedback) draw_input_matrix(params.feedback_weights, params.seed, kStreamWfb, r.w_fb);
  r.bias.resize(n);
  for (int i = 0; i < n; ++i) {
    RngStream rng(make_key(params.seed, kStreamBias, static_cast<std::uint64_t>(i)));
    const double u = rng.uniform(-1.0, 1.0);
    r.bias[i] = params.bias + (params.bias_scale > 0.0 ? params.bias_scale * u : 0.0);
  }
  return r;
}

}  // namespace

Reservoir build_reservoir(const ReservoirParams& params) { return build(params, nullptr); }
Reservoir build_reservoir(const ReservoirParams& params, double unscaled_radius) {
  return build(params, &unscaled_radius);
}

}  // namespace rcnav::esn
