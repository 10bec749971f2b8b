// rcnav/core/json_read.h — strict conversion of JSON into typed options structs.
//
// JSON is turned into the typed structs at the boundary only (the command line, data files, the
// server). JsonReader reads one JSON object: every read names the field by its full path
// ("reservoir.sparsity", "walls[2].x0"), a wrong type or a missing required key throws
// rcnav::Error naming that path, and finish() rejects keys that nobody read, so a misspelt
// option is an error rather than silently ignored.
//
//   JsonReader r(j, "reservoir");
//   r.get("size", opts.size);               // optional: keeps the default when absent
//   opts.seed = r.required<uint64_t>("seed");
//   r.finish();                             // unknown keys -> Error("reservoir.sizee", ...)
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcnav/core/error.h"

namespace rcnav {

using Json = nlohmann::json;

// Parses text as JSON. A syntax error, invalid UTF-8 or a number out of range (1e400) becomes
// Error(field = what, "invalid JSON: ..."); a key given twice in one object is
// Error(field = its path, "duplicate key ..."); arrays and objects nested deeper than
// kMaxJsonDepth are Error(field = what, "JSON nested deeper than ...") as soon as the parser
// reaches that depth (copying or walking a JSON value recurses per level, so a million '[' must
// not reach the consumers).
inline constexpr int kMaxJsonDepth = 64;
Json parse_json(std::string_view text, const std::string& what = "");
// Compact JSON text of j that cannot fail: a string that is not valid UTF-8 (from a client or a
// file) is written with U+FFFD in place of its bad bytes (nlohmann's dump() would throw).
std::string dump_json(const Json& j);
// Reads and parses a file (kNotFound if it cannot be opened).
Json read_json_file(const std::string& path);

// "a.b" + "c" -> "a.b.c"; "" + "c" -> "c"
std::string join_field(const std::string& parent, std::string_view key);
// "walls" + 3 -> "walls[3]"
std::string index_field(const std::string& parent, std::size_t i);

// Converts a JSON value to T or throws Error(field, "expected <type>").
// Supported: bool, int, int64_t, uint64_t, double, float, std::string, Json and std::vector<...>
// of these. Integers reject fractional and out-of-range numbers.
template <class T>
T json_as(const Json& v, const std::string& field);
template <> bool json_as<bool>(const Json& v, const std::string& field);
template <> int json_as<int>(const Json& v, const std::string& field);
template <> std::int64_t json_as<std::int64_t>(const Json& v, const std::string& field);
template <> std::uint64_t json_as<std::uint64_t>(const Json& v, const std::string& field);
template <> double json_as<double>(const Json& v, const std::string& field);
template <> float json_as<float>(const Json& v, const std::string& field);
template <> std::string json_as<std::string>(const Json& v, const std::string& field);
template <> Json json_as<Json>(const Json& v, const std::string& field);
template <> std::vector<double> json_as<std::vector<double>>(const Json& v, const std::string& field);
template <> std::vector<float> json_as<std::vector<float>>(const Json& v, const std::string& field);
template <> std::vector<int> json_as<std::vector<int>>(const Json& v, const std::string& field);
template <> std::vector<std::int64_t> json_as<std::vector<std::int64_t>>(const Json& v, const std::string& field);
template <> std::vector<std::uint64_t> json_as<std::vector<std::uint64_t>>(const Json& v, const std::string& field);
template <> std::vector<std::string> json_as<std::vector<std::string>>(const Json& v, const std::string& field);
template <> std::vector<bool> json_as<std::vector<bool>>(const Json& v, const std::string& field);
template <> std::vector<Json> json_as<std::vector<Json>>(const Json& v, const std::string& field);

class JsonReader {
 public:
  // throws Error(path, "expected an object") when j is not an object
  JsonReader(const Json& j, std::string path);

  bool has(std::string_view key) const;   // present and not null
  bool is_null(std::string_view key) const;  // present and null
  const std::string& path() const { return path_; }
  std::string field(std::string_view key) const { return join_field(path_, key); }

  // optional key: leaves out unchanged when absent; a JSON null is refused (Error(field, "is
  // null ...")): a client's null is a mistake more often than a wish for the default
  template <class T>
  bool get(std::string_view key, T& out) {
    const Json* v = find(key);
    if (v == nullptr) {
      if (is_null(key)) throw Error(field(key), "is null; leave the field out to get its default");
      return false;
    }
    out = json_as<T>(*v, field(key));
    return true;
  }
  template <class T>
  T get_or(std::string_view key, T fallback) {
    get(key, fallback);
    return fallback;
  }
  // required key: Error(field, "is required") when absent
  template <class T>
  T required(std::string_view key) {
    return json_as<T>(require(key), field(key));
  }
  // raw access (marks the key as read); nullptr when absent or null
  const Json* find(std::string_view key);
  const Json& require(std::string_view key);
  // a nested object reader; required
  JsonReader object(std::string_view key);

  // throws Error naming the first key that was never read
  void finish() const;

 private:
  const Json& j_;
  std::string path_;
  std::set<std::string, std::less<>> used_;
};

// Range checks that name the field. Each throws Error(field, "must be ...").
void check_range(const std::string& field, double v, double lo, double hi);
void check_positive(const std::string& field, double v);      // v > 0
void check_nonnegative(const std::string& field, double v);   // v >= 0
void check_finite(const std::string& field, double v);

}  // namespace rcnav
