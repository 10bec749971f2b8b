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
//               out_of_range 406 instead of rcnav::Error;
//   - "duplicate": parse_json accepts an object with a key twice (the last one wins) instead of
//               refusing it (check_duplicate_keys()).
// With RCNAV_FUZZ_ALLOW_KNOWN=1 (scripts/fuzz.sh and the corpus replay set it) these three are
// counted and reported once on stderr but not treated as a crash, so fuzzing can look past them;
// with it unset or 0 they are findings like any other. Once the fixes are in, drop the setting.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <set>
#include <string>
#include <string_view>
#include <vector>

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

// A known finding (tag "utf8", "number" or "duplicate"): tolerated when allowed (reported once
// per tag), else a finding.
inline void known(const char* tag, const std::string& what) {
  if (!allow_known()) finding(std::string("[known: ") + tag + "] " + what);
  static std::set<std::string> reported;
  if (reported.insert(tag).second)
    std::fprintf(stderr, "rcnav fuzz: known finding [%s] tolerated (RCNAV_FUZZ_ALLOW_KNOWN): %s\n", tag, what.c_str());
}

// Whether a JSON text that parsed has an object with the same key twice.
struct DuplicateKeySax : nlohmann::json_sax<nlohmann::json> {
  std::vector<std::set<std::string>> open;
  bool duplicate = false;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override {
    open.emplace_back();
    return true;
  }
  bool key(string_t& k) override {
    if (!open.back().insert(k).second) duplicate = true;
    return !duplicate;
  }
  bool end_object() override {
    open.pop_back();
    return true;
  }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }
};

// Called on a text that parse_json accepted.
inline void check_duplicate_keys(std::string_view text) {
  DuplicateKeySax sax;
  nlohmann::json::sax_parse(text.begin(), text.end(), &sax);
  if (sax.duplicate) known("duplicate", "parse_json accepted an object with a duplicate key");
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
