// rcnav/esn/ridge.h — ridge regression of a readout from Gram statistics.
//
// Given the Gram statistics of the training samples (gram.h) the readout solves
//
//   (XᵀX + λ D) Wᵀ = XᵀY,    D = I, or I with a 0 for the bias column (penalise_bias = false),
//
// and returns w_out = W (M x F, y = w_out z). The symmetric positive definite system is solved by
// a Cholesky factorisation behind a small backend factory:
//   kEigen   — Eigen's blocked in-place LLT on the dense lower triangle (its own vectorised
//              kernels, AVX-512 with -march=native; below F = 1024 with the engine's own
//              panel solve, ridge.cc);
//   kLapack  — LAPACK dpotrf/dpotrs from OpenBLAS on the dense upper triangle;
//   kCholmod — SuiteSparse CHOLMOD (supernodal, natural ordering) on the dense upper triangle
//              stored as a CHOLMOD sparse matrix; the symbolic analysis is done once per size.
// kAuto picks the fastest of the three for the build's instruction set (bench/readout_bench.cc,
// numbers in docs/engine-readout.md): kEigen in AVX-512 builds (1.2-1.5x faster than OpenBLAS's
// Haswell-kernel LAPACK at F = 100-2000), kLapack in AVX2 builds (1.5x faster than Eigen's AVX2
// LLT at F = 1000-4000). RidgeResult::backend tells which one solved.
//
// Failure handling (never NaN weights):
//  * non-finite Gram entries or λ -> Error(kNumerical) naming the field;
//  * a matrix that is not numerically positive definite (λ = 0 with dependent features, an
//    unused input column, ...) is retried with a diagonal jitter of jitter * mean(diag(XᵀX)),
//    then 100x and 10⁴x that; the jitter used is reported in RidgeResult::jitter. If that still
//    fails, Error(kNumerical, field + ".lambda", ...);
//  * non-finite weights after the solve -> Error(kNumerical).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rcnav/core/json_read.h"
#include "rcnav/esn/gram.h"
#include "rcnav/esn/readout.h"

namespace rcnav::esn {

enum class RidgeBackend { kAuto, kLapack, kCholmod, kEigen };
const char* ridge_backend_name(RidgeBackend b);  // "auto", "lapack", "cholmod", "eigen"
// inverse of ridge_backend_name; Error(field, ...) for an unknown name
RidgeBackend parse_ridge_backend(const std::string& name, const std::string& field);

struct RidgeOptions {
  double lambda = 1e-6;        // λ >= 0 (used as is when no CV grid is given)
  bool penalise_bias = false;  // false: the bias column of z is not penalised (D_bias = 0)
  RidgeBackend backend = RidgeBackend::kAuto;  // Cholesky backend
  double jitter = 1e-12;       // relative diagonal jitter of the fallback (> 0), see above

  void validate(const std::string& prefix = "ridge") const;
  static RidgeOptions from_json(const Json& j, const std::string& prefix = "ridge");
  Json to_json() const;
  bool operator==(const RidgeOptions&) const = default;
};

struct RidgeResult {
  Eigen::MatrixXd w_out;   // M x F
  double lambda = 0.0;     // λ used
  double jitter = 0.0;     // absolute value added to the whole diagonal by the fallback (0: none)
  RidgeBackend backend = RidgeBackend::kEigen;  // backend that solved it
};

// Index of the bias column of z (the last one) or -1 when the spec has no bias.
int bias_column(const FeatureSpec& spec, int n, int inputs, int outputs);

// A dense symmetric positive definite solver with its workspace for one size.
class CholeskySolver {
 public:
  virtual ~CholeskySolver() = default;
  // Factors a (n x n, symmetric: LAPACK and CHOLMOD read its upper triangle, Eigen its lower).
  // a is used as workspace and left with unspecified contents of the same size (no copy for
  // LAPACK and Eigen). False when not positive definite.
  virtual bool factor(Eigen::MatrixXd& a) = 0;
  // b (n x k) := A⁻¹ b, with the last successful factorisation
  virtual void solve(Eigen::MatrixXd& b) = 0;
  virtual RidgeBackend backend() const = 0;
  // the triangle factor() reads: lower (Eigen) or upper (LAPACK, CHOLMOD)
  virtual bool reads_lower() const { return false; }
};
// the backend kAuto stands for (other values unchanged)
RidgeBackend resolve_ridge_backend(RidgeBackend backend);
// kAuto resolves to the default backend
std::unique_ptr<CholeskySolver> make_cholesky_solver(RidgeBackend backend, int n);

// Ridge solves for one (F, M) with preallocated workspace, reused across λ and folds.
class RidgeSolver {
 public:
  RidgeSolver(int features, int outputs, RidgeBackend backend = RidgeBackend::kAuto);
  // Solves for one λ; unpenalised_column is the bias column when it is not penalised, else -1.
  // `field` names the option in errors (for example "reservoirs[3].ridge").
  RidgeResult solve(const GramStats& g, double lambda, int unpenalised_column, double jitter,
                    const std::string& field = "ridge");

 private:
  int features_, outputs_;
  std::unique_ptr<CholeskySolver> chol_;
  Eigen::MatrixXd a_;  // F x F
  Eigen::MatrixXd b_;  // F x M
};

// The buffers of readout fits that one worker reuses across reservoirs, folds and free-run
// training rounds: a RidgeSolver (its F x F system and Cholesky factor) and numbered F x F
// statistics buffers. Each is allocated on first use and again only when its shape changes, so a
// worker's big matrices are allocated and first touched once per shape instead of once per
// reservoir or fold (above glibc's mmap threshold every fresh F x F matrix is a new mapping,
// faulted in page by page and unmapped at the end). Not thread-safe: one per worker.
class ReadoutWorkspace {
 public:
  // the solver of shape (features, outputs) with that backend
  RidgeSolver& solver(int features, int outputs, RidgeBackend backend = RidgeBackend::kAuto);
  // statistics buffer number `slot`, shape (features, outputs), contents unspecified (callers
  // assign or set_zero() it)
  GramStats& stats(std::size_t slot, int features, int outputs);
  // the slots the engine's callers use (distinct, so nested users never share a buffer)
  static constexpr std::size_t kCvTrain = 0;          // cross_validate: the training folds' sum
  static constexpr std::size_t kRoundsAll = 1;        // free-run training: every row so far
  static constexpr std::size_t kRoundsGroups = 2;     // free-run training: per group, slots 2 ...

 private:
  std::unique_ptr<RidgeSolver> solver_;
  int solver_features_ = 0, solver_outputs_ = 0;
  RidgeBackend solver_backend_ = RidgeBackend::kAuto;
  std::vector<std::unique_ptr<GramStats>> stats_;
};

// One-off convenience: validates the options and solves with options.lambda.
RidgeResult solve_ridge(const GramStats& g, const RidgeOptions& options, int bias_col,
                        const std::string& field = "ridge");

}  // namespace rcnav::esn
