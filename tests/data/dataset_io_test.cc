// Tests for rcnav/data/dataset_io.h: round trips, the CSV layout, and NumPy (/usr/bin/python3)
// reading the npz and CSV files and seeing the same numbers.
#include "rcnav/data/dataset_io.h"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/core/npy.h"

namespace rcnav::data {
namespace {

namespace fs = std::filesystem;

Dataset sample_dataset(std::size_t n) {
  Dataset d;
  d.environment = "E4 \"quoted\"";
  d.seed = 18446744073709551557ull;  // near 2^64: must survive JSON
  d.robot = 2;
  d.sample_period = 30.0;
  for (std::size_t t = 0; t < n; ++t) {
    for (int j = 0; j < kSensors; ++j) {
      d.distance.push_back(1.0 / (3.0 + t + j));  // not exactly representable in few digits
      d.colour.push_back(std::fmod(0.1 * j + 0.01 * t, 1.0));
      d.contact.push_back((t + j) % 4 == 0 ? 1.0 : 0.0);
    }
    d.actuator.push_back(-15.0 + 0.1 * t);
    d.x.push_back(std::sqrt(2.0) * t);
    d.y.push_back(-1e-300 * t + 1e10);
    d.heading.push_back(std::remainder(0.3 * t, 6.283185307179586));
    d.location.push_back(static_cast<std::int32_t>(t % 5) - 1);
    d.target.push_back(static_cast<std::int32_t>(t % 3));
    d.episode.push_back(static_cast<std::int32_t>(t / 4));
  }
  return d;
}

void expect_same(const Dataset& a, const Dataset& b) {
  EXPECT_EQ(a.environment, b.environment);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.robot, b.robot);
  EXPECT_EQ(a.sample_period, b.sample_period);
  EXPECT_EQ(a.distance, b.distance);
  EXPECT_EQ(a.colour, b.colour);
  EXPECT_EQ(a.contact, b.contact);
  EXPECT_EQ(a.actuator, b.actuator);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.heading, b.heading);
  EXPECT_EQ(a.location, b.location);
  EXPECT_EQ(a.target, b.target);
  EXPECT_EQ(a.episode, b.episode);
}

class DatasetIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rcnav_dataset_io_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(DatasetIo, NpzRoundTrip) {
  Dataset d = sample_dataset(23);
  write_dataset(d, path("d.npz"), "npz");
  expect_same(read_dataset(path("d.npz")), d);
  auto arrays = read_npz(path("d.npz"));
  EXPECT_EQ(arrays.at("distance").shape, (std::vector<std::size_t>{23, 17}));
  EXPECT_EQ(arrays.at("episode").dtype, DType::kI32);
  EXPECT_EQ(arrays.at("meta").dtype, DType::kU8);
}

TEST_F(DatasetIo, NpyDirectoryRoundTrip) {
  Dataset d = sample_dataset(9);
  write_dataset(d, path("dir/sub"), DatasetFormat::kNpy);
  EXPECT_TRUE(fs::exists(path("dir/sub/meta.json")));
  EXPECT_TRUE(fs::exists(path("dir/sub/colour.npy")));
  expect_same(read_dataset(path("dir/sub")), d);
  Json meta = read_json_file(path("dir/sub/meta.json"));
  EXPECT_EQ(meta["steps"], 9);
  EXPECT_EQ(meta["sample_period"], 30.0);
}

TEST_F(DatasetIo, EmptyDatasetRoundTrip) {
  Dataset d;
  d.environment = "empty";
  write_dataset(d, path("e.npz"), "npz");
  expect_same(read_dataset(path("e.npz")), d);
}

TEST_F(DatasetIo, CsvLayoutAndExactValues) {
  Dataset d = sample_dataset(12);
  write_dataset(d, path("d.csv"), "csv");
  std::ifstream in(path("d.csv"));
  std::string header;
  std::getline(in, header);
  std::string want = "step,episode,location,target,x,y,heading,actuator";
  for (const char* g : {"distance", "colour", "contact"})
    for (int j = 0; j < 17; ++j) want += std::string(",") + g + "_" + std::to_string(j);
  EXPECT_EQ(header, want);
  std::string line;
  std::size_t t = 0;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(std::strtod(cell.c_str(), nullptr));
    ASSERT_EQ(v.size(), 8u + 3 * 17);
    EXPECT_EQ(v[0], static_cast<double>(t));
    EXPECT_EQ(v[1], d.episode[t]);
    EXPECT_EQ(v[2], d.location[t]);
    EXPECT_EQ(v[3], d.target[t]);
    EXPECT_EQ(v[4], d.x[t]);  // %.17g reads back exactly
    EXPECT_EQ(v[5], d.y[t]);
    EXPECT_EQ(v[6], d.heading[t]);
    EXPECT_EQ(v[7], d.actuator[t]);
    for (int j = 0; j < 17; ++j) {
      EXPECT_EQ(v[8 + j], d.distance[t * 17 + j]);
      EXPECT_EQ(v[25 + j], d.colour[t * 17 + j]);
      EXPECT_EQ(v[42 + j], d.contact[t * 17 + j]);
    }
    ++t;
  }
  EXPECT_EQ(t, 12u);
}

TEST_F(DatasetIo, NumpyReadsNpzAndCsv) {
  if (std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  Dataset d = sample_dataset(15);
  write_dataset(d, path("d.npz"), "npz");
  write_dataset(d, path("d.csv"), "csv");
  // numpy loads both files, checks they agree and writes what it saw into out.npz
  std::ofstream py(path("check.py"));
  py << R"(import json, sys
import numpy as np
z = np.load(sys.argv[1])
meta = json.loads(bytes(z["meta"]).decode())
c = np.genfromtxt(sys.argv[2], delimiter=",", names=True)
T = meta["steps"]
assert z["distance"].shape == (T, 17) and z["distance"].dtype == np.float64, z["distance"].shape
assert z["episode"].dtype == np.int32 and z["episode"].shape == (T,)
dist_csv = np.stack([c["distance_%d" % j] for j in range(17)], axis=1)
assert np.array_equal(dist_csv, z["distance"])
for k in ["x", "y", "heading", "actuator", "episode", "location", "target"]:
    assert np.array_equal(c[k], z[k]), k
assert np.array_equal(c["step"], np.arange(T))
out = {"distance": dist_csv, "colour": np.stack([c["colour_%d" % j] for j in range(17)], axis=1),
       "x": c["x"], "heading": z["heading"], "location": z["location"],
       "seed": np.array([meta["seed"]], dtype=np.uint64).view(np.int64),
       "period": np.array([meta["sample_period"]]),
       "env": np.frombuffer(meta["environment"].encode(), dtype=np.uint8)}
np.savez(sys.argv[3], **out)
)";
  py.close();
  std::string cmd = "/usr/bin/python3 " + path("check.py") + " " + path("d.npz") + " " + path("d.csv") + " " +
                    path("out.npz");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto out = read_npz(path("out.npz"));
  EXPECT_EQ(out.at("distance").to_doubles(), d.distance);
  EXPECT_EQ(out.at("colour").to_doubles(), d.colour);
  EXPECT_EQ(out.at("x").to_doubles(), d.x);
  EXPECT_EQ(out.at("heading").to_doubles(), d.heading);
  std::vector<double> loc(d.location.begin(), d.location.end());
  EXPECT_EQ(out.at("location").to_doubles(), loc);
  std::int64_t seed;
  std::memcpy(&seed, out.at("seed").data.data(), 8);
  EXPECT_EQ(static_cast<std::uint64_t>(seed), d.seed);
  EXPECT_EQ(out.at("period").to_doubles()[0], 30.0);
  const auto& env = out.at("env").data;
  EXPECT_EQ(std::string(env.begin(), env.end()), d.environment);
}

TEST_F(DatasetIo, Errors) {
  try {
    read_dataset(path("missing.npz"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_EQ(e.field(), path("missing.npz"));
  }
  try {
    parse_dataset_format("xml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "format");
  }
  Dataset bad = sample_dataset(4);
  bad.heading.pop_back();
  try {
    write_dataset(bad, path("b.npz"), "npz");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "dataset.heading");
  }
  try {
    write_dataset(sample_dataset(2), path("no/such/dir/d.csv"), "csv");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kIo);
  }
  // an npz that lacks a channel, or has a wrong shape, names the file and the channel
  Dataset d = sample_dataset(3);
  write_dataset(d, path("ok.npz"), "npz");
  auto arrays = read_npz(path("ok.npz"));
  auto lacking = arrays;
  lacking.erase("x");
  write_npz(path("lacking.npz"), lacking);
  try {
    read_dataset(path("lacking.npz"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), path("lacking.npz"));
    EXPECT_NE(std::string(e.what()).find("'x'"), std::string::npos) << e.what();
  }
  auto reshaped = arrays;
  std::vector<double> two(2, 0.0);
  reshaped["y"] = NpyArray::from(two.data(), {2});
  write_npz(path("reshaped.npz"), reshaped);
  try {
    read_dataset(path("reshaped.npz"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), path("reshaped.npz"));
    EXPECT_NE(std::string(e.what()).find("'y'"), std::string::npos) << e.what();
  }
  auto no_meta = arrays;
  no_meta.erase("meta");
  write_npz(path("nometa.npz"), no_meta);
  EXPECT_THROW(read_dataset(path("nometa.npz")), Error);
  // npy directory without meta.json
  write_dataset(d, path("dir"), "npy");
  fs::remove(path("dir/meta.json"));
  try {
    read_dataset(path("dir"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
  }
}

}  // namespace
}  // namespace rcnav::data
