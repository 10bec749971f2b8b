// Ridge readouts: Cholesky backends (Eigen LLT, LAPACK from OpenBLAS, CHOLMOD) and the fallback policy.
#include "rcnav/esn/ridge.h"

#include <cholmod.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "rcnav/core/error.h"

extern "C" {
// LAPACK (Fortran symbols, provided by OpenBLAS)
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info);
void dpotrs_(const char* uplo, const int* n, const int* nrhs, const double* a, const int* lda, double* b,
             const int* ldb, int* info);
}

namespace rcnav::esn {

const char* ridge_backend_name(RidgeBackend b) {
  switch (b) {
    case RidgeBackend::kAuto: return "auto";
    case RidgeBackend::kLapack: return "lapack";
    case RidgeBackend::kEigen: return "eigen";
    case RidgeBackend::kCholmod: return "cholmod";
  }
  return "?";
}

RidgeBackend parse_ridge_backend(const std::string& name, const std::string& field) {
  if (name == "auto") return RidgeBackend::kAuto;
  if (name == "lapack") return RidgeBackend::kLapack;
  if (name == "eigen") return RidgeBackend::kEigen;
  if (name == "cholmod") return RidgeBackend::kCholmod;
  throw Error(field, "unknown ridge backend '" + name + "' (expected auto, eigen, lapack or cholmod)");
}

void RidgeOptions::validate(const std::string& prefix) const {
  check_nonnegative(join_field(prefix, "lambda"), lambda);
  check_finite(join_field(prefix, "lambda"), lambda);
  check_positive(join_field(prefix, "jitter"), jitter);
  check_finite(join_field(prefix, "jitter"), jitter);
}

RidgeOptions RidgeOptions::from_json(const Json& j, const std::string& prefix) {
  RidgeOptions o;
  JsonReader r(j, prefix);
  r.get("lambda", o.lambda);
  r.get("penalise_bias", o.penalise_bias);
  std::string backend;
  if (r.get("backend", backend)) o.backend = parse_ridge_backend(backend, r.field("backend"));
  r.get("jitter", o.jitter);
  r.finish();
  o.validate(prefix);
  return o;
}

Json RidgeOptions::to_json() const {
  return Json{{"lambda", lambda},
              {"penalise_bias", penalise_bias},
              {"backend", ridge_backend_name(backend)},
              {"jitter", jitter}};
}

int bias_column(const FeatureSpec& spec, int n, int inputs, int outputs) {
  return spec.bias ? spec.count(n, inputs, outputs) - 1 : -1;
}

namespace {

class LapackCholesky final : public CholeskySolver {
 public:
  // l_ is never read before factor() swaps a factor into it, so it is not zeroed (issue 13)
  explicit LapackCholesky(int n) : n_(n), l_(n, n) {}
  bool factor(Eigen::MatrixXd& a) override {
    RCNAV_ASSERT(a.rows() == n_ && a.cols() == n_);
    int info = 0;
    dpotrf_("U", &n_, a.data(), &n_, &info);
    l_.swap(a);  // keep the factor; a gets the previous buffer (same size)
    return info == 0;
  }
  void solve(Eigen::MatrixXd& b) override {
    RCNAV_ASSERT(b.rows() == n_);
    int k = static_cast<int>(b.cols()), info = 0;
    dpotrs_("U", &n_, &k, l_.data(), &n_, b.data(), &n_, &info);
    RCNAV_ASSERT(info == 0);
  }
  RidgeBackend backend() const override { return RidgeBackend::kLapack; }

 private:
  int n_;
  Eigen::MatrixXd l_;
};

// A21 := A21 L11⁻ᵀ, the panel of a blocked Cholesky: r x b at a, L11 b x b lower at l (both
// column-major, leading dimension lda). Each row of A21 is a forward substitution of its own;
// they go kRows at a time, so that every step is one vector operation over the rows. Eigen's own
// triangular solve is slower on these thin panels: 8 ridge solves at F = 400 take 3.76 ms with
// it and 3.45 ms with this (bench/readout_bench.cc RidgeGrid/eigen/400, docs/PERFORMANCE.md).
template <int M>  // M rows of the panel at a (M > 0: a full block of M; 0: m < 16 rows, the last ones)
void panel_rows(const double* l, double* a, int m, Eigen::Index b, Eigen::Index lda) {
  constexpr int kMax = M > 0 ? M : 16;
  const int rows = M > 0 ? M : m;
  for (Eigen::Index j = 0; j < b; ++j) {
    double* aj = a + j * lda;
    double v[kMax];
    for (int q = 0; q < rows; ++q) v[q] = aj[q];
    for (Eigen::Index k = 0; k < j; ++k) {
      const double ljk = l[j + k * lda];
      const double* ak = a + k * lda;
      for (int q = 0; q < rows; ++q) v[q] -= ljk * ak[q];
    }
    const double d = l[j + j * lda];
    for (int q = 0; q < rows; ++q) aj[q] = v[q] / d;
  }
}

void panel_solve(const double* l, double* a, Eigen::Index r, Eigen::Index b, Eigen::Index lda) {
  Eigen::Index i = 0;
  for (; i + 16 <= r; i += 16) panel_rows<16>(l, a + i, 16, b, lda);
  if (i < r) panel_rows<0>(l, a + i, static_cast<int>(r - i), b, lda);
}

// The blocked right-looking Cholesky of Eigen's LLT (L L^T = A on the lower triangle of a, in
// place), with panel_solve for the panels: Eigen's unblocked factorisation of each diagonal block
// and its rank update of the trailing matrix. False when A is not numerically positive definite.
bool blocked_llt_lower(Eigen::MatrixXd& a) {
  const Eigen::Index n = a.rows();
  // Eigen's block size (48 at F = 402, 128 from F = 1024 on). With blocks of 128 panel_solve was
  // not faster than Eigen's triangular solve (8 solves at F = 4000: 3.4-4.0 against 3.4-3.6 s),
  // so there Eigen's LLT runs as it is
  const Eigen::Index block = std::clamp<Eigen::Index>(n / 8 / 16 * 16, 8, 128);
  if (n < 32 || block >= 128) return Eigen::internal::llt_inplace<double, Eigen::Lower>::blocked(a) == -1;
  for (Eigen::Index k = 0; k < n; k += block) {
    const Eigen::Index b = std::min(block, n - k), r = n - k - b;
    auto a11 = a.block(k, k, b, b);
    if (Eigen::internal::llt_inplace<double, Eigen::Lower>::unblocked(a11) != -1) return false;
    if (r == 0) continue;
    panel_solve(&a(k, k), &a(k + b, k), r, b, n);
    a.block(k + b, k + b, r, r).selfadjointView<Eigen::Lower>().rankUpdate(a.block(k + b, k, r, b), -1.0);
  }
  return true;
}

// Eigen's LLT in place on the lower triangle (its own AVX-512 kernels with -march=native,
// independent of the OpenBLAS kernel the machine pins), with the panels by panel_solve
class EigenCholesky final : public CholeskySolver {
 public:
  explicit EigenCholesky(int n) : n_(n), l_(n, n) {}  // not zeroed: see LapackCholesky
  bool factor(Eigen::MatrixXd& a) override {
    RCNAV_ASSERT(a.rows() == n_ && a.cols() == n_);
    // blocked right-looking Cholesky on the lower triangle of a (column-major, the fast
    // direction for Eigen): L Lᵀ = A
    const bool ok = blocked_llt_lower(a);
    l_.swap(a);
    return ok;
  }
  void solve(Eigen::MatrixXd& b) override {
    RCNAV_ASSERT(b.rows() == n_);
    const Eigen::MatrixXd& l = l_;
    l.triangularView<Eigen::Lower>().solveInPlace(b);              // L z = b
    l.triangularView<Eigen::Lower>().transpose().solveInPlace(b);  // Lᵀ x = z
  }
  RidgeBackend backend() const override { return RidgeBackend::kEigen; }
  bool reads_lower() const override { return true; }

 private:
  int n_;
  Eigen::MatrixXd l_;
};

// The dense matrix as a CHOLMOD sparse matrix holding every entry of the upper triangle.
class CholmodCholesky final : public CholeskySolver {
 public:
  explicit CholmodCholesky(int n) : n_(n) {
    cholmod_start(&c_);
    c_.print = 0;
    c_.error_handler = nullptr;
    c_.nmethods = 1;
    c_.method[0].ordering = CHOLMOD_NATURAL;
    c_.postorder = 0;
    c_.supernodal = CHOLMOD_SUPERNODAL;
    c_.quick_return_if_not_posdef = 1;
    const std::size_t nnz = static_cast<std::size_t>(n) * (n + 1) / 2;
    a_ = cholmod_allocate_sparse(n, n, nnz, 1, 1, 1, CHOLMOD_REAL, &c_);
    RCNAV_ASSERT(a_ != nullptr);
    int* p = static_cast<int*>(a_->p);
    int* idx = static_cast<int*>(a_->i);
    std::size_t k = 0;
    for (int j = 0; j < n; ++j) {
      p[j] = static_cast<int>(k);
      for (int i = 0; i <= j; ++i) idx[k++] = i;
    }
    p[n] = static_cast<int>(k);
    l_ = cholmod_analyze(a_, &c_);
    RCNAV_ASSERT(l_ != nullptr);
  }
  ~CholmodCholesky() override {
    cholmod_free_factor(&l_, &c_);
    cholmod_free_sparse(&a_, &c_);
    cholmod_finish(&c_);
  }
  bool factor(Eigen::MatrixXd& a) override {
    RCNAV_ASSERT(a.rows() == n_ && a.cols() == n_);
    double* x = static_cast<double*>(a_->x);
    std::size_t k = 0;
    for (int j = 0; j < n_; ++j) {
      std::memcpy(x + k, a.data() + static_cast<std::size_t>(j) * n_, sizeof(double) * (j + 1));
      k += j + 1;
    }
    cholmod_factorize(a_, l_, &c_);
    return c_.status == CHOLMOD_OK && l_->minor == static_cast<std::size_t>(n_);
  }
  void solve(Eigen::MatrixXd& b) override {
    RCNAV_ASSERT(b.rows() == n_);
    cholmod_dense bd;
    std::memset(&bd, 0, sizeof(bd));
    bd.nrow = n_;
    bd.ncol = b.cols();
    bd.nzmax = b.size();
    bd.d = n_;
    bd.x = b.data();
    bd.xtype = CHOLMOD_REAL;
    bd.dtype = CHOLMOD_DOUBLE;
    cholmod_dense* x = cholmod_solve(CHOLMOD_A, l_, &bd, &c_);
    RCNAV_ASSERT(x != nullptr);
    std::memcpy(b.data(), x->x, sizeof(double) * b.size());
    cholmod_free_dense(&x, &c_);
  }
  RidgeBackend backend() const override { return RidgeBackend::kCholmod; }

 private:
  int n_;
  cholmod_common c_;
  cholmod_sparse* a_ = nullptr;
  cholmod_factor* l_ = nullptr;
};

bool all_finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

}  // namespace

RidgeBackend resolve_ridge_backend(RidgeBackend backend) {
  // kAuto: the fastest at every size we measured (docs/engine-readout.md): Eigen's LLT where it
  // compiles to AVX-512, OpenBLAS's dpotrf otherwise (1.5x faster than Eigen's AVX2 LLT at
  // F = 1000-4000 on an AVX2-only EPYC)
  if (backend != RidgeBackend::kAuto) return backend;
  return kGramByEigen ? RidgeBackend::kEigen : RidgeBackend::kLapack;
}

std::unique_ptr<CholeskySolver> make_cholesky_solver(RidgeBackend backend, int n) {
  RCNAV_ASSERT(n >= 1);
  switch (resolve_ridge_backend(backend)) {
    case RidgeBackend::kCholmod: return std::make_unique<CholmodCholesky>(n);
    case RidgeBackend::kLapack: return std::make_unique<LapackCholesky>(n);
    case RidgeBackend::kAuto:
    case RidgeBackend::kEigen: return std::make_unique<EigenCholesky>(n);
  }
  return nullptr;
}

RidgeSolver::RidgeSolver(int features, int outputs, RidgeBackend backend)
    : features_(features),
      outputs_(outputs),
      chol_(make_cholesky_solver(backend, features)),
      a_(features, features),  // not zeroed: solve() writes the triangle the backend reads, and only that is read
      b_(features, outputs) {}

RidgeResult RidgeSolver::solve(const GramStats& g, double lambda, int unpenalised_column, double jitter,
                               const std::string& field) {
  RCNAV_ASSERT(g.features() == features_ && g.outputs() == outputs_);
  if (!std::isfinite(lambda) || lambda < 0)
    throw Error(ErrorCode::kNumerical, join_field(field, "lambda"), "must be finite and >= 0");
  // a NaN/Inf feature makes its diagonal entry of XᵀX non-finite, and |(XᵀX)_ij| <= sqrt(d_i d_j)
  // bounds the rest, so the diagonal and XᵀY are enough (O(F M) instead of O(F²))
  if (!g.xtx.diagonal().allFinite() || !all_finite(g.xty))
    throw Error(ErrorCode::kNumerical, field, "the Gram matrices contain non-finite values (NaN/Inf states or targets)");
  if (g.count == 0) throw Error(ErrorCode::kNumerical, field, "no training samples");

  const double mean_diag = std::max(g.xtx.diagonal().mean(), 1e-300);
  RidgeResult res;
  res.lambda = lambda;
  res.backend = chol_->backend();
  bool ok = false;
  double extra = 0.0;
  for (int attempt = 0; attempt < 4 && !ok; ++attempt) {
    extra = attempt == 0 ? 0.0 : jitter * mean_diag * std::pow(100.0, attempt - 1);
    // only the triangle the backend reads (finished Gram statistics are symmetric)
    const int f = features_;
    for (int j = 0; j < f; ++j) {
      const std::size_t col = static_cast<std::size_t>(j) * f;
      if (chol_->reads_lower())
        std::memcpy(a_.data() + col + j, g.xtx.data() + col + j, sizeof(double) * (f - j));
      else
        std::memcpy(a_.data() + col, g.xtx.data() + col, sizeof(double) * (j + 1));
    }
    for (int i = 0; i < features_; ++i) a_(i, i) += (i == unpenalised_column ? 0.0 : lambda) + extra;
    ok = chol_->factor(a_);
  }
  if (!ok)
    throw Error(ErrorCode::kNumerical, join_field(field, "lambda"),
                "XᵀX + λD is not positive definite even with a diagonal jitter of " + std::to_string(extra) +
                    "; increase lambda or remove constant/duplicate features");
  res.jitter = extra;
  b_ = g.xty;
  chol_->solve(b_);
  if (!all_finite(b_))
    throw Error(ErrorCode::kNumerical, join_field(field, "lambda"),
                "the ridge solution is not finite (ill-conditioned system); increase lambda");
  res.w_out = b_.transpose();
  return res;
}

RidgeSolver& ReadoutWorkspace::solver(int features, int outputs, RidgeBackend backend) {
  backend = resolve_ridge_backend(backend);
  if (!solver_ || solver_features_ != features || solver_outputs_ != outputs || solver_backend_ != backend) {
    solver_.reset();  // the old buffers go before the new ones are made
    solver_ = std::make_unique<RidgeSolver>(features, outputs, backend);
    solver_features_ = features;
    solver_outputs_ = outputs;
    solver_backend_ = backend;
  }
  return *solver_;
}

GramStats& ReadoutWorkspace::stats(std::size_t slot, int features, int outputs) {
  if (stats_.size() <= slot) stats_.resize(slot + 1);
  std::unique_ptr<GramStats>& s = stats_[slot];
  if (!s || s->features() != features || s->outputs() != outputs) {
    s.reset();
    s = std::make_unique<GramStats>(features, outputs);
  }
  return *s;
}

RidgeResult solve_ridge(const GramStats& g, const RidgeOptions& options, int bias_col, const std::string& field) {
  options.validate(field);
  RidgeSolver s(g.features(), g.outputs(), options.backend);
  return s.solve(g, options.lambda, options.penalise_bias ? -1 : bias_col, options.jitter, field);
}

}  // namespace rcnav::esn
