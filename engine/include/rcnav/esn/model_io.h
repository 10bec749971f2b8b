// rcnav/esn/model_io.h — trained models on disk, and .npy exports of runs.
//
// A model directory holds (format described in docs/model-format.md):
//
//   model.json          metadata: format "rcnav-model", version, ReservoirParams (incl. seed),
//                       unscaled spectral radius, readout FeatureSpec / λ / bias penalty, and
//                       for every array its file name, shape and dtype
//   w_res_indptr.npy    Wres in CSR: int32 (N+1), int32 (nnz), float64 (nnz) — exactly what
//   w_res_indices.npy     scipy.sparse.csr_matrix((data, indices, indptr), shape=(N, N)) reads
//   w_res_data.npy
//   w_in.npy            float64 (N, inputs)
//   w_fb.npy            float64 (N, outputs) (N x 0 without feedback)
//   bias.npy            float64 (N,)
//   w_out.npy           float64 (outputs, features): y(t+1) = w_out @ z(t)
//   state.npy           optional float64 (N,): a saved reservoir state x(t)
//   output.npy          optional float64 (outputs,): the output y(t) that goes with it
//
// The weights are stored, not rebuilt from the seed, so a loaded model is bit-identical to the
// saved one. Loading checks every file and shape; a malformed directory gives an rcnav::Error
// whose field names the file (and the JSON field), e.g. "model.json.readout.lambda" or "w_in.npy".
#pragma once

#include <string>

#include <Eigen/Core>

#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"

namespace rcnav::esn {

inline constexpr int kModelFormatVersion = 1;

struct Model {
  Reservoir reservoir;
  Readout readout;
  Eigen::VectorXd state;   // optional saved state x (size 0: none, else N)
  Eigen::VectorXd output;  // optional saved output y (size 0: none, else outputs)
};

// Writes the model into dir (created if needed; existing files of the format are overwritten).
// Error(kInvalidArgument) when the readout's shape does not match the reservoir, kIo on write errors.
void save_model(const Model& model, const std::string& dir);
// Reads a model directory written by save_model.
Model load_model(const std::string& dir);

// .npy exports for inspection in Python: a row-major (rows x cols) double block, e.g. the
// predictions (steps x outputs) or states (steps x N) filled by a run; and an Eigen matrix.
void export_npy(const std::string& path, const double* data, int rows, int cols);
void export_npy(const std::string& path, const Eigen::MatrixXd& m);

}  // namespace rcnav::esn
