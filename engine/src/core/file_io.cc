// Whole files in and out (file_io.h).
#include "rcnav/core/file_io.h"

#include <cerrno>
#include <fstream>
#include <cstring>

#include "rcnav/core/error.h"

namespace rcnav {
namespace {

// "cannot <verb> PATH", or "cannot <verb> file" when the field already names the path
std::string cannot(const char* verb, const std::string& path, const std::string& field) {
  return std::string("cannot ") + verb + " " + (field == path ? std::string("file") : path);
}

}  // namespace

std::string read_file(const std::string& path, const std::string& field) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kNotFound, field, cannot("open", path, field));
  std::string bytes;
  char buf[1 << 16];
  errno = 0;
  // read() itself, not `ss << rdbuf()`: that swallows a read error (a directory, EIO) into a
  // short, silently truncated result
  while (in.read(buf, sizeof buf) || in.gcount() > 0) bytes.append(buf, static_cast<std::size_t>(in.gcount()));
  if (in.bad())
    throw Error(ErrorCode::kIo, field, cannot("read", path, field) + (errno != 0 ? std::string(": ") + std::strerror(errno) : ""));
  return bytes;
}

void write_file(const std::string& path, std::string_view bytes, const std::string& field) {
  errno = 0;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    const int err = errno;
    if (err == ENOSPC || err == EDQUOT) throw_write_error(path, err, field);
    throw Error(ErrorCode::kIo, field,
                cannot("open", path, field) + " for writing" + (err != 0 ? std::string(": ") + std::strerror(err) : ""));
  }
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();  // the last buffered bytes are written here: a full disk can show only now
  if (!out) throw_write_error(path, errno, field);
}

}  // namespace rcnav
