// Shared by the fuzz targets (tests/fuzz/*.cc): how a finding is reported.
//
// A finding is a crash: a sanitizer report, an uncaught exception (libFuzzer reports it as a
// deadly signal via std::terminate) or a broken invariant (finding() aborts with a message).
// rcnav::Error is the expected outcome of a bad input and is never a finding.
//
// Regression inputs of the findings fixed so far are kept in corpus/<target>/finding-*.json
// (invalid UTF-8 in an error message, 1e400, a duplicate key, a λ grid of 1e9 built while
// parsing); fuzz_corpus_replay replays them in every build.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcnav/core/json_read.h"

namespace rcnav::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "\nrcnav fuzz finding: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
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
  if (sax.duplicate) finding("parse_json accepted an object with a duplicate key");
}

// parse_json as the service calls it: nullopt after reporting an rcnav::Error to `on_error`
// (the expected outcome of a bad text); an accepted text is checked for duplicate keys. Any
// other exception escapes to the target's catch-all, where it is a finding.
template <class OnError>
std::optional<nlohmann::json> parse(std::string_view text, const std::string& what, OnError&& on_error) {
  try {
    nlohmann::json j = rcnav::parse_json(text, what);
    check_duplicate_keys(text);
    return j;
  } catch (const rcnav::Error& e) {
    on_error(e);
    return std::nullopt;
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
    finding(std::string(what) + ": dump() threw (a message quotes invalid UTF-8): " + e.what());
  }
}

}  // namespace rcnav::fuzz
