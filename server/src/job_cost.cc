// The cost of every job kind, from its typed config (rcnav::Cost: flops and peak bytes, each
// share charged to the request field responsible). The constants per row and per step were
// measured on the job service (docs/server.md, "Limits": the train, evaluate and simulate estimates
// are 1.0 to 1.4 times the measured peaks); the formulas count the dominant terms:
//   reservoir step   2 nnz(Wres) + 2 N (inputs + fed-back outputs) + 10 N     (sparse step, tanh)
//   Gram row         F² + 2 F O                                               (XᵀX, XᵀY)
//   ridge solve      F³ / 3 + 2 F² O + 2 F²                                   (Cholesky, solve)
// with N units, F readout features and O outputs.
#include <algorithm>

#include "rcnav/data/dataset.h"
#include "rcnav/server/job_configs.h"

namespace rcnav::server {

namespace {

// a stored dataset row in memory: distance, colour, contact (17 doubles each), actuator, x, y,
// heading (doubles) and location, target, episode (int32)
using data::kDatasetBytesPerRow;
// a stored dataset being loaded: loaded_row_bytes() (model_data.h) per row, the npz file's buffer
// beside the decoded arrays (measured: an evaluate of 50,000 rows of a robot run peaked at 59 MB
// where the dataset counted once gave 41 MB)
// a number of a result array (predictions, desired values, paths) as JSON, then as text
constexpr double kResultBytesPerValue = 24;
// peak memory of a simulation: every robot's growing dataset vectors (with their growth slack:
// up to twice the 452 B of a row just after a doubling), and, for the robot being stored, its
// copy and the npz writer's buffers (docs/server.md, "Limits": 1 robot x 400,000 / 524,300 /
// 1,000,000 steps peaked at 774 / 982 / 1799 MB, 2 x 1,000,000 at 2328 MB, 4 x 250,000 at 875 MB,
// 8 x 131,100 at 975 MB; these constants estimate 1.1 to 1.4 times those)
constexpr double kSimulateBytesPerRow = 850;
constexpr double kStoreBytesPerStep = 1500;
// work of one robot step in flop-equivalents: 17 rays against the walls and objects, the
// controller and the motion (measured: a robot step took as long as 2e4 flop of a train job)
constexpr double kFlopsPerRobotStep = 2e4;

double step_flops(const esn::ReservoirParams& p) {
  const double n = p.size, nnz = p.connectivity * n * n;
  return 2 * nnz + 2 * n * (p.inputs + (p.feedback ? p.outputs : 0)) + 10 * n;
}

// CSR Wres (value + column index per entry), Win, Wfb, bias and a few state vectors
double weight_bytes(const esn::ReservoirParams& p) {
  const double n = p.size, nnz = p.connectivity * n * n;
  return nnz * 12 + n * (p.inputs + (p.feedback ? p.outputs : 0)) * 8 + 8 * n * 8;
}

double solve_flops(double f, double o) { return f * f * f / 3 + 2 * f * f * o + 2 * f * f; }

double features_of(const esn::FeatureSpec& s, const esn::ReservoirParams& p) {
  return s.count(p.size, p.inputs, p.outputs);
}

}  // namespace

Cost SimulateJob::cost() const {
  Cost c;
  const double rows = static_cast<double>(steps) * robots;
  c.add_robot("steps", rows, rows * kFlopsPerRobotStep);
  c.add_bytes("steps", rows * kSimulateBytesPerRow + static_cast<double>(steps) * kStoreBytesPerStep);
  return c;
}

// Train, stage by stage: the harvest (reservoir steps and Gram rows), the fit (one solve, or L λ
// x k folds candidates and a refit), free-run validation of the candidates, free-run training
// rounds (each a free run over the anchors' horizons, Gram rows and a solve; for every candidate
// with validate_candidates).
Cost TrainJob::cost() const {
  const esn::ReservoirParams& p = reservoir;
  const double T = static_cast<double>(end - begin), N = p.size, I = p.inputs, O = p.outputs;
  const double F = features_of(readout.features, p), step = step_flops(p);
  const bool cv = !readout.cv.lambdas.empty();
  const double L = cv ? static_cast<double>(readout.cv.lambdas.size()) : 0.0, k = cv ? readout.cv.folds : 1;
  Cost c;
  c.add_bytes("dataset", static_cast<double>(dataset_rows) * dataset_row_bytes);
  c.add_bytes("end", T * (I + O) * 8);
  // the weights and the Gram statistics: a group per fold, the total, a working copy and the
  // solver's factor (measured: N = 2500 on 5,000 rows with a fixed λ peaked at 210 MB, estimated
  // 220 MB; without the factor and the npz buffer 166 MB)
  c.add_bytes("reservoir.size", weight_bytes(p) + (k + 3) * F * F * 8);
  c.add_reservoir("end", N * T, T * (step + F * F + 2 * F * O));
  c.add_ridge("reservoir.size", 1, solve_flops(F, O));
  if (cv) {
    // a fold's training sums and the solver's working copy (measured: N = 2000 on 10,000 rows with
    // 5 λ x 3 folds peaked at 223 MB; without these the estimate was 217 MB)
    c.add_bytes("reservoir.size", 2 * F * F * 8);
    c.add_ridge("readout.cv.lambda_count", L * k, L * k * (solve_flops(F, O) + (k + 1) * F * F));
    if (readout.cv.validation == esn::CvOptions::Validation::kFreeRun) {
      // every candidate runs free over its held-out fold: L x the rows in all
      c.add_reservoir("readout.cv.lambda_count", L * N * T, L * T * (step + 2 * F * O));
      c.add_bytes("readout.cv.lambda_count", L * k * (N + O * F + 2 * O) * 8);
    }
  }
  const esn::FreeRunTrainingOptions& fr = readout.free_run_training;
  if (fr.rounds > 0) {
    const double rows = T / fr.anchor_every * fr.horizon;  // free-run rows of one round
    const double each = fr.validate_candidates ? std::max(1.0, L * k) : 1.0;
    const double work = fr.rounds * each * (rows * (step + F * F + 2 * F * O) + solve_flops(F, O));
    c.add_reservoir("readout.free_run_training.rounds", fr.rounds * each * rows * N, work);
    // the teacher-forced states of every training row are kept for the anchors (esn::train:
    // rows x N doubles; 40 GB for 5000 units x 1,000,000 rows); the free runs of a round are one
    // batch, a column per anchor, each with its state and a feature block of up to block_rows
    // rows (min(horizon, block_rows) x (F + O) doubles); the rounds' Gram sums and solver
    // (measured: N = 500 / 1000 on 20,000 / 50,000 rows with 2 rounds peaked at 203 / 932 MB,
    // estimated 212 / 958 MB)
    const double anchors = T / fr.anchor_every + 1;
    c.add_bytes("end", T * N * 8);
    c.add_bytes("readout.free_run_training.horizon",
                anchors * (N + std::min<double>(fr.horizon, readout.block_rows) * (F + O)) * 8);
    c.add_bytes("readout.free_run_training.rounds", 5 * F * F * 8);
    if (fr.validate_candidates)
      c.add_bytes("readout.free_run_training.validate_candidates", L * k * F * F * 8);
  }
  return c;
}

namespace {

// what running a stored model over `rows` rows holds: the dataset, its matrices, the weights
void add_model_bytes(Cost& c, const StoredModel& m, double rows, const std::string& rows_field) {
  const double I = m.reservoir.inputs, O = m.reservoir.outputs;
  c.add_bytes("dataset", static_cast<double>(m.dataset_rows) * m.dataset_row_bytes);
  c.add_bytes(rows_field, rows * (I + O) * 8 + 3 * rows * O * 8);  // inputs, targets, predictions
  c.add_bytes(rows_field, 4 * rows * O * kResultBytesPerValue);  // the result: predicted, desired, paths
  c.add_bytes("model", weight_bytes(m.reservoir));
}

double model_step_flops(const StoredModel& m) {
  const double F = features_of(m.features, m.reservoir);
  return step_flops(m.reservoir) + 2 * F * m.reservoir.outputs;
}

}  // namespace

Cost EvaluateJob::cost() const {
  const double T = static_cast<double>(end - begin);
  Cost c;
  add_model_bytes(c, stored, T, "end");
  c.add_reservoir("end", stored.reservoir.size * T, T * model_step_flops(stored));
  return c;
}

Cost DreamJob::cost() const {
  Cost c;
  add_model_bytes(c, stored, static_cast<double>(prefix + steps), "steps");
  const double n = stored.reservoir.size, step = model_step_flops(stored);
  c.add_reservoir("prefix", n * static_cast<double>(prefix), static_cast<double>(prefix) * step);
  c.add_reservoir("steps", n * static_cast<double>(steps), static_cast<double>(steps) * step);
  return c;
}

Cost experiment_cost(const exp::Experiment& e) {
  Cost c = e.cost();
  std::map<std::string, double> work, bytes;
  for (const auto& [f, v] : c.work_by_field) work[join_field("config", f)] += v;
  for (const auto& [f, v] : c.bytes_by_field) bytes[join_field("config", f)] += v;
  c.work_by_field = std::move(work);
  c.bytes_by_field = std::move(bytes);
  return c;
}

}  // namespace rcnav::server
