// Model directories (model.json + .npy arrays) and .npy exports; see model_io.h and
// docs/model-format.md. Also the JSON form of FeatureSpec (readout.h).
#include "rcnav/esn/model_io.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <vector>

#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/core/npy.h"
#include "rcnav/core/file_io.h"

namespace rcnav::esn {

FeatureSpec FeatureSpec::from_json(const Json& j, const std::string& prefix) {
  FeatureSpec s;
  JsonReader r(j, prefix);
  r.get("state", s.state);
  r.get("input", s.input);
  r.get("output", s.output);
  r.get("bias", s.bias);
  r.finish();
  return s;
}

Json FeatureSpec::to_json() const {
  return Json{{"state", state}, {"input", input}, {"output", output}, {"bias", bias}};
}

namespace {

namespace fs = std::filesystem;
constexpr const char* kFormat = "rcnav-model";
constexpr const char* kMeta = "model.json";

std::string shape_str(const std::vector<std::size_t>& s) {
  std::string r = "(";
  for (std::size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + (s.size() == 1 ? ",)" : ")");
}

Json array_entry(const std::string& file, const NpyArray& a) {
  return Json{{"file", file}, {"shape", a.shape}, {"dtype", dtype_descr(a.dtype)}};
}

NpyArray vector_array(const Eigen::VectorXd& v) { return NpyArray::from(v.data(), {static_cast<std::size_t>(v.size())}); }

// reads dir/<file> named by the JSON entry, checks dtype and shape; errors name the file
NpyArray read_checked(const fs::path& dir, const std::string& file, DType dtype, const std::vector<std::size_t>& shape) {
  NpyArray a;
  try {
    a = read_npy((dir / file).string());
  } catch (const Error& e) {
    throw Error(e.code(), file, e.message());
  }
  if (a.dtype != dtype)
    throw Error(file, std::string("dtype ") + dtype_descr(a.dtype) + ", expected " + dtype_descr(dtype));
  if (a.shape != shape) throw Error(file, "shape " + shape_str(a.shape) + ", expected " + shape_str(shape));
  return a;
}

Eigen::MatrixXd matrix_of(const NpyArray& a, std::size_t rows, std::size_t cols) {
  Eigen::MatrixXd m(rows, cols);
  const double* d = reinterpret_cast<const double*>(a.data.data());
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < cols; ++j) m(i, j) = d[i * cols + j];
  return m;
}

std::string file_of(JsonReader& arrays, const std::string& name, bool required) {
  if (!arrays.has(name)) {
    if (required) throw Error(arrays.field(name), "is required");
    return "";
  }
  JsonReader e = arrays.object(name);
  std::string file = e.required<std::string>("file");
  e.find("shape");  // informative; the shapes are checked against the parameters
  e.find("dtype");
  e.finish();
  if (file.empty() || file.find('/') != std::string::npos || file.find("..") != std::string::npos)
    throw Error(e.field("file"), "must be a plain file name inside the model directory");
  return file;
}

}  // namespace

void save_model(const Model& model, const std::string& dir) {
  const Reservoir& res = model.reservoir;
  const ReservoirParams& p = res.params;
  const int n = p.size, m = p.outputs;
  const int f = model.readout.features.count(n, p.inputs, m);
  if (res.w_res.rows() != n || res.w_res.cols() != n || res.w_in.rows() != n || res.w_in.cols() != p.inputs ||
      res.w_fb.rows() != n || res.w_fb.cols() != (p.feedback ? m : 0) || res.bias.size() != n)
    throw Error("model.reservoir", "weight shapes do not match the reservoir parameters");
  if (model.readout.w_out.rows() != m || model.readout.w_out.cols() != f)
    throw Error("model.readout.w_out", "shape " + std::to_string(model.readout.w_out.rows()) + "x" +
                                           std::to_string(model.readout.w_out.cols()) + ", expected " +
                                           std::to_string(m) + "x" + std::to_string(f));
  if (model.state.size() != 0 && model.state.size() != n) throw Error("model.state", "must have N entries or none");
  if (model.output.size() != 0 && model.output.size() != m)
    throw Error("model.output", "must have `outputs` entries or none");

  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kIo, dir, "cannot create directory: " + ec.message());
  const fs::path d(dir);

  // Wres as CSR (compressed copy so the arrays are exactly indptr/indices/data)
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> w = res.w_res;
  w.makeCompressed();
  const std::size_t nnz = static_cast<std::size_t>(w.nonZeros());
  std::vector<std::int32_t> indptr(w.outerIndexPtr(), w.outerIndexPtr() + n + 1);
  std::vector<std::int32_t> indices(w.innerIndexPtr(), w.innerIndexPtr() + nnz);
  std::vector<double> data(w.valuePtr(), w.valuePtr() + nnz);

  std::vector<std::pair<std::string, NpyArray>> arrays = {
      {"w_res_indptr", NpyArray::from(indptr.data(), {static_cast<std::size_t>(n) + 1})},
      {"w_res_indices", NpyArray::from(indices.data(), {nnz})},
      {"w_res_data", NpyArray::from(data.data(), {nnz})},
      {"w_in", NpyArray::from_matrix(res.w_in)},
      {"w_fb", NpyArray::from_matrix(res.w_fb)},
      {"bias", vector_array(res.bias)},
      {"w_out", NpyArray::from_matrix(model.readout.w_out)},
  };
  if (model.state.size()) arrays.push_back({"state", vector_array(model.state)});
  if (model.output.size()) arrays.push_back({"output", vector_array(model.output)});

  Json meta_arrays = Json::object();
  for (const auto& [name, a] : arrays) {
    const std::string file = name + ".npy";
    write_npy((d / file).string(), a);
    meta_arrays[name] = array_entry(file, a);
  }
  // a stale optional file from an earlier save would be ignored by load, but remove it anyway
  if (!model.state.size()) fs::remove(d / "state.npy", ec);
  if (!model.output.size()) fs::remove(d / "output.npy", ec);

  Json meta{{"format", kFormat},
            {"version", kModelFormatVersion},
            {"reservoir", p.to_json()},
            {"seed", p.seed},
            {"unscaled_radius", res.unscaled_radius},
            {"nnz", nnz},
            {"readout",
             {{"features", model.readout.features.to_json()},
              {"feature_count", f},
              {"outputs", m},
              {"lambda", model.readout.lambda},
              {"bias_penalised", model.readout.bias_penalised}}},
            {"arrays", meta_arrays}};
  const std::string path = (d / kMeta).string();
  write_file(path, meta.dump(2) + "\n", path);
}

Model load_model(const std::string& dir) {
  const fs::path d(dir);
  std::error_code ec;
  if (!fs::is_directory(d, ec)) throw Error(ErrorCode::kNotFound, dir, "model directory does not exist");
  Json j;
  try {
    j = read_json_file((d / kMeta).string());
  } catch (const Error& e) {
    throw Error(e.code(), kMeta, e.message());
  }
  JsonReader r(j, kMeta);
  const std::string format = r.required<std::string>("format");
  if (format != kFormat) throw Error(r.field("format"), "is \"" + format + "\", expected \"" + kFormat + "\"");
  const int version = r.required<int>("version");
  if (version != kModelFormatVersion)
    throw Error(r.field("version"), "unsupported version " + std::to_string(version) + " (this build reads " +
                                        std::to_string(kModelFormatVersion) + ")");
  Model model;
  Reservoir& res = model.reservoir;
  ReservoirParams& p = res.params;
  p = ReservoirParams::from_json(r.require("reservoir"), r.field("reservoir"));
  const auto seed = r.required<std::uint64_t>("seed");
  if (seed != p.seed) throw Error(r.field("seed"), "does not match reservoir.seed");
  res.unscaled_radius = r.required<double>("unscaled_radius");
  const auto nnz = r.required<std::uint64_t>("nnz");
  JsonReader ro = r.object("readout");
  Readout& readout = model.readout;
  readout.features = FeatureSpec::from_json(ro.require("features"), ro.field("features"));
  readout.lambda = ro.required<double>("lambda");
  check_finite(ro.field("lambda"), readout.lambda);
  check_nonnegative(ro.field("lambda"), readout.lambda);
  readout.bias_penalised = ro.required<bool>("bias_penalised");
  const int n = p.size, m = p.outputs, in = p.inputs;
  const int f = readout.features.count(n, in, m);
  if (ro.required<int>("feature_count") != f)
    throw Error(ro.field("feature_count"), "does not match the features and the reservoir (" + std::to_string(f) + ")");
  if (ro.required<int>("outputs") != m) throw Error(ro.field("outputs"), "does not match reservoir.outputs");
  ro.finish();

  JsonReader arrays = r.object("arrays");
  const std::string f_indptr = file_of(arrays, "w_res_indptr", true), f_indices = file_of(arrays, "w_res_indices", true),
                    f_data = file_of(arrays, "w_res_data", true), f_in = file_of(arrays, "w_in", true),
                    f_fb = file_of(arrays, "w_fb", true), f_bias = file_of(arrays, "bias", true),
                    f_out = file_of(arrays, "w_out", true), f_state = file_of(arrays, "state", false),
                    f_output = file_of(arrays, "output", false);
  arrays.finish();
  r.finish();

  const std::size_t un = static_cast<std::size_t>(n);
  NpyArray a_indptr = read_checked(d, f_indptr, DType::kI32, {un + 1});
  NpyArray a_indices = read_checked(d, f_indices, DType::kI32, {nnz});
  NpyArray a_data = read_checked(d, f_data, DType::kF64, {nnz});
  std::vector<std::int32_t> indptr(un + 1), indices(nnz);
  std::memcpy(indptr.data(), a_indptr.data.data(), sizeof(std::int32_t) * indptr.size());
  if (nnz) std::memcpy(indices.data(), a_indices.data.data(), sizeof(std::int32_t) * nnz);
  if (indptr[0] != 0 || static_cast<std::uint64_t>(indptr[un]) != nnz)
    throw Error(f_indptr, "must start at 0 and end at nnz");
  for (std::size_t i = 0; i < un; ++i) {
    if (indptr[i + 1] < indptr[i]) throw Error(f_indptr, "must be non-decreasing");
    for (std::int32_t k = indptr[i] + 1; k < indptr[i + 1]; ++k)
      if (indices[k] <= indices[k - 1]) throw Error(f_indices, "column indices of each row must be increasing");
  }
  for (std::int32_t c : indices)
    if (c < 0 || c >= n) throw Error(f_indices, "column index out of range");
  res.w_res.resize(n, n);
  res.w_res.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  std::memcpy(res.w_res.outerIndexPtr(), indptr.data(), sizeof(int) * indptr.size());
  if (nnz) {
    std::memcpy(res.w_res.innerIndexPtr(), indices.data(), sizeof(int) * nnz);
    std::memcpy(res.w_res.valuePtr(), a_data.data.data(), sizeof(double) * nnz);
  }

  const std::size_t fb_cols = p.feedback ? static_cast<std::size_t>(m) : 0;
  res.w_in = matrix_of(read_checked(d, f_in, DType::kF64, {un, static_cast<std::size_t>(in)}), un, in);
  res.w_fb = matrix_of(read_checked(d, f_fb, DType::kF64, {un, fb_cols}), un, fb_cols);
  res.bias = matrix_of(read_checked(d, f_bias, DType::kF64, {un}), un, 1);
  readout.w_out = matrix_of(read_checked(d, f_out, DType::kF64, {static_cast<std::size_t>(m), static_cast<std::size_t>(f)}),
                            m, f);
  if (!f_state.empty()) model.state = matrix_of(read_checked(d, f_state, DType::kF64, {un}), un, 1);
  if (!f_output.empty())
    model.output = matrix_of(read_checked(d, f_output, DType::kF64, {static_cast<std::size_t>(m)}), m, 1);
  return model;
}

void export_npy(const std::string& path, const double* data, int rows, int cols) {
  RCNAV_ASSERT(rows >= 0 && cols >= 0);
  write_npy(path, NpyArray::from(data, {static_cast<std::size_t>(rows), static_cast<std::size_t>(cols)}));
}

void export_npy(const std::string& path, const Eigen::MatrixXd& m) { write_npy(path, NpyArray::from_matrix(m)); }

}  // namespace rcnav::esn
