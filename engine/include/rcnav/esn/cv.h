// rcnav/esn/cv.h — choosing the ridge λ by k-fold cross-validation on Gram statistics.
//
// The folds are the groups of a GramAccumulator (each group = a set of whole runs). For every
// candidate (λ_l, fold f) the readout is fitted on the training statistics of the fold (the sum
// of all other groups, added in group order — the same as total − fold, without the
// cancellation) and validated on the held-out group:
//   * Validation::kGram: teacher-forced one-step error from the held-out Gram statistics alone,
//     MSE = (YᵀY − 2 tr(W XᵀY) + tr(W XᵀX Wᵀ)) / n per output (gram_mse) — no second run;
//   * Validation::kFreeRun: the caller's CandidateValidator runs every candidate readout free on
//     the held-out runs of its fold (the trainer batches them in one runner call per reservoir).
// Errors are normalised per output by the variance of the held-out targets (NMSE); λ minimises
// the mean NMSE over folds and outputs (non-finite errors count as +inf; ties -> smaller index),
// and the readout is refitted with it on all groups.
//
// Layout of CvReport::mse / nmse: entry ((l * folds) + f) * outputs + o.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"
#include "rcnav/esn/gram.h"
#include "rcnav/esn/ridge.h"

namespace rcnav::esn {

struct CvOptions {
  enum class Validation { kGram, kFreeRun };
  // hard caps of the readers (Error(kLimit) above them, before any grid is built; a server applies
  // its own, tighter limits on top)
  static constexpr int kMaxLambdas = 1000;  // λ candidates: lambda_count or the lambdas list
  static constexpr int kMaxFolds = 1000;    // folds
  // candidate λ values (each >= 0; at most kMaxLambdas). Empty: no cross-validation, RidgeOptions::lambda is used.
  std::vector<double> lambdas = log_grid(1e-8, 10.0, 10);
  int folds = 3;                            // k in [2, kMaxFolds] (used by the trainer to group runs)
  Validation validation = Validation::kGram;  // how a candidate is scored

  // count values log-spaced from lo to hi inclusive (lo, hi > 0, count >= 1)
  static std::vector<double> log_grid(double lo, double hi, int count);
  void validate(const std::string& prefix = "cv") const;
  // JSON: {"lambdas": [...]} or {"lambda_min", "lambda_max", "lambda_count"}, "folds",
  // "validation": "gram" | "free_run"; lambda_count and the list's length in [1, kMaxLambdas],
  // checked before the grid is built or the list copied
  static CvOptions from_json(const Json& j, const std::string& prefix = "cv");
  Json to_json() const;
  bool operator==(const CvOptions&) const = default;
};

struct CvReport {
  std::vector<double> lambdas;
  int folds = 0;
  int outputs = 0;
  CvOptions::Validation validation = CvOptions::Validation::kGram;
  std::vector<double> mse;        // validation MSE, layout above
  std::vector<double> nmse;       // validation NMSE (held-out variance), layout above
  std::vector<double> mean_nmse;  // per λ: mean over folds and outputs
  int best = -1;                  // index of the chosen λ
  double lambda = 0.0;            // the chosen λ

  std::size_t index(int l, int f, int o) const {
    return (static_cast<std::size_t>(l) * folds + f) * outputs + o;
  }
  Json to_json() const;
};

// A candidate readout of the grid, fitted without fold `fold`.
struct CvCandidate {
  int lambda_index = 0;
  int fold = 0;
  Eigen::MatrixXd w_out;  // M x F
};
// Scores candidates: fills mse and nmse (candidates x M) with each candidate's error on the
// held-out runs of its fold. Called once per cross_validate call, with every candidate.
using CandidateValidator =
    std::function<void(const std::vector<CvCandidate>& candidates, Eigen::MatrixXd& mse, Eigen::MatrixXd& nmse)>;

struct CvResult {
  RidgeResult readout;  // refit on all groups with the chosen λ
  CvReport report;
};

// Cross-validates over cv.lambdas with the groups of gram (finished, >= 2 groups) as folds and
// refits. validator is required for kFreeRun. ctx (optional, > 1 thread) runs the folds in
// parallel with buffers per fold; without it the folds run serially and reuse one set of buffers:
// those of `workspace` when given (what the trainer does inside its per-reservoir work items, with
// its worker's workspace), else buffers made for this call. Results are identical either way.
// bias_col: see ridge.h (unpenalised unless ridge.penalise_bias). field names the options in errors.
CvResult cross_validate(const GramAccumulator& gram, const CvOptions& cv, const RidgeOptions& ridge, int bias_col,
                        const CandidateValidator& validator = {}, ExecutionContext* ctx = nullptr,
                        const std::string& field = "cv", ReadoutWorkspace* workspace = nullptr);

}  // namespace rcnav::esn
