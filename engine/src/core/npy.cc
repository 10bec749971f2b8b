#include "rcnav/core/npy.h"

#include <zlib.h>

#include <charconv>
#include <cstring>
#include <cerrno>
#include <limits>
#include <set>
#include <sstream>

#include "rcnav/core/error.h"
#include "rcnav/core/text.h"
#include "rcnav/core/file_io.h"

namespace rcnav {

std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::kF32: return 4;
    case DType::kF64: return 8;
    case DType::kI32: return 4;
    case DType::kI64: return 8;
    case DType::kU8: return 1;
  }
  return 0;
}

const char* dtype_descr(DType t) {
  switch (t) {
    case DType::kF32: return "<f4";
    case DType::kF64: return "<f8";
    case DType::kI32: return "<i4";
    case DType::kI64: return "<i8";
    case DType::kU8: return "|u1";
  }
  return "?";
}

std::size_t NpyArray::size() const {
  std::size_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

std::vector<double> NpyArray::to_doubles() const {
  std::size_t n = size();
  std::vector<double> out(n);
  const char* p = data.data();
  for (std::size_t i = 0; i < n; ++i) {
    switch (dtype) {
      case DType::kF32: { float v; std::memcpy(&v, p + 4 * i, 4); out[i] = v; break; }
      case DType::kF64: { double v; std::memcpy(&v, p + 8 * i, 8); out[i] = v; break; }
      case DType::kI32: { std::int32_t v; std::memcpy(&v, p + 4 * i, 4); out[i] = v; break; }
      case DType::kI64: { std::int64_t v; std::memcpy(&v, p + 8 * i, 8); out[i] = static_cast<double>(v); break; }
      case DType::kU8: out[i] = static_cast<unsigned char>(p[i]); break;
    }
  }
  return out;
}

Eigen::MatrixXd NpyArray::to_matrix() const {
  if (shape.size() > 2) throw Error("shape", "expected a 1-D or 2-D array");
  Eigen::Index rows = shape.empty() ? 1 : static_cast<Eigen::Index>(shape[0]);
  Eigen::Index cols = shape.size() == 2 ? static_cast<Eigen::Index>(shape[1]) : 1;
  auto v = to_doubles();
  return Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(v.data(), rows, cols);
}

template <class M>
static NpyArray from_eigen(const M& m) {
  using S = typename M::Scalar;
  Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r = m;
  return NpyArray::from<S>(r.data(), {static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols())});
}
NpyArray NpyArray::from_matrix(const Eigen::MatrixXd& m) { return from_eigen(m); }
NpyArray NpyArray::from_matrix(const Eigen::MatrixXf& m) { return from_eigen(m); }

std::string npy_bytes(const NpyArray& a) {
  std::string shape = "(";
  for (std::size_t i = 0; i < a.shape.size(); ++i) {
    shape += std::to_string(a.shape[i]);
    if (a.shape.size() == 1 || i + 1 < a.shape.size()) shape += ",";
    if (i + 1 < a.shape.size()) shape += " ";
  }
  shape += ")";
  std::string header = std::string("{'descr': '") + dtype_descr(a.dtype) +
                       "', 'fortran_order': False, 'shape': " + shape + ", }";
  // magic(6) + version(2) + len(2) + header + '\n' padded to a multiple of 64
  std::size_t total = 10 + header.size() + 1;
  std::size_t pad = (64 - total % 64) % 64;
  header.append(pad, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  std::uint16_t len = static_cast<std::uint16_t>(header.size());
  out.push_back(static_cast<char>(len & 0xff));
  out.push_back(static_cast<char>(len >> 8));
  out += header;
  out.append(a.data.data(), a.data.size());
  return out;
}

static std::string header_value(const std::string& h, const std::string& key, const std::string& what) {
  auto p = h.find("'" + key + "'");
  if (p == std::string::npos) throw Error(what, "npy header lacks '" + key + "'");
  p = h.find(':', p);
  if (p == std::string::npos) throw Error(what, "malformed npy header");
  ++p;
  while (p < h.size() && h[p] == ' ') ++p;
  std::size_t e = p;
  if (h[p] == '\'') {
    e = h.find('\'', p + 1);
    return h.substr(p + 1, e - p - 1);
  }
  if (h[p] == '(') {
    e = h.find(')', p);
    if (e == std::string::npos) throw Error(what, "malformed npy shape");
    return h.substr(p + 1, e - p - 1);
  }
  while (e < h.size() && h[e] != ',' && h[e] != '}') ++e;
  return h.substr(p, e - p);
}

NpyArray parse_npy(const std::string& b, const std::string& what) {
  if (b.size() < 10 || b.compare(0, 6, "\x93NUMPY") != 0) throw Error(what, "not a .npy file");
  int major = static_cast<unsigned char>(b[6]);
  std::size_t hlen, off;
  if (major == 1) {
    hlen = static_cast<unsigned char>(b[8]) | (static_cast<unsigned char>(b[9]) << 8);
    off = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) throw Error(what, "truncated .npy file");
    hlen = 0;
    for (int i = 0; i < 4; ++i) hlen |= static_cast<std::size_t>(static_cast<unsigned char>(b[8 + i])) << (8 * i);
    off = 12;
  } else {
    throw Error(what, "unsupported .npy version " + std::to_string(major));
  }
  if (b.size() < off + hlen) throw Error(what, "truncated .npy header");
  std::string h = b.substr(off, hlen);
  std::string descr = header_value(h, "descr", what);
  std::string fortran = header_value(h, "fortran_order", what);
  std::string shape = header_value(h, "shape", what);
  NpyArray a;
  if (descr == "<f4") a.dtype = DType::kF32;
  else if (descr == "<f8") a.dtype = DType::kF64;
  else if (descr == "<i4") a.dtype = DType::kI32;
  else if (descr == "<i8") a.dtype = DType::kI64;
  else if (descr == "|u1" || descr == "|b1") a.dtype = DType::kU8;
  else throw Error(what, "unsupported dtype '" + printable(descr, 40) + "' (rcnav reads <f4, <f8, <i4, <i8, |u1, |b1)");
  std::stringstream ss(shape);
  std::string tok;
  std::size_t elements = 1;
  while (std::getline(ss, tok, ',')) {
    const std::size_t i = tok.find_first_not_of(' '), j = tok.find_last_not_of(' ');
    if (i == std::string::npos) continue;
    std::size_t d = 0;
    const char* first = tok.data() + i;
    const char* last = tok.data() + j + 1;
    auto [ptr, ec] = std::from_chars(first, last, d);
    if (ec != std::errc() || ptr != last) throw Error(what, "malformed npy shape '" + printable(shape, 60) + "'");
    // a shape whose byte count overflows cannot match any file
    if (d != 0 && elements > std::numeric_limits<std::size_t>::max() / d / dtype_size(a.dtype))
      throw Error(what, "npy shape (" + printable(shape, 60) + ") is too large");
    elements *= d;
    a.shape.push_back(d);
  }
  std::size_t n = elements * dtype_size(a.dtype);
  if (b.size() - (off + hlen) < n) throw Error(what, "truncated .npy data");
  a.data.assign(b.begin() + static_cast<std::ptrdiff_t>(off + hlen),
                b.begin() + static_cast<std::ptrdiff_t>(off + hlen + n));
  if (fortran == "True" && a.shape.size() == 2) {
    // convert to C order
    std::size_t r = a.shape[0], c = a.shape[1], es = dtype_size(a.dtype);
    std::vector<char> t(a.data.size());
    for (std::size_t i = 0; i < r; ++i)
      for (std::size_t j = 0; j < c; ++j) std::memcpy(&t[(i * c + j) * es], &a.data[(j * r + i) * es], es);
    a.data.swap(t);
  } else if (fortran == "True" && a.shape.size() > 2) {
    throw Error(what, "Fortran-ordered arrays of more than 2 dimensions are not supported");
  }
  return a;
}

void write_npy(const std::string& path, const NpyArray& a) { write_file(path, npy_bytes(a), path); }
NpyArray read_npy(const std::string& path) { return parse_npy(read_file(path, path), path); }

// ---- minimal ZIP (stored members, ZIP64 not needed below 4 GiB) ------------------------------
namespace {
void put16(std::string& s, std::uint32_t v) { s.push_back(char(v & 0xff)); s.push_back(char((v >> 8) & 0xff)); }
void put32(std::string& s, std::uint32_t v) { put16(s, v & 0xffff); put16(s, v >> 16); }
std::uint32_t get16(const std::string& s, std::size_t p) {
  return static_cast<unsigned char>(s[p]) | (static_cast<unsigned char>(s[p + 1]) << 8);
}
std::uint32_t get32(const std::string& s, std::size_t p) { return get16(s, p) | (get16(s, p + 2) << 16); }
}  // namespace

void write_npz(const std::string& path, const std::map<std::string, NpyArray>& arrays) {
  std::string out, central;
  std::uint32_t count = 0;
  for (const auto& [name, arr] : arrays) {
    std::string fname = name + ".npy";
    std::string body = npy_bytes(arr);
    if (body.size() >= 0xFFFFFFFFull || out.size() >= 0xFFFFFFFFull)
      throw Error(ErrorCode::kLimit, path, ".npz members above 4 GiB are not supported");
    std::uint32_t crc = static_cast<std::uint32_t>(
        crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size())));
    std::uint32_t offset = static_cast<std::uint32_t>(out.size());
    // local file header
    put32(out, 0x04034b50); put16(out, 20); put16(out, 0); put16(out, 0);  // version, flags, stored
    put16(out, 0); put16(out, 0x21);                                        // time, date (1980-01-01)
    put32(out, crc); put32(out, static_cast<std::uint32_t>(body.size())); put32(out, static_cast<std::uint32_t>(body.size()));
    put16(out, static_cast<std::uint32_t>(fname.size())); put16(out, 0);
    out += fname;
    out += body;
    // central directory entry
    put32(central, 0x02014b50); put16(central, 20); put16(central, 20); put16(central, 0); put16(central, 0);
    put16(central, 0); put16(central, 0x21);
    put32(central, crc); put32(central, static_cast<std::uint32_t>(body.size())); put32(central, static_cast<std::uint32_t>(body.size()));
    put16(central, static_cast<std::uint32_t>(fname.size())); put16(central, 0); put16(central, 0);
    put16(central, 0); put16(central, 0); put32(central, 0); put32(central, offset);
    central += fname;
    ++count;
  }
  std::uint32_t cd_offset = static_cast<std::uint32_t>(out.size());
  out += central;
  put32(out, 0x06054b50); put16(out, 0); put16(out, 0); put16(out, count); put16(out, count);
  put32(out, static_cast<std::uint32_t>(central.size())); put32(out, cd_offset); put16(out, 0);
  write_file(path, out, path);
}

std::map<std::string, NpyArray> read_npz(const std::string& path) { return parse_npz(read_file(path, path), path); }

std::map<std::string, NpyArray> parse_npz(const std::string& z, const std::string& path, std::size_t max_member_bytes,
                                          std::size_t max_total_bytes) {
  // find the end-of-central-directory record
  if (z.size() < 22) throw Error(path, "not a .npz (ZIP) file");
  std::size_t eocd = std::string::npos;
  for (std::size_t p = z.size() - 22 + 1; p-- > 0 && z.size() - p <= 22 + 65535;) {
    if (get32(z, p) == 0x06054b50) { eocd = p; break; }
  }
  if (eocd == std::string::npos) throw Error(path, "not a .npz (ZIP) file");
  std::uint32_t count = get16(z, eocd + 10);
  std::size_t p = get32(z, eocd + 16);
  std::map<std::string, NpyArray> out;
  std::set<std::uint32_t> offsets;  // local headers seen: two entries of one member would unpack it twice
  std::size_t total = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    if (p + 46 > z.size() || get32(z, p) != 0x02014b50) throw Error(path, "corrupt ZIP central directory");
    std::uint32_t method = get16(z, p + 10);
    std::uint32_t csize = get32(z, p + 20), usize = get32(z, p + 24);
    std::uint32_t nlen = get16(z, p + 28), xlen = get16(z, p + 30), clen = get16(z, p + 32);
    std::uint32_t loff = get32(z, p + 42);
    if (p + 46 + nlen > z.size()) throw Error(path, "corrupt ZIP central directory");
    std::string name = z.substr(p + 46, nlen);
    p += 46 + nlen + xlen + clen;
    if (csize == 0xFFFFFFFFu || usize == 0xFFFFFFFFu || loff == 0xFFFFFFFFu)
      throw Error(path, "ZIP64 member " + printable(name, 60) + " (over 4 GiB) is not supported");
    if (usize > max_member_bytes)
      throw Error(ErrorCode::kLimit, path,
                  "member " + printable(name, 60) + " unpacks to " + std::to_string(usize) + " bytes, over the limit of " +
                      std::to_string(max_member_bytes));
    total += usize;
    if (total > max_total_bytes)
      throw Error(ErrorCode::kLimit, path,
                  "the members unpack to more than the limit of " + std::to_string(max_total_bytes) + " bytes");
    if (!offsets.insert(loff).second) throw Error(path, "two ZIP entries share the member of " + printable(name, 60));
    if (static_cast<std::size_t>(loff) + 30 > z.size() || get32(z, loff) != 0x04034b50)
      throw Error(path, "corrupt ZIP entry " + printable(name, 60));
    std::size_t data = static_cast<std::size_t>(loff) + 30 + get16(z, loff + 26) + get16(z, loff + 28);
    if (data > z.size() || z.size() - data < csize) throw Error(path, "truncated ZIP entry " + printable(name, 60));
    std::string body;
    if (method == 0) {
      if (csize != usize) throw Error(path, "corrupt stored ZIP entry " + printable(name, 60));
      body = z.substr(data, csize);
    } else if (method == 8) {
      body.resize(usize);
      z_stream s{};
      s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(z.data() + data));  // zlib does not write its input
      s.avail_in = csize;
      s.next_out = reinterpret_cast<Bytef*>(body.data());
      s.avail_out = usize;
      if (inflateInit2(&s, -MAX_WBITS) != Z_OK) throw Error(path, "inflate failed");
      int rc = inflate(&s, Z_FINISH);
      const std::size_t produced = s.total_out;
      inflateEnd(&s);
      if (rc != Z_STREAM_END || produced != usize) throw Error(path, "corrupt deflated entry " + printable(name, 60));
    } else {
      throw Error(path, "unsupported ZIP compression method in " + printable(name, 60));
    }
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    out[name] = parse_npy(body, path + ":" + printable(name, 60));
  }
  return out;
}

}  // namespace rcnav
