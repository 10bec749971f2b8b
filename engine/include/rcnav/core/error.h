// rcnav/core/error.h — the two error tiers of rcnav.
//
//  * rcnav::Error is a user error: bad input, a missing file, an unknown id, a system that cannot
//    be solved. It carries a machine-readable code, the path of the offending field (for example
//    "reservoir.spectral_radius" or "walls[3].x1"; empty when no field is to blame) and a message
//    for people. The server turns it into an HTTP 4xx with {"error": {code, message, field}}; the
//    command line prints "error: <field>: <message>".
//  * RCNAV_ASSERT(cond) checks an internal invariant and aborts with file:line when it is broken.
//    Inner kernels assume validated arguments and do not check them at all.
#pragma once

#include <stdexcept>
#include <string>

namespace rcnav {

enum class ErrorCode {
  kInvalidArgument,  // a field has a wrong type, value or combination (HTTP 400/422)
  kNotFound,         // a file, id or name does not exist (HTTP 404)
  kIo,               // reading or writing a file failed (HTTP 500)
  kNumerical,        // a linear system or computation failed (HTTP 422)
  kLimit,            // a request exceeds a configured resource limit (HTTP 413/422)
  kCancelled,        // a job was cancelled while it ran
  kStorageFull,      // a write failed for want of space (ENOSPC, EDQUOT, SQLITE_FULL) (HTTP 507)
  kUnprocessable,    // a well-formed request its target cannot carry out (dreaming a model that
                     // does not feed its outputs back) (HTTP 422)
};

const char* error_code_name(ErrorCode code);

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, std::string field, const std::string& message);
  // shorthand for kInvalidArgument
  Error(std::string field, const std::string& message);

  ErrorCode code() const { return code_; }
  const std::string& field() const { return field_; }
  // the message without the field prefix
  const std::string& message() const { return message_; }

 private:
  ErrorCode code_;
  std::string field_;
  std::string message_;
};

// The Error of a failed write of `path` from the errno of the failing call: kStorageFull when
// the device or quota is full, kIo otherwise; the message says which. It names `field` (the path
// itself when empty; otherwise the message names the path).
[[noreturn]] void throw_write_error(const std::string& path, int err, const std::string& field = "");

[[noreturn]] void assert_fail(const char* expr, const char* file, int line);

}  // namespace rcnav

#define RCNAV_ASSERT(cond) \
  do {                     \
    if (!(cond)) ::rcnav::assert_fail(#cond, __FILE__, __LINE__); \
  } while (0)
