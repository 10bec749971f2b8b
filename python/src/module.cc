// python/src/module.cc — rcnav._rcnav, the engine for numpy users (pybind11). The Python layer
// (python/rcnav/*.py) shapes the arguments; this module does the work with the GIL released.
//
// Time alignment of fit / run / generate (docs/python.md): Y[t] is the target of step t, whose
// input is X[t] and whose fed-back output is Y[t-1] (0 before the first row; teacher forcing) or
// the model's own previous prediction (free run). The engine's run predicts y_d(t+1) at step t from
// u(t) and y(t), so a sequence goes to it as u = X (T rows) and y_d = [y_prev; Y] (T + 1 rows) over
// the steps 0 .. T-1: X is read in place (the engine reads u(t) only for the steps it runs), Y is
// copied once behind its leading row, and the predictions are written straight into the numpy
// array returned.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/data/dataset_io.h"
#include "rcnav/data/preprocess.h"
#include "rcnav/data/table.h"
#include "rcnav/esn/model_io.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/server/dataset_import.h"
#include "rcnav/server/job_configs.h"
#include "rcnav/server/local_jobs.h"
#include "rcnav/server/store.h"
#include "rcnav/server/task_datasets.h"

namespace py = pybind11;
namespace fs = std::filesystem;
using rcnav::Error;
using rcnav::ErrorCode;
using rcnav::Json;
namespace esn = rcnav::esn;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// bytes of data arrays converted before the engine read them (float64/float32 C-contiguous arrays
// are read in place and add nothing); _rcnav.converted_bytes() for the tests
std::atomic<long long> g_converted_bytes{0};

// A 2-D view of a numpy array: C-contiguous float64 or float32 arrays are read in place (the engine
// converts float32 values one at a time); any other array is converted to float64 once.
struct Rows {
  py::array a;  // keeps the data alive
  const double* d64 = nullptr;
  const float* d32 = nullptr;
  int rows = 0, cols = 0;
  bool f32() const { return d32 != nullptr; }
  double at(std::size_t i) const { return d32 != nullptr ? static_cast<double>(d32[i]) : d64[i]; }
};
Rows rows_of(const py::object& o, const std::string& field) {
  Rows r;
  py::array a = py::array::ensure(o);
  if (!a) throw Error(field, "must be a numeric array");
  if (a.ndim() != 2) throw Error(field, "must be 2-D (rows x columns), got " + std::to_string(a.ndim()) + "-D");
  if (a.shape(0) > (1 << 30) || a.shape(1) > 100000) throw Error(ErrorCode::kLimit, field, "is too large");
  const bool c_order = (a.flags() & py::array::c_style) != 0;
  if (c_order && py::isinstance<py::array_t<float>>(a)) {
    r.d32 = static_cast<const float*>(a.data());
  } else if (c_order && py::isinstance<py::array_t<double>>(a)) {
    r.d64 = static_cast<const double*>(a.data());
  } else {
    Array c = Array::ensure(a);
    if (!c) throw Error(field, "must be a numeric array");
    g_converted_bytes += static_cast<long long>(c.nbytes());
    a = c;
    r.d64 = c.data();
  }
  r.a = a;
  r.rows = static_cast<int>(a.shape(0));
  r.cols = static_cast<int>(a.shape(1));
  return r;
}

// Error naming field[row] at the first NaN or infinity (the engine would spread it into every state)
void check_finite(const Rows& r, const std::string& field) {
  const std::size_t n = static_cast<std::size_t>(r.rows) * static_cast<std::size_t>(r.cols);
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(r.at(i)))
      throw Error(field + "[" + std::to_string(i / static_cast<std::size_t>(r.cols)) + "]",
                  "is not finite (NaN or infinity in column " + std::to_string(i % static_cast<std::size_t>(r.cols)) + ")");
}

// The engine's view of a sequence: u = X (T rows) and y_d = [y_first; Y] (T + 1 rows), both read
// in place (Y is null for a free run, which reads its y(0) from y0)
esn::SequenceView view_of(const Rows* x, const Rows* y, const double* y_first, int steps) {
  esn::SequenceView v;
  if (x != nullptr) {
    v.u = x->d64;
    v.u_f32 = x->d32;
  }
  if (y != nullptr) {
    v.y = y->d64;
    v.y_f32 = y->d32;
    v.y_first = y_first;
  }
  v.length = steps + 1;
  return v;
}

// row `row` of a 2-D view as a vector
Eigen::VectorXd row_of(const Rows& r, int row) {
  Eigen::VectorXd v(r.cols);
  for (int c = 0; c < r.cols; ++c) v(c) = r.at(static_cast<std::size_t>(row) * r.cols + c);
  return v;
}

constexpr long long kMaxSteps = 100'000'000;  // rows a free run without inputs may generate

// One engine call at a time from Python threads: an ExecutionContext runs one parallel job at a
// time, and the context is remade when another thread count is asked for. EngineCall holds the
// lock for the call and gives the context; take it with the GIL released (a sweep's progress
// callback takes the GIL while holding it, so a thread waiting here must not hold the GIL).
std::mutex g_engine_mu;

rcnav::ExecutionContext& context_locked(int threads) {
  static std::optional<rcnav::ExecutionContext> ctx;
  static int made = -1;
  if (!ctx || made != threads) {
    ctx.reset();
    ctx.emplace(threads);
    made = threads;
  }
  return *ctx;
}

struct EngineCall {
  std::unique_lock<std::mutex> lock{g_engine_mu};
  rcnav::ExecutionContext& ctx;
  explicit EngineCall(int threads) : ctx(context_locked(threads)) {}
};

// readout options from their JSON text, validated (errors name "readout.<field>")
esn::ReadoutOptions readout_of(const std::string& json) {
  esn::ReadoutOptions r = esn::ReadoutOptions::from_json(rcnav::parse_json(json, "readout"), "readout");
  r.validate("readout");
  return r;
}

class Esn {
 public:
  Esn(const std::string& reservoir_json, const std::string& readout_json, int threads) : threads_(threads) {
    base_ = rcnav::parse_json(reservoir_json, "reservoir");
    if (!base_.is_object()) throw Error("reservoir", "expected an object");
    for (const char* k : {"inputs", "outputs"})
      if (base_.contains(k)) throw Error(std::string("reservoir.") + k, "is set from the data at fit; do not give it");
    esn::ReservoirParams p = esn::ReservoirParams::from_json(base_, "reservoir");
    p.validate("reservoir");
    readout_ = readout_of(readout_json);
  }
  explicit Esn(esn::Model m, int threads) : threads_(threads) {
    base_ = m.reservoir.params.to_json();
    base_.erase("inputs");
    base_.erase("outputs");
    readout_.features = m.readout.features;
    readout_.ridge.lambda = m.readout.lambda;
    readout_.cv.lambdas.clear();
    precision_ = readout_.precision;
    x_ = m.state.size() ? m.state : Eigen::VectorXd::Zero(m.reservoir.size());
    y_ = m.output.size() ? m.output : Eigen::VectorXd::Zero(m.reservoir.params.outputs);
    model_ = std::move(m);
  }

  bool fitted() const { return model_.has_value(); }
  std::string reservoir_json() const {
    if (model_) return model_->reservoir.params.to_json().dump();
    return esn::ReservoirParams::from_json(base_, "reservoir").to_json().dump();
  }
  std::string readout_json() const { return readout_.to_json().dump(); }
  int inputs() const { return model_ ? model_->reservoir.params.inputs : -1; }
  int outputs() const { return model_ ? model_->reservoir.params.outputs : -1; }

  py::dict fit(const std::vector<py::object>& xs, const std::vector<py::object>& ys, int washout,
               const std::string& readout_override) {
    esn::ReadoutOptions readout = readout_;
    if (!readout_override.empty()) {
      readout = readout_of(readout_override);
    }
    if (ys.empty()) throw Error("Y", "needs at least one sequence");
    if (!xs.empty() && xs.size() != ys.size())
      throw Error("X", "has " + std::to_string(xs.size()) + " sequences, Y has " + std::to_string(ys.size()));
    std::vector<Rows> X, Y;
    for (std::size_t i = 0; i < ys.size(); ++i) {
      const std::string sfx = ys.size() > 1 ? "[" + std::to_string(i) + "]" : "";
      Y.push_back(rows_of(ys[i], "Y" + sfx));
      check_finite(Y.back(), "Y" + sfx);
      if (!xs.empty()) {
        X.push_back(rows_of(xs[i], "X" + sfx));
        check_finite(X.back(), "X" + sfx);
      }
      if (!X.empty() && X.back().rows != Y.back().rows)
        throw Error("X" + sfx, "has " + std::to_string(X.back().rows) + " rows, Y" + sfx + " has " + std::to_string(Y.back().rows));
      if (Y.back().cols != Y[0].cols) throw Error("Y" + sfx, "has another number of columns than Y[0]");
      if (!X.empty() && X.back().cols != X[0].cols) throw Error("X" + sfx, "has another number of columns than X[0]");
      if (Y.back().rows <= washout + 1)
        throw Error("washout", "sequence " + std::to_string(i) + " has " + std::to_string(Y.back().rows) +
                                   " rows, not more than warmup + 1");
    }
    if (washout < 0) throw Error("warmup", "must be >= 0");
    esn::ReservoirParams p = esn::ReservoirParams::from_json(base_, "reservoir");
    p.inputs = X.empty() ? 0 : X[0].cols;
    p.outputs = Y[0].cols;
    p.validate("reservoir");
    if (p.inputs == 0 && !p.feedback && !readout.features.output)
      throw Error(ErrorCode::kUnprocessable, "X",
                  "no inputs and no output feedback: the reservoir would see nothing of the data (give X, or feedback=True for a generator)");
    const std::vector<double> zero_y(static_cast<std::size_t>(p.outputs), 0.0);  // y_d(0): nothing fed back yet
    const bool cv = !readout.cv.lambdas.empty();
    const std::size_t S = Y.size(), k = cv ? static_cast<std::size_t>(readout.cv.folds) : 1;
    if (cv && S > 1 && S < k)
      throw Error("cv.folds", std::to_string(S) + " sequences are fewer than the " + std::to_string(k) + " folds (a fold takes whole sequences)");
    std::vector<esn::TrainingRun> runs;
    for (std::size_t i = 0; i < S; ++i) {
      const esn::SequenceView seq = view_of(X.empty() ? nullptr : &X[i], &Y[i], zero_y.data(), Y[i].rows);
      if (cv && S == 1) {  // one sequence: k contiguous segments, each a run from the zero state
        for (std::size_t f = 0; f < k; ++f) {
          esn::TrainingRun r;
          r.seq = seq;
          r.t_begin = static_cast<int>(static_cast<std::int64_t>(Y[i].rows) * f / k);
          r.t_end = static_cast<int>(static_cast<std::int64_t>(Y[i].rows) * (f + 1) / k);
          if (r.t_end - r.t_begin <= washout + 1)
            throw Error("cv.folds", "each of the folds (contiguous segments of the rows) must be longer than warmup + 1");
          r.washout = washout;
          r.fold = static_cast<int>(f);
          r.run_id = f;
          runs.push_back(r);
        }
      } else {
        esn::TrainingRun r;
        r.seq = seq;
        r.t_end = Y[i].rows;
        r.washout = washout;
        r.fold = cv ? static_cast<int>(i * k / S) : 0;
        r.run_id = i;
        runs.push_back(r);
      }
    }
    esn::TrainedReadout tr;
    esn::Model m;
    Eigen::VectorXd state(p.size);
    {
      py::gil_scoped_release nogil;
      EngineCall call(threads_);
      m.reservoir = esn::build_reservoir(p);
      esn::TrainOptions o = readout;
      o.keep_final_states = true;
      tr = esn::train(call.ctx, {&m.reservoir}, runs, o).at(0);
      const std::size_t last = S - 1;
      if (cv && S == 1) {  // the state at the end of the whole sequence, not of its last fold
        esn::RunSpec r;
        r.seq = view_of(X.empty() ? nullptr : &X[last], &Y[last], zero_y.data(), Y[last].rows);
        r.t_end = Y[last].rows;
        r.emit_features = false;
        r.final_state = state.data();
        esn::RunOptions ro;
        ro.precision = readout.precision;
        ro.features = readout.features;
        esn::run_reservoir(m.reservoir, {r}, ro, call.ctx);
      } else {
        state = tr.final_states.back();
      }
    }
    m.readout = tr.readout;
    model_ = std::move(m);
    precision_ = readout.precision;
    x_ = state;
    y_ = row_of(Y.back(), Y.back().rows - 1);
    py::dict info;
    info["lambda"] = tr.readout.lambda;
    info["train_nmse"] = tr.train_nmse;
    info["samples"] = tr.samples;
    info["cross_validated"] = tr.cross_validated;
    info["jitter"] = tr.jitter;
    if (tr.cross_validated) {
      info["cv_lambdas"] = tr.cv.lambdas;
      info["cv_nmse"] = tr.cv.mean_nmse;
    }
    return info;
  }

  // Teacher-forced (ys given) or free runs of the sequences; continue: the single sequence starts
  // from the current state (and fed-back output), else every sequence from the zero state.
  // out_dtype: 0 float64, 1 float32, -1 that of the data (Y when teacher-forced, else X; float64 without)
  std::vector<py::array> run(const std::vector<py::object>& xs, const std::vector<py::object>& ys, long long steps,
                             bool cont, int out_dtype) {
    need_fitted("run");
    const esn::ReservoirParams& p = model_->reservoir.params;
    const bool teacher = !ys.empty();
    const std::size_t S = teacher ? ys.size() : std::max<std::size_t>(xs.size(), 1);
    if (p.inputs > 0 && xs.size() != S)
      throw Error("X", "the model has " + std::to_string(p.inputs) + " inputs: give X for every sequence");
    if (p.inputs == 0 && !xs.empty()) throw Error("X", "the model was fitted without inputs");
    std::vector<Rows> X, Y;
    std::vector<int> T(S);
    for (std::size_t i = 0; i < S; ++i) {
      const std::string sfx = S > 1 ? "[" + std::to_string(i) + "]" : "";
      if (!xs.empty()) {
        X.push_back(rows_of(xs[i], "X" + sfx));
        check_finite(X.back(), "X" + sfx);
        if (X.back().cols != p.inputs)
          throw Error("X" + sfx, "has " + std::to_string(X.back().cols) + " columns; the model has " + std::to_string(p.inputs) + " inputs");
      }
      if (teacher) {
        Y.push_back(rows_of(ys[i], "Y" + sfx));
        check_finite(Y.back(), "Y" + sfx);
        if (Y.back().cols != p.outputs)
          throw Error("Y" + sfx, "has " + std::to_string(Y.back().cols) + " columns; the model has " + std::to_string(p.outputs) + " outputs");
        if (!X.empty() && X.back().rows != Y.back().rows)
          throw Error("X" + sfx, "has " + std::to_string(X.back().rows) + " rows, Y" + sfx + " has " + std::to_string(Y.back().rows));
        T[i] = Y.back().rows;
      } else {
        if (X.empty() && (steps < 1 || steps > kMaxSteps))
          throw Error(steps < 1 ? ErrorCode::kInvalidArgument : ErrorCode::kLimit, "n_steps",
                      "must be in [1, " + std::to_string(kMaxSteps) + "], got " + std::to_string(steps));
        T[i] = X.empty() ? static_cast<int>(steps) : X.back().rows;
      }
      if (T[i] < 1) throw Error(X.empty() && !teacher ? "steps" : "X", "must have at least one row");
    }
    if (!teacher && p.outputs > 0 && !p.feedback && !model_->readout.features.output && p.inputs == 0)
      throw Error(ErrorCode::kUnprocessable, "Y",
                  "a free run of a model without inputs and without output feedback predicts a constant; give Y (teacher forcing) or fit with feedback=True");
    if (out_dtype < -1 || out_dtype > 1) throw Error("dtype", "must be float64 or float32");
    std::vector<py::array> out;
    std::vector<esn::RunSpec> specs(S);
    std::vector<Eigen::VectorXd> finals(S, Eigen::VectorXd(p.size));
    std::vector<Eigen::VectorXd> last_out(S, Eigen::VectorXd(p.outputs));
    const Eigen::VectorXd zero_y = Eigen::VectorXd::Zero(p.outputs);
    for (std::size_t i = 0; i < S; ++i) {
      const bool f32 = out_dtype == 1 || (out_dtype == -1 && (teacher ? Y[i].f32() : !X.empty() && X[i].f32()));
      const std::vector<py::ssize_t> shape{T[i], p.outputs};
      esn::RunSpec& r = specs[i];
      if (f32) {  // the engine writes the predictions straight into the arrays returned
        py::array_t<float> a(shape);
        r.predictions_f32 = a.mutable_data();
        out.push_back(a);
      } else {
        py::array_t<double> a(shape);
        r.predictions = a.mutable_data();
        out.push_back(a);
      }
      r.seq = view_of(X.empty() ? nullptr : &X[i], teacher ? &Y[i] : nullptr, cont ? y_.data() : zero_y.data(), T[i]);
      r.t_end = T[i];
      r.mode = teacher ? esn::RunMode::kTeacherForced : esn::RunMode::kFree;
      r.x0 = cont ? x_.data() : nullptr;
      r.y0 = teacher ? nullptr : (cont ? y_.data() : zero_y.data());
      r.readout = &model_->readout;
      r.emit_features = false;
      r.final_state = finals[i].data();
      r.final_output = last_out[i].data();
    }
    {
      py::gil_scoped_release nogil;
      EngineCall call(threads_);
      esn::RunOptions ro;
      ro.precision = precision_;
      ro.features = model_->readout.features;
      esn::run_reservoir(model_->reservoir, specs, ro, call.ctx);
    }
    if (cont && S == 1) {
      x_ = finals[0];
      y_ = teacher ? row_of(Y[0], T[0] - 1) : last_out[0];
    }
    return out;
  }

  py::array_t<double> state() const {
    py::array_t<double> a(x_.size());
    std::copy(x_.data(), x_.data() + x_.size(), a.mutable_data());
    return a;
  }
  py::array_t<double> last_output() const {
    py::array_t<double> a(y_.size());
    std::copy(y_.data(), y_.data() + y_.size(), a.mutable_data());
    return a;
  }
  void set_state(const py::object& x, const py::object& y) {
    need_fitted("state");
    Array a = Array::ensure(x);
    if (!a || a.ndim() != 1 || a.shape(0) != model_->reservoir.size())
      throw Error("state", "must be a 1-D array of the reservoir's " + std::to_string(model_->reservoir.size()) + " units");
    for (py::ssize_t i = 0; i < a.shape(0); ++i)
      if (!std::isfinite(a.data()[i])) throw Error("state[" + std::to_string(i) + "]", "is not finite");
    if (!y.is_none()) {
      Array b = Array::ensure(y);
      if (!b || b.ndim() != 1 || b.shape(0) != model_->reservoir.params.outputs)
        throw Error("output", "must be a 1-D array of the model's " + std::to_string(model_->reservoir.params.outputs) + " outputs");
      for (py::ssize_t i = 0; i < b.shape(0); ++i)
        if (!std::isfinite(b.data()[i])) throw Error("output[" + std::to_string(i) + "]", "is not finite");
      y_ = Eigen::Map<const Eigen::VectorXd>(b.data(), b.shape(0));
    }
    x_ = Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
  }
  // the readout options of a pickled ESN (its precision, CV grid, ridge options, free-run
  // training): the model files carry only the fitted readout
  void set_readout_options(const std::string& readout_json) {
    readout_ = readout_of(readout_json);
    precision_ = readout_.precision;
  }
  void reset() {
    if (!model_) return;
    x_ = Eigen::VectorXd::Zero(model_->reservoir.size());
    y_ = Eigen::VectorXd::Zero(model_->reservoir.params.outputs);
  }
  void save(const std::string& path) const {
    need_fitted("save");
    esn::Model m{model_->reservoir, model_->readout, x_, y_};
    esn::save_model(m, path);
  }
  py::array_t<double> w_out() const {
    need_fitted("w_out");
    const Eigen::MatrixXd& w = model_->readout.w_out;
    py::array_t<double> a(std::vector<py::ssize_t>{w.rows(), w.cols()});
    for (Eigen::Index i = 0; i < w.rows(); ++i)
      for (Eigen::Index j = 0; j < w.cols(); ++j) a.mutable_at(i, j) = w(i, j);
    return a;
  }

 private:
  void need_fitted(const char* what) const {
    if (!model_) throw Error(ErrorCode::kUnprocessable, what, "the ESN is not fitted yet: call fit(X, Y) first");
  }
  Json base_;
  esn::ReadoutOptions readout_;
  std::optional<esn::Model> model_;
  Eigen::VectorXd x_, y_;
  esn::Precision precision_ = esn::Precision::kDouble;  // the runs' state precision (the fit's readout)
  int threads_ = 0;
};

// a table of named columns from a 2-D array
rcnav::data::Table table_of(const std::vector<std::string>& columns, const py::object& values) {
  Rows r = rows_of(values, "data");
  if (static_cast<std::size_t>(r.cols) != columns.size()) throw Error("data", "has another number of columns than names");
  rcnav::data::Table t;
  t.columns = columns;
  t.rows = static_cast<std::size_t>(r.rows);
  t.source = "npy";
  const std::size_t n = static_cast<std::size_t>(r.rows) * static_cast<std::size_t>(r.cols);
  t.values.resize(n);
  for (std::size_t i = 0; i < n; ++i) t.values[i] = r.at(i);
  return t;
}

// A temporary data directory, removed with everything in it.
struct TempDataDir {
  std::string path;
  TempDataDir() {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/rcnav-py-XXXXXX";
    if (!mkdtemp(tmpl.data())) throw Error(ErrorCode::kIo, "sweep", "cannot make a temporary directory");
    path = tmpl;
  }
  ~TempDataDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// runs a sweep request on a table in a temporary store; returns (result JSON, best model or None)
py::tuple sweep(const std::string& request, const std::vector<std::string>& columns, const py::object& values,
                const std::vector<std::string>& inputs, const std::vector<std::string>& outputs,
                const std::string& task_json, const py::object& progress, int threads) {
  TempDataDir dir;
  Json body = rcnav::parse_json(request, "request");
  std::string id;
  {
    rcnav::server::Store store(dir.path);
    rcnav::server::DatasetImport roles;
    roles.inputs = inputs;
    roles.outputs = outputs;
    rcnav::data::Table t = table_of(columns, values);
    Json meta = rcnav::server::table_meta(t, roles);
    if (!task_json.empty()) meta["task"] = rcnav::parse_json(task_json, "task");
    id = rcnav::server::store_table(store, t, meta).artifact.id;
  }
  body["dataset"] = id;
  rcnav::server::LocalJob job;
  job.body = body;
  std::function<void(std::string_view, double)> report;
  if (!progress.is_none())
    report = [&progress](std::string_view stage, double f) {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();  // Ctrl-C stops the sweep
      progress(std::string(stage), f);
    };
  else
    report = [](std::string_view, double) {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    };
  rcnav::server::LocalJobResult res;
  {
    py::gil_scoped_release nogil;
    EngineCall call(threads);
    res = rcnav::server::run_local_job(dir.path, job, call.ctx, report);
  }
  py::object best = py::none();
  const Json& b = res.metrics.value("best", Json());
  if (b.is_object() && b.contains("model"))
    best = py::cast(Esn(esn::load_model(rcnav::server::local_model_path(dir.path, b["model"].get<std::string>())), threads));
  return py::make_tuple(res.result.dump(), best);
}

// robots of a simulate request in a bundled environment -> per robot (columns, values) of the channels
py::list robot_tables(const std::string& request, const std::vector<std::string>& channels, int threads) {
  TempDataDir dir;
  rcnav::server::LocalJob job;
  job.body = rcnav::parse_json(request, "request");
  job.body["kind"] = "simulate";
  rcnav::server::LocalJobResult res;
  {
    py::gil_scoped_release nogil;
    EngineCall call(threads);
    res = rcnav::server::run_local_job(dir.path, job, call.ctx, [](std::string_view, double) {});
  }
  const std::string env = job.body.at("environment").get<std::string>();
  const rcnav::data::ChannelMatrixOptions o = rcnav::server::channel_options(env);
  py::list out;
  for (const Json& id : res.result.at("datasets")) {
    const rcnav::data::Dataset ds = rcnav::data::read_dataset((fs::path(dir.path) / "datasets" / (id.get<std::string>() + ".npz")).string());
    const rcnav::data::ChannelMatrix m = rcnav::data::channel_matrix(ds, channels, o, 0, ds.steps());
    py::array_t<double> v(std::vector<py::ssize_t>{static_cast<py::ssize_t>(m.rows), static_cast<py::ssize_t>(m.cols)});
    std::copy(m.data.begin(), m.data.end(), v.mutable_data());
    out.append(py::make_tuple(m.column_names, v));
  }
  return out;
}

py::tuple task_table(const std::string& spec) {
  rcnav::server::TaskTable t = rcnav::server::make_task_table(rcnav::parse_json(spec, "spec"), rcnav::server::Limits{});
  py::array_t<double> v(std::vector<py::ssize_t>{static_cast<py::ssize_t>(t.table.rows), static_cast<py::ssize_t>(t.table.cols())});
  std::copy(t.table.values.begin(), t.table.values.end(), v.mutable_data());
  return py::make_tuple(t.table.columns, v, t.roles.inputs, t.roles.outputs, t.task.dump());
}

}  // namespace

PYBIND11_MODULE(_rcnav, m) {
  m.doc() = "rcnav's engine (C++): use the rcnav package (rcnav.ESN, rcnav.sweep, rcnav.datasets)";
  // rcnav::Error -> rcnav.errors.ConfigError (a ValueError) with .field and .code
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      py::gil_scoped_acquire gil;
      py::object cls = py::module_::import("rcnav.errors").attr("ConfigError");
      py::object exc = cls(e.field().empty() ? e.message() : e.field() + ": " + e.message());
      exc.attr("field") = e.field();
      exc.attr("code") = rcnav::error_code_name(e.code());
      PyErr_SetObject(cls.ptr(), exc.ptr());
    }
  });
  py::class_<Esn>(m, "Engine")
      .def(py::init<const std::string&, const std::string&, int>(), py::arg("reservoir"), py::arg("readout"), py::arg("threads"))
      .def_property_readonly("fitted", &Esn::fitted)
      .def_property_readonly("inputs", &Esn::inputs)
      .def_property_readonly("outputs", &Esn::outputs)
      .def("reservoir_json", &Esn::reservoir_json)
      .def("readout_json", &Esn::readout_json)
      .def("fit", &Esn::fit)
      .def("run", &Esn::run)
      .def("state", &Esn::state)
      .def("last_output", &Esn::last_output)
      .def("set_state", &Esn::set_state)
      .def("reset", &Esn::reset)
      .def("set_readout_options", &Esn::set_readout_options)
      .def("save", &Esn::save)
      .def("w_out", &Esn::w_out);
  m.def("load", [](const std::string& path, int threads) { return Esn(esn::load_model(path), threads); });
  m.def("sweep", &sweep);
  m.def("converted_bytes", [] { return g_converted_bytes.load(); },
        "bytes of data arrays converted to float64 before the engine read them (C-contiguous float64/float32 add none)");
  m.def("task_table", &task_table);
  m.def("robot_tables", &robot_tables);
}
