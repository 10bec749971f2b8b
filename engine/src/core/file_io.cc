// Whole files in and out (file_io.h).
#include "rcnav/core/file_io.h"

#include <cerrno>
#include <fstream>
#include <sstream>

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
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(ErrorCode::kIo, field, cannot("read", path, field));
  return std::move(ss).str();
}

void write_file(const std::string& path, std::string_view bytes, const std::string& field) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(ErrorCode::kIo, field, cannot("open", path, field) + " for writing");
  errno = 0;
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();  // the last buffered bytes are written here: a full disk can show only now
  if (!out) throw_write_error(path, errno, field);
}

}  // namespace rcnav
