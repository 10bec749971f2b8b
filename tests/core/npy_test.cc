#include "rcnav/core/npy.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "rcnav/core/error.h"

namespace rcnav {

TEST(Npy, HeaderMatchesNumpyFormatSpec) {
  std::vector<double> v{1, 2, 3, 4, 5, 6};
  auto bytes = npy_bytes(NpyArray::from(v.data(), {2, 3}));
  ASSERT_EQ(bytes.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  std::size_t hlen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  EXPECT_EQ((10 + hlen) % 64, 0u);
  std::string header = bytes.substr(10, hlen);
  EXPECT_NE(header.find("'descr': '<f8'"), std::string::npos);
  EXPECT_NE(header.find("'shape': (2, 3)"), std::string::npos);
  EXPECT_EQ(header.back(), '\n');
  EXPECT_EQ(bytes.size(), 10 + hlen + 48);
  auto one = npy_bytes(NpyArray::from(v.data(), {6}));
  EXPECT_NE(one.find("'shape': (6,)"), std::string::npos);
}

TEST(Npy, EigenRoundTripKeepsRowMajorShape) {
  Eigen::MatrixXd m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  auto a = NpyArray::from_matrix(m);
  ASSERT_EQ(a.shape, (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(a.to_doubles(), (std::vector<double>{1, 2, 3, 4, 5, 6}));
  auto b = parse_npy(npy_bytes(a));
  EXPECT_EQ(b.to_matrix(), m);
}

TEST(Npy, NpzRoundTrip) {
  auto dir = std::filesystem::temp_directory_path() / "rcnav_npz_test";
  std::filesystem::create_directories(dir);
  std::string path = (dir / "t.npz").string();
  std::vector<float> f{1.5f, -2.0f};
  std::vector<std::int32_t> i{7, 8, 9};
  write_npz(path, {{"f", NpyArray::from(f.data(), {2})}, {"i", NpyArray::from(i.data(), {3, 1})}});
  auto z = read_npz(path);
  ASSERT_EQ(z.size(), 2u);
  EXPECT_EQ(z["f"].dtype, DType::kF32);
  EXPECT_EQ(z["f"].to_doubles(), (std::vector<double>{1.5, -2.0}));
  EXPECT_EQ(z["i"].shape, (std::vector<std::size_t>{3, 1}));
  EXPECT_EQ(z["i"].to_doubles(), (std::vector<double>{7, 8, 9}));
}

// numpy itself reads what we write (python3-numpy is installed by scripts/setup.sh)
TEST(Npy, NumpyReadsOurFiles) {
  if (std::system("/usr/bin/python3 -c 'import numpy' 2>/dev/null") != 0) GTEST_SKIP() << "python3-numpy missing";
  auto dir = std::filesystem::temp_directory_path() / "rcnav_npy_numpy";
  std::filesystem::create_directories(dir);
  Eigen::MatrixXd m(2, 3);
  m << 1, 2, 3, 4, 5, 6.5;
  write_npy((dir / "m.npy").string(), NpyArray::from_matrix(m));
  std::vector<std::int64_t> k{3, 4};
  write_npz((dir / "z.npz").string(), {{"k", NpyArray::from(k.data(), {2})}, {"m", NpyArray::from_matrix(m)}});
  std::string cmd = "/usr/bin/python3 -c \"import numpy as np; m=np.load('" + (dir / "m.npy").string() +
                    "'); z=np.load('" + (dir / "z.npz").string() +
                    "'); assert m.shape==(2,3) and m[1,2]==6.5 and m[0,1]==2; "
                    "assert list(z['k'])==[3,4] and (z['m']==m).all()\"";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

TEST(Npy, MalformedInputIsAnError) {
  EXPECT_THROW(parse_npy("not npy", "x"), Error);
  std::vector<double> v{1, 2};
  auto b = npy_bytes(NpyArray::from(v.data(), {2}));
  EXPECT_THROW(parse_npy(b.substr(0, b.size() - 3), "x"), Error);
}

}  // namespace rcnav
