// k-fold cross-validation of the ridge λ from Gram statistics (cv.h).
#include "rcnav/esn/cv.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rcnav/core/error.h"
#include "rcnav/core/size_check.h"
#include "rcnav/esn/metrics.h"

namespace rcnav::esn {

std::vector<double> CvOptions::log_grid(double lo, double hi, int count) {
  RCNAV_ASSERT(lo > 0 && hi > 0 && count >= 1);
  std::vector<double> g(count);
  if (count == 1) {
    g[0] = lo;
    return g;
  }
  const double a = std::log10(lo), b = std::log10(hi);
  for (int i = 0; i < count; ++i) g[i] = std::pow(10.0, a + (b - a) * i / (count - 1));
  g.front() = lo;
  g.back() = hi;
  return g;
}

void CvOptions::validate(const std::string& prefix) const {
  check_cap(join_field(prefix, "lambdas"), static_cast<double>(lambdas.size()), kMaxLambdas);
  for (std::size_t i = 0; i < lambdas.size(); ++i) {
    std::string f = index_field(join_field(prefix, "lambdas"), i);
    check_finite(f, lambdas[i]);
    check_nonnegative(f, lambdas[i]);
  }
  if (folds < 2) throw Error(join_field(prefix, "folds"), "must be >= 2, got " + std::to_string(folds));
  check_cap(join_field(prefix, "folds"), folds, kMaxFolds);
}

static const char* validation_name(CvOptions::Validation v) {
  return v == CvOptions::Validation::kGram ? "gram" : "free_run";
}

CvOptions CvOptions::from_json(const Json& j, const std::string& prefix) {
  CvOptions o;
  JsonReader r(j, prefix);
  // the list's length is bounded before it is copied (the body's own size bounds the JSON)
  if (const Json* l = j.is_object() && j.contains("lambdas") ? &j["lambdas"] : nullptr; l && l->is_array())
    check_cap(r.field("lambdas"), static_cast<double>(l->size()), kMaxLambdas);
  bool explicit_list = r.get("lambdas", o.lambdas);
  double lo = 1e-8, hi = 10.0;
  int count = 10;
  bool lo_set = r.get("lambda_min", lo), hi_set = r.get("lambda_max", hi), n_set = r.get("lambda_count", count);
  if (lo_set || hi_set || n_set) {
    if (explicit_list) throw Error(r.field("lambdas"), "give either lambdas or lambda_min/lambda_max/lambda_count");
    check_positive(r.field("lambda_min"), lo);
    check_positive(r.field("lambda_max"), hi);
    if (hi < lo) throw Error(r.field("lambda_max"), "must be >= lambda_min");
    check_size(r.field("lambda_count"), count, 1, kMaxLambdas);  // before the grid is built
    o.lambdas = log_grid(lo, hi, count);
  }
  r.get("folds", o.folds);
  std::string v;
  if (r.get("validation", v)) {
    if (v == "gram") o.validation = Validation::kGram;
    else if (v == "free_run") o.validation = Validation::kFreeRun;
    else throw Error(r.field("validation"), "unknown validation '" + v + "' (expected gram or free_run)");
  }
  r.finish();
  o.validate(prefix);
  return o;
}

Json CvOptions::to_json() const {
  return Json{{"lambdas", lambdas}, {"folds", folds}, {"validation", validation_name(validation)}};
}

Json CvReport::to_json() const {
  return Json{{"lambdas", lambdas},   {"folds", folds}, {"outputs", outputs},
              {"validation", validation_name(validation)}, {"mse", mse},
              {"nmse", nmse},         {"mean_nmse", mean_nmse}, {"best", best}, {"lambda", lambda}};
}

namespace {

// the sum of gram's groups other than `skip` (-1: all of them), in group order: the first copied,
// the others added (rather than zeroing and adding each: one pass over the F x F matrix less)
void sum_groups(const GramAccumulator& gram, int skip, GramStats& out) {
  bool first = true;
  for (int g = 0; g < gram.groups(); ++g) {
    if (g == skip) continue;
    if (first) out = gram.group(g);
    else out += gram.group(g);
    first = false;
  }
}

}  // namespace

CvResult cross_validate(const GramAccumulator& gram, const CvOptions& cv, const RidgeOptions& ridge, int bias_col,
                        const CandidateValidator& validator, ExecutionContext* ctx, const std::string& field,
                        ReadoutWorkspace* workspace) {
  RCNAV_ASSERT(gram.finished());
  if (cv.lambdas.empty()) throw Error(join_field(field, "lambdas"), "needs at least one candidate");
  const int folds = gram.groups(), m = gram.outputs(), f_count = gram.features();
  if (folds < 2) throw Error(join_field(field, "folds"), "cross-validation needs >= 2 folds, got " + std::to_string(folds));
  const bool free_run = cv.validation == CvOptions::Validation::kFreeRun;
  if (free_run && !validator) throw Error(join_field(field, "validation"), "free_run validation needs a validator");
  const int n_lambda = static_cast<int>(cv.lambdas.size());
  const int unpenalised = ridge.penalise_bias ? -1 : bias_col;
  const std::string ridge_field = join_field(field, "ridge");

  CvResult out;
  CvReport& rep = out.report;
  rep.lambdas = cv.lambdas;
  rep.folds = folds;
  rep.outputs = m;
  rep.validation = cv.validation;
  rep.mse.assign(static_cast<std::size_t>(n_lambda) * folds * m, 0.0);
  rep.nmse.assign(rep.mse.size(), 0.0);

  std::vector<CvCandidate> candidates(static_cast<std::size_t>(n_lambda) * folds);
  // one item per fold: training statistics (sum of the other groups, in group order), every λ
  auto run_fold = [&](int f, GramStats& train, RidgeSolver& solver) {
    sum_groups(gram, f, train);
    const GramStats& held = gram.group(f);
    const Eigen::VectorXd var = held.y_variance();
    // Gram validation: the held-out MSE of `per_product` candidates at a time from one product
    // with the fold's XᵀX (their rows, at most about F of them, so the buffers stay within F x F)
    const int per_product = std::max(1, f_count / m);
    Eigen::MatrixXd w_rows;
    int first = 0;  // the first λ in w_rows
    auto score = [&](int end) {
      const Eigen::VectorXd mse = gram_mse_rows(held, w_rows.topRows(static_cast<Eigen::Index>(end - first) * m));
      for (int l = first; l < end; ++l)
        for (int o = 0; o < m; ++o) {
          const double e = mse(static_cast<Eigen::Index>(l - first) * m + o);
          rep.mse[rep.index(l, f, o)] = e;
          rep.nmse[rep.index(l, f, o)] = nmse_of(e, var(o));
        }
      first = end;
    };
    if (!free_run) w_rows.resize(static_cast<Eigen::Index>(std::min(n_lambda, per_product)) * m, f_count);
    for (int l = 0; l < n_lambda; ++l) {
      RidgeResult r = solver.solve(train, cv.lambdas[l], unpenalised, ridge.jitter, ridge_field);
      if (free_run) {
        CvCandidate& c = candidates[static_cast<std::size_t>(l) * folds + f];
        c.lambda_index = l;
        c.fold = f;
        c.w_out = std::move(r.w_out);
        continue;
      }
      w_rows.middleRows(static_cast<Eigen::Index>(l - first) * m, m) = r.w_out;
      if (l + 1 - first == per_product || l + 1 == n_lambda) score(l + 1);
    }
  };
  // serial: one set of F x F buffers reused for every fold and the refit (the caller's workspace,
  // so no page faults from fresh allocations); parallel: buffers per fold
  ReadoutWorkspace own;
  ReadoutWorkspace& ws = workspace != nullptr ? *workspace : own;
  GramStats& train = ws.stats(ReadoutWorkspace::kCvTrain, f_count, m);
  RidgeSolver& solver = ws.solver(f_count, m, ridge.backend);
  if (ctx != nullptr && ctx->threads() > 1) {
    ctx->parallel_for(folds, [&](std::size_t fi) {
      GramStats t(f_count, m);
      RidgeSolver s(f_count, m, ridge.backend);
      run_fold(static_cast<int>(fi), t, s);
    });
  } else {
    for (int f = 0; f < folds; ++f) run_fold(f, train, solver);
  }

  if (free_run) {
    Eigen::MatrixXd mse = Eigen::MatrixXd::Zero(candidates.size(), m);
    Eigen::MatrixXd nmse = Eigen::MatrixXd::Zero(candidates.size(), m);
    validator(candidates, mse, nmse);
    RCNAV_ASSERT(mse.rows() == static_cast<Eigen::Index>(candidates.size()) && mse.cols() == m);
    RCNAV_ASSERT(nmse.rows() == mse.rows() && nmse.cols() == m);
    for (std::size_t c = 0; c < candidates.size(); ++c)
      for (int o = 0; o < m; ++o) {
        rep.mse[rep.index(candidates[c].lambda_index, candidates[c].fold, o)] = mse(c, o);
        rep.nmse[rep.index(candidates[c].lambda_index, candidates[c].fold, o)] = nmse(c, o);
      }
  }

  // choose λ: mean NMSE over folds and outputs, non-finite counts as +inf
  rep.mean_nmse.assign(n_lambda, 0.0);
  double best = std::numeric_limits<double>::infinity();
  rep.best = 0;
  for (int l = 0; l < n_lambda; ++l) {
    double s = 0.0;
    for (int f = 0; f < folds; ++f)
      for (int o = 0; o < m; ++o) {
        double v = rep.nmse[rep.index(l, f, o)];
        s += std::isfinite(v) ? v : std::numeric_limits<double>::infinity();
      }
    rep.mean_nmse[l] = s / (static_cast<double>(folds) * m);
    if (rep.mean_nmse[l] < best) {
      best = rep.mean_nmse[l];
      rep.best = l;
    }
  }
  rep.lambda = cv.lambdas[rep.best];

  sum_groups(gram, -1, train);
  // the validator may have used the workspace's solver too: fetch it again
  out.readout = ws.solver(f_count, m, ridge.backend).solve(train, rep.lambda, unpenalised, ridge.jitter, ridge_field);
  return out;
}

}  // namespace rcnav::esn
