#include "rcnav/esn/model_io.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rcnav/core/error.h"
#include "rcnav/core/npy.h"
#include "rcnav/core/rng.h"

namespace rcnav::esn {
namespace {

namespace fs = std::filesystem;

Model make_model(bool with_state) {
  ReservoirParams p;
  p.size = 25;
  p.inputs = 3;
  p.outputs = 2;
  p.connectivity = 0.2;
  p.feedback = true;
  p.bias_scale = 0.1;
  p.seed = 1234567890123ull;
  Model m;
  m.reservoir = build_reservoir(p);
  m.readout.features.output = true;
  m.readout.lambda = 1.0 / 3.0;
  m.readout.bias_penalised = true;
  const int f = m.readout.features.count(25, 3, 2);
  RngStream rng(make_key(5, 1));
  m.readout.w_out.resize(2, f);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < f; ++j) m.readout.w_out(i, j) = rng.normal();
  if (with_state) {
    m.state.resize(25);
    for (int j = 0; j < 25; ++j) m.state(j) = rng.uniform(-1, 1);
    m.output.resize(2);
    m.output << 0.25, -0.75;
  }
  return m;
}

fs::path fresh_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("rcnav_model_io_" + name);
  fs::remove_all(d);
  return d;
}

void expect_identical(const Model& a, const Model& b) {
  EXPECT_EQ(a.reservoir.params.to_json(), b.reservoir.params.to_json());
  EXPECT_EQ(a.reservoir.unscaled_radius, b.reservoir.unscaled_radius);
  ASSERT_EQ(a.reservoir.w_res.nonZeros(), b.reservoir.w_res.nonZeros());
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> wa = a.reservoir.w_res;
  wa.makeCompressed();
  for (Eigen::Index i = 0; i <= wa.rows(); ++i) EXPECT_EQ(wa.outerIndexPtr()[i], b.reservoir.w_res.outerIndexPtr()[i]);
  for (Eigen::Index k = 0; k < wa.nonZeros(); ++k) {
    EXPECT_EQ(wa.innerIndexPtr()[k], b.reservoir.w_res.innerIndexPtr()[k]);
    EXPECT_EQ(wa.valuePtr()[k], b.reservoir.w_res.valuePtr()[k]);
  }
  EXPECT_EQ(a.reservoir.w_in, b.reservoir.w_in);
  EXPECT_EQ(a.reservoir.w_fb, b.reservoir.w_fb);
  EXPECT_EQ(a.reservoir.bias, b.reservoir.bias);
  EXPECT_EQ(a.readout.w_out, b.readout.w_out);
  EXPECT_EQ(a.readout.lambda, b.readout.lambda);
  EXPECT_EQ(a.readout.bias_penalised, b.readout.bias_penalised);
  EXPECT_EQ(a.readout.features.to_json(), b.readout.features.to_json());
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.output, b.output);
}

TEST(ModelIo, RoundTripIsBitIdentical) {
  for (bool with_state : {false, true}) {
    Model m = make_model(with_state);
    fs::path d = fresh_dir(with_state ? "rt_state" : "rt");
    save_model(m, d.string());
    Model back = load_model(d.string());
    expect_identical(m, back);
    EXPECT_EQ(fs::exists(d / "state.npy"), with_state);
  }
}

TEST(ModelIo, NoFeedbackHasAnEmptyWfb) {
  Model m = make_model(false);
  ReservoirParams p = m.reservoir.params;
  p.feedback = false;
  m.reservoir = build_reservoir(p);
  fs::path d = fresh_dir("nofb");
  save_model(m, d.string());
  Model back = load_model(d.string());
  EXPECT_EQ(back.reservoir.w_fb.cols(), 0);
  expect_identical(m, back);
}

void expect_error(const fs::path& d, const std::string& field) {
  try {
    load_model(d.string());
    FAIL() << "expected an error naming " << field;
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), field) << e.what();
  }
}

void edit_json(const fs::path& d, const std::function<void(Json&)>& edit) {
  Json j = read_json_file((d / "model.json").string());
  edit(j);
  std::ofstream((d / "model.json").string()) << j.dump();
}

TEST(ModelIo, MalformedDirectoriesNameTheFileOrField) {
  fs::path d = fresh_dir("bad");
  save_model(make_model(true), d.string());
  auto reset = [&] {
    fs::remove_all(d);
    save_model(make_model(true), d.string());
  };
  fs::remove(d / "w_in.npy");
  expect_error(d, "w_in.npy");
  reset();
  write_npy((d / "w_out.npy").string(), NpyArray::from_matrix(Eigen::MatrixXd(Eigen::MatrixXd::Zero(2, 3))));
  expect_error(d, "w_out.npy");
  reset();
  std::ofstream((d / "bias.npy").string()) << "garbage";
  expect_error(d, "bias.npy");
  reset();
  std::vector<std::int32_t> bad_idx(make_model(true).reservoir.w_res.nonZeros(), 99);
  write_npy((d / "w_res_indices.npy").string(), NpyArray::from(bad_idx.data(), {bad_idx.size()}));
  expect_error(d, "w_res_indices.npy");
  reset();
  edit_json(d, [](Json& j) { j["readout"]["lambda"] = -1.0; });
  expect_error(d, "model.json.readout.lambda");
  reset();
  edit_json(d, [](Json& j) { j["version"] = 99; });
  expect_error(d, "model.json.version");
  reset();
  edit_json(d, [](Json& j) { j["extra"] = 1; });
  expect_error(d, "model.json.extra");
  reset();
  edit_json(d, [](Json& j) { j["reservoir"]["size"] = 26; });
  expect_error(d, "model.json.readout.feature_count");
  reset();
  edit_json(d, [](Json& j) { j["reservoir"]["size"] = "big"; });
  expect_error(d, "model.json.reservoir.size");
  reset();
  fs::remove(d / "model.json");
  expect_error(d, "model.json");
  expect_error(d / "nonexistent", (d / "nonexistent").string());
}

TEST(ModelIo, ShapeMismatchOnSave) {
  Model m = make_model(false);
  m.readout.w_out.resize(2, 5);
  EXPECT_THROW(save_model(m, fresh_dir("save_bad").string()), Error);
}

// numpy/scipy read the files and reproduce one step of the model
TEST(ModelIo, PythonReproducesOneStep) {
  if (std::system("/usr/bin/python3 -c 'import numpy, scipy.sparse' 2>/dev/null") != 0)
    GTEST_SKIP() << "python3-numpy/scipy missing";
  Model m = make_model(true);
  fs::path d = fresh_dir("py");
  save_model(m, d.string());
  Eigen::Vector3d u(0.1, -0.2, 0.3);
  write_npy((d / "u.npy").string(), NpyArray::from(u.data(), {3}));
  // independent C++ computation (dense, plain Eigen): x1 = tanh(Wres x + Win u + Wfb y + b)
  Eigen::MatrixXd wres = Eigen::MatrixXd(m.reservoir.w_res);
  Eigen::VectorXd x1 = (wres * m.state + m.reservoir.w_in * u + m.reservoir.w_fb * m.output + m.reservoir.bias)
                           .array()
                           .tanh()
                           .matrix();
  Eigen::VectorXd z(25 + 3 + 2 + 1);
  z << x1, u, m.output, 1.0;
  Eigen::VectorXd y1 = m.readout.w_out * z;

  const fs::path script = d / "step.py";
  std::ofstream(script.string()) << R"(import json, sys, numpy as np, scipy.sparse as sp
d = sys.argv[1]
L = lambda n: np.load(f"{d}/{n}.npy")
m = json.load(open(f"{d}/model.json"))
n = m["reservoir"]["size"]
W = sp.csr_matrix((L("w_res_data"), L("w_res_indices"), L("w_res_indptr")), shape=(n, n))
x, y, u = L("state"), L("output"), L("u")
x1 = np.tanh(W @ x + L("w_in") @ u + L("w_fb") @ y + L("bias"))
print(" ".join(repr(float(v)) for v in L("w_out") @ np.concatenate([x1, u, y, [1.0]])))
)";
  const fs::path out = d / "out.txt";
  std::string cmd = "/usr/bin/python3 " + script.string() + " " + d.string() + " > " + out.string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(out.string());
  for (int i = 0; i < 2; ++i) {
    double v = 0;
    ASSERT_TRUE(in >> v);
    EXPECT_NEAR(v, y1(i), 1e-12 * (1 + std::abs(y1(i))));
  }
}

TEST(ModelIo, ExportNpyIsRowMajor) {
  fs::path d = fresh_dir("export");
  fs::create_directories(d);
  std::vector<double> pred{1, 2, 3, 4, 5, 6};
  export_npy((d / "p.npy").string(), pred.data(), 3, 2);
  NpyArray a = read_npy((d / "p.npy").string());
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{3, 2}));
  EXPECT_EQ(a.to_matrix()(1, 0), 3.0);
  Eigen::MatrixXd m(2, 2);
  m << 1, 2, 3, 4;
  export_npy((d / "m.npy").string(), m);
  EXPECT_EQ(read_npy((d / "m.npy").string()).to_matrix(), m);
}

}  // namespace
}  // namespace rcnav::esn
