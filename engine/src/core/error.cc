#include "rcnav/core/error.h"

#include <cerrno>
#include <cstring>

#include <cstdio>
#include <cstdlib>

namespace rcnav {

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return "invalid_argument";
    case ErrorCode::kNotFound: return "not_found";
    case ErrorCode::kIo: return "io_error";
    case ErrorCode::kNumerical: return "numerical_error";
    case ErrorCode::kLimit: return "limit_exceeded";
    case ErrorCode::kCancelled: return "cancelled";
    case ErrorCode::kStorageFull: return "storage_full";
    case ErrorCode::kUnprocessable: return "unprocessable";
  }
  return "error";
}

static std::string compose(const std::string& field, const std::string& message) {
  return field.empty() ? message : field + ": " + message;
}

Error::Error(ErrorCode code, std::string field, const std::string& message)
    : std::runtime_error(compose(field, message)), code_(code), field_(std::move(field)),
      message_(message) {}

Error::Error(std::string field, const std::string& message)
    : Error(ErrorCode::kInvalidArgument, std::move(field), message) {}

void assert_fail(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "rcnav: internal invariant broken: %s at %s:%d\n", expr, file, line);
  std::abort();
}

void throw_write_error(const std::string& path, int err, const std::string& field) {
  const std::string f = field.empty() ? path : field;
  const std::string what = f == path ? "write failed: " : "write of " + path + " failed: ";
  if (err == ENOSPC || err == EDQUOT)
    throw Error(ErrorCode::kStorageFull, f, what + "no space left on the device (" + std::string(std::strerror(err)) + ")");
  throw Error(ErrorCode::kIo, f, what + (err != 0 ? std::strerror(err) : "unknown error"));
}

}  // namespace rcnav
