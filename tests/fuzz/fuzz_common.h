// Shared by the fuzz targets (tests/fuzz/*.cc): how a finding is reported, and the findings that
// are known and being fixed elsewhere.
//
// A finding is a crash: a sanitizer report, an uncaught exception (libFuzzer reports it as a
// deadly signal via std::terminate) or a broken invariant (finding() aborts with a message).
// rcnav::Error is the expected outcome of a bad input and is never a finding.
//
// Known findings: the JSON boundary of rcnav/core/json_read.h has open fixes for
//   - "utf8":   an error message quoting invalid UTF-8 makes the strict Json::dump() throw
//               (nlohmann type_error 316);
//   - "number": a number out of double range ("1e400") escapes parse_json as nlohmann
//               out_of_range 406 instead of rcnav::Error.
// With RCNAV_FUZZ_ALLOW_KNOWN=1 (scripts/fuzz.sh and the corpus replay set it) these two are
// counted and reported once on stderr but not treated as a crash, so fuzzing can look past them;
// with it unset or 0 they are findings like any other. Once the fixes are in, drop the setting.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include <nlohmann/json.hpp>

namespace rcnav::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "\nrcnav fuzz finding: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

inline bool allow_known() {
  static const bool allow = [] {
    const char* v = std::getenv("RCNAV_FUZZ_ALLOW_KNOWN");
    return v != nullptr && *v != '\0' && std::strcmp(v, "0") != 0;
  }();
  return allow;
}

// A known finding (tag "utf8" or "number"): tolerated when allowed, else a finding.
inline void known(const char* tag, const std::string& what) {
  if (!allow_known()) finding(std::string("[known: ") + tag + "] " + what);
  static bool reported_utf8 = false, reported_number = false;
  bool& reported = std::strcmp(tag, "utf8") == 0 ? reported_utf8 : reported_number;
  if (!reported) {
    std::fprintf(stderr, "rcnav fuzz: known finding [%s] tolerated (RCNAV_FUZZ_ALLOW_KNOWN): %s\n", tag, what.c_str());
    reported = true;
  }
}

// Serialises j as the service does: the strict dump() of Json and the replacing dump of
// send_json (invalid UTF-8 replaced by U+FFFD), which must never throw.
inline void dump_both(const nlohmann::json& j, const char* what) {
  try {
    (void)j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } catch (const std::exception& e) {
    finding(std::string(what) + ": dump with error_handler_t::replace threw: " + e.what());
  }
  try {
    (void)j.dump();
  } catch (const nlohmann::json::type_error& e) {
    if (e.id == 316) known("utf8", std::string(what) + ": dump() threw: " + e.what());
    else finding(std::string(what) + ": dump() threw: " + e.what());
  }
}

}  // namespace rcnav::fuzz
