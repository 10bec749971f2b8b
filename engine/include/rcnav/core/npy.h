// rcnav/core/npy.h — NumPy .npy and .npz files, so anyone can check rcnav's numbers in Python.
//
// Arrays are written in NumPy format version 1.0, little-endian, C order (row-major): element
// (i, j) of a 2-D array of shape (rows, cols) is data[i * cols + j]. Eigen matrices are
// column-major by default; the Eigen overloads below transpose on the way in and out, so a
// MatrixXd of shape rows x cols round-trips as a NumPy array of shape (rows, cols).
// .npz files are ZIP archives of .npy members, stored without compression (np.load reads them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rcnav {

enum class DType { kF32, kF64, kI32, kI64, kU8 };
std::size_t dtype_size(DType t);
const char* dtype_descr(DType t);  // "<f4", "<f8", "<i4", "<i8", "|u1"

template <class T> constexpr DType dtype_of();
template <> constexpr DType dtype_of<float>() { return DType::kF32; }
template <> constexpr DType dtype_of<double>() { return DType::kF64; }
template <> constexpr DType dtype_of<std::int32_t>() { return DType::kI32; }
template <> constexpr DType dtype_of<std::int64_t>() { return DType::kI64; }
template <> constexpr DType dtype_of<std::uint8_t>() { return DType::kU8; }

struct NpyArray {
  DType dtype = DType::kF64;
  std::vector<std::size_t> shape;
  std::vector<char> data;  // C order, little-endian

  std::size_t size() const;  // number of elements
  // elements converted to double (any dtype)
  std::vector<double> to_doubles() const;
  // 2-D (or 1-D as a column) array as an Eigen matrix of shape (shape[0], shape[1])
  Eigen::MatrixXd to_matrix() const;

  template <class T>
  static NpyArray from(const T* values, std::vector<std::size_t> shape);
  static NpyArray from_matrix(const Eigen::MatrixXd& m);
  static NpyArray from_matrix(const Eigen::MatrixXf& m);
};

// serialise to the bytes of a .npy file / parse them (Error naming `what` on malformed input)
std::string npy_bytes(const NpyArray& a);
NpyArray parse_npy(const std::string& bytes, const std::string& what = "npy");

void write_npy(const std::string& path, const NpyArray& a);
NpyArray read_npy(const std::string& path);

// .npz: name -> array (names without the .npy suffix)
void write_npz(const std::string& path, const std::map<std::string, NpyArray>& arrays);
std::map<std::string, NpyArray> read_npz(const std::string& path);
// the bytes of an .npz (stored or deflated members; `what` names it in errors); a member that
// unpacks to more than max_member_bytes, or members that together unpack to more than
// max_total_bytes, are Error(kLimit) before they are unpacked; two entries naming one member are
// an error
std::map<std::string, NpyArray> parse_npz(const std::string& bytes, const std::string& what,
                                          std::size_t max_member_bytes = static_cast<std::size_t>(-1),
                                          std::size_t max_total_bytes = static_cast<std::size_t>(-1));

template <class T>
NpyArray NpyArray::from(const T* values, std::vector<std::size_t> shape) {
  NpyArray a;
  a.dtype = dtype_of<T>();
  a.shape = std::move(shape);
  std::size_t n = a.size();
  a.data.resize(n * sizeof(T));
  if (n) std::memcpy(a.data.data(), values, n * sizeof(T));
  return a;
}

}  // namespace rcnav
