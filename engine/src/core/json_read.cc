#include "rcnav/core/json_read.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "rcnav/core/text.h"
#include "rcnav/core/file_io.h"

namespace rcnav {

namespace {

// Where the parser is, for naming a duplicate key: one frame per open object or array.
struct ParseFrame {
  bool object;
  std::set<std::string> keys;  // keys seen in this object
  std::string key;             // the current key (objects)
  std::size_t index = 0;       // the next element's index (arrays)
};

std::string frame_path(const std::vector<ParseFrame>& stack) {
  std::string path;
  for (std::size_t d = 0; d + 1 < stack.size(); ++d) {
    const ParseFrame& f = stack[d];
    path = f.object ? join_field(path, printable(f.key, 100)) : index_field(path, f.index);
  }
  return path;
}

}  // namespace

Json parse_json(std::string_view text, const std::string& what) {
  // duplicate keys are refused (a JSON parser would silently keep one of them), and so is
  // nesting deeper than kMaxJsonDepth before the deep value is built
  std::vector<ParseFrame> stack;
  auto track = [&](int, Json::parse_event_t event, Json& parsed) {
    using E = Json::parse_event_t;
    auto element_done = [&] {
      if (!stack.empty() && !stack.back().object) ++stack.back().index;
    };
    switch (event) {
      case E::object_start:
      case E::array_start:
        if (static_cast<int>(stack.size()) >= kMaxJsonDepth)
          throw Error(what, "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
        stack.push_back({event == E::object_start, {}, {}, 0});
        break;
      case E::object_end:
      case E::array_end:
        stack.pop_back();
        element_done();
        break;
      case E::key: {
        ParseFrame& f = stack.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) {
          std::string field = join_field(frame_path(stack), printable(f.key, 100));
          throw Error(field, "duplicate key '" + printable(f.key, 100) + "'" + (what.empty() ? "" : " in " + printable(what)));
        }
        break;
      }
      case E::value: element_done(); break;
    }
    return true;
  };
  try {
    return Json::parse(text.begin(), text.end(), track);
  } catch (const Json::exception& e) {
    // syntax errors, invalid UTF-8, numbers out of range (1e400): the parser's message quotes the
    // input it stopped at, which may itself be invalid UTF-8
    throw Error(what, "invalid JSON: " + printable(e.what(), 300));
  }
}

std::string dump_json(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

Json read_json_file(const std::string& path) { return parse_json(read_file(path, path), path); }

std::string join_field(const std::string& parent, std::string_view key) {
  if (parent.empty()) return std::string(key);
  return parent + "." + std::string(key);
}

std::string index_field(const std::string& parent, std::size_t i) {
  return parent + "[" + std::to_string(i) + "]";
}

namespace {

const char* type_name(const Json& v) {
  switch (v.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::boolean: return "a boolean";
    case Json::value_t::string: return "a string";
    case Json::value_t::array: return "an array";
    case Json::value_t::object: return "an object";
    case Json::value_t::number_float:
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned: return "a number";
    default: return "an unsupported value";
  }
}

[[noreturn]] void type_error(const Json& v, const std::string& field, const char* expected) {
  throw Error(field, std::string("expected ") + expected + ", got " + type_name(v));
}

// Above the type's maximum is too large (kLimit, like every size over a cap: 422 on the server),
// below its minimum an invalid value (400).
template <class I>
[[noreturn]] void integer_range_error(const std::string& field, bool above) {
  const std::string range =
      "[" + std::to_string(std::numeric_limits<I>::min()) + ", " + std::to_string(std::numeric_limits<I>::max()) + "]";
  if (above) throw Error(ErrorCode::kLimit, field, "is too large: must be an integer in " + range);
  throw Error(field, "is out of range: must be an integer in " + range);
}

template <class I>
I as_integer(const Json& v, const std::string& field, const char* expected) {
  if (!v.is_number()) type_error(v, field, expected);
  if (v.is_number_float()) {
    double d = v.get<double>();
    if (!std::isfinite(d) || d != std::floor(d)) throw Error(field, std::string("expected ") + expected + ", got a fractional number");
    // the largest I as a double rounds up to 2^digits, itself out of range
    if (d < static_cast<double>(std::numeric_limits<I>::min())) integer_range_error<I>(field, false);
    if (d >= std::ldexp(1.0, std::numeric_limits<I>::digits)) integer_range_error<I>(field, true);
    return static_cast<I>(d);
  }
  if (v.is_number_unsigned()) {
    auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<I>::max())) integer_range_error<I>(field, true);
    return static_cast<I>(u);
  }
  auto s = v.get<std::int64_t>();
  if (s < 0 && std::numeric_limits<I>::min() == 0) throw Error(field, "must be >= 0");
  if (s < static_cast<std::int64_t>(std::numeric_limits<I>::min())) integer_range_error<I>(field, false);
  if (s > 0 && static_cast<std::uint64_t>(s) > static_cast<std::uint64_t>(std::numeric_limits<I>::max()))
    integer_range_error<I>(field, true);
  return static_cast<I>(s);
}

}  // namespace

template <> bool json_as<bool>(const Json& v, const std::string& f) {
  if (!v.is_boolean()) type_error(v, f, "a boolean");
  return v.get<bool>();
}
template <> int json_as<int>(const Json& v, const std::string& f) { return as_integer<int>(v, f, "an integer"); }
template <> std::int64_t json_as<std::int64_t>(const Json& v, const std::string& f) {
  return as_integer<std::int64_t>(v, f, "an integer");
}
template <> std::uint64_t json_as<std::uint64_t>(const Json& v, const std::string& f) {
  return as_integer<std::uint64_t>(v, f, "a non-negative integer");
}
template <> double json_as<double>(const Json& v, const std::string& f) {
  if (!v.is_number()) type_error(v, f, "a number");
  double d = v.get<double>();
  if (!std::isfinite(d)) throw Error(f, "must be finite");
  return d;
}
template <> float json_as<float>(const Json& v, const std::string& f) {
  return static_cast<float>(json_as<double>(v, f));
}
template <> std::string json_as<std::string>(const Json& v, const std::string& f) {
  if (!v.is_string()) type_error(v, f, "a string");
  return v.get<std::string>();
}
template <> Json json_as<Json>(const Json& v, const std::string&) { return v; }

template <class E>
static std::vector<E> as_vector(const Json& v, const std::string& f) {
  if (!v.is_array()) type_error(v, f, "an array");
  std::vector<E> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(json_as<E>(v[i], index_field(f, i)));
  return out;
}
template <> std::vector<double> json_as<std::vector<double>>(const Json& v, const std::string& f) { return as_vector<double>(v, f); }
template <> std::vector<float> json_as<std::vector<float>>(const Json& v, const std::string& f) { return as_vector<float>(v, f); }
template <> std::vector<int> json_as<std::vector<int>>(const Json& v, const std::string& f) { return as_vector<int>(v, f); }
template <> std::vector<std::int64_t> json_as<std::vector<std::int64_t>>(const Json& v, const std::string& f) { return as_vector<std::int64_t>(v, f); }
template <> std::vector<std::uint64_t> json_as<std::vector<std::uint64_t>>(const Json& v, const std::string& f) { return as_vector<std::uint64_t>(v, f); }
template <> std::vector<std::string> json_as<std::vector<std::string>>(const Json& v, const std::string& f) { return as_vector<std::string>(v, f); }
template <> std::vector<bool> json_as<std::vector<bool>>(const Json& v, const std::string& f) { return as_vector<bool>(v, f); }
template <> std::vector<Json> json_as<std::vector<Json>>(const Json& v, const std::string& f) { return as_vector<Json>(v, f); }

JsonReader::JsonReader(const Json& j, std::string path) : j_(j), path_(std::move(path)) {
  if (!j_.is_object()) type_error(j_, path_.empty() ? "(document)" : path_, "an object");
}

bool JsonReader::has(std::string_view key) const {
  auto it = j_.find(std::string(key));
  return it != j_.end() && !it->is_null();
}

bool JsonReader::is_null(std::string_view key) const {
  auto it = j_.find(std::string(key));
  return it != j_.end() && it->is_null();
}

const Json* JsonReader::find(std::string_view key) {
  auto it = j_.find(std::string(key));
  used_.insert(std::string(key));
  if (it == j_.end() || it->is_null()) return nullptr;
  return &*it;
}

const Json& JsonReader::require(std::string_view key) {
  const Json* v = find(key);
  if (v == nullptr) throw Error(field(key), "is required");
  return *v;
}

JsonReader JsonReader::object(std::string_view key) { return JsonReader(require(key), field(key)); }

void JsonReader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (used_.find(it.key()) == used_.end()) throw Error(field(it.key()), "unknown field");
  }
}

static std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void check_finite(const std::string& field, double v) {
  if (!std::isfinite(v)) throw Error(field, "must be finite");
}
void check_range(const std::string& field, double v, double lo, double hi) {
  check_finite(field, v);
  if (v < lo || v > hi) throw Error(field, "must be in [" + fmt(lo) + ", " + fmt(hi) + "], got " + fmt(v));
}
void check_positive(const std::string& field, double v) {
  check_finite(field, v);
  if (!(v > 0)) throw Error(field, "must be > 0, got " + fmt(v));
}
void check_nonnegative(const std::string& field, double v) {
  check_finite(field, v);
  if (v < 0) throw Error(field, "must be >= 0, got " + fmt(v));
}

}  // namespace rcnav
