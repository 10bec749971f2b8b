// A user's dataset as named numeric columns (table.h): CSV / .npy / .npz bytes in, the stored
// .npz out and back.
#include "rcnav/data/table.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>

#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/core/npy.h"
#include "rcnav/core/text.h"

namespace rcnav::data {

int Table::find(std::string_view name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

TableFormat parse_table_format(const std::string& name, const std::string& field) {
  if (name == "csv") return TableFormat::kCsv;
  if (name == "npy") return TableFormat::kNpy;
  if (name == "npz") return TableFormat::kNpz;
  throw Error(field, "must be 'csv', 'npy' or 'npz', got '" + printable(name, 40) + "'");
}

const char* table_format_name(TableFormat f) {
  switch (f) {
    case TableFormat::kCsv: return "csv";
    case TableFormat::kNpy: return "npy";
    case TableFormat::kNpz: return "npz";
  }
  return "?";
}

TableFormat sniff_table_format(std::string_view b) {
  if (b.size() >= 6 && b.substr(0, 6) == std::string_view("\x93NUMPY", 6)) return TableFormat::kNpy;
  if (b.size() >= 4 && b.substr(0, 4) == std::string_view("PK\x03\x04", 4)) return TableFormat::kNpz;
  return TableFormat::kCsv;
}

namespace {

void check_shape(std::size_t rows, std::size_t cols, const TableReadOptions& o) {
  if (rows == 0) throw Error("body", "the dataset has no rows");
  if (cols == 0) throw Error("body", "the dataset has no columns");
  if (rows > o.max_rows)
    throw Error(ErrorCode::kLimit, "body", std::to_string(rows) + " rows, over the limit of " + std::to_string(o.max_rows));
  if (cols > o.max_columns)
    throw Error(ErrorCode::kLimit, "body",
                std::to_string(cols) + " columns, over the limit of " + std::to_string(o.max_columns));
  if (rows > o.max_values / cols)
    throw Error(ErrorCode::kLimit, "body",
                std::to_string(rows) + " x " + std::to_string(cols) + " values, over the limit of " +
                    std::to_string(o.max_values));
}

void check_names(const std::vector<std::string>& names) {
  std::set<std::string> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) throw Error("body", "column " + std::to_string(i) + " has no name");
    if (!is_valid_utf8(names[i]) || printable(names[i], 1000) != names[i])
      throw Error("body", "the name of column " + std::to_string(i) + " ('" + printable(names[i], 60) +
                              "') is not printable UTF-8 text");
    if (names[i].size() > 200) throw Error("body", "the name of column " + std::to_string(i) + " is over 200 bytes");
    if (!seen.insert(names[i]).second) throw Error("body", "column name '" + printable(names[i], 60) + "' appears twice");
  }
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// one CSV line split at commas: the fields and the byte offset where each starts; false (and
// the fields so far) when the line has more than max_fields fields
bool split_line(std::string_view line, std::size_t offset, std::size_t max_fields, std::vector<std::string_view>& fields,
                std::vector<std::size_t>& starts) {
  fields.clear();
  starts.clear();
  std::size_t p = 0;
  while (true) {
    if (fields.size() == max_fields) return false;
    std::size_t q = line.find(',', p);
    if (q == std::string_view::npos) q = line.size();
    fields.push_back(line.substr(p, q - p));
    starts.push_back(offset + p);
    if (q == line.size()) return true;
    p = q + 1;
  }
}

Table parse_csv(std::string_view b, const TableReadOptions& o) {
  Table t;
  t.source = "csv";
  std::vector<std::string_view> fields;
  std::vector<std::size_t> starts;
  std::size_t pos = 0, line_no = 0;
  if (b.size() >= 3 && b.substr(0, 3) == "\xEF\xBB\xBF") pos = 3;  // a UTF-8 byte-order mark
  while (pos < b.size()) {
    std::size_t end = b.find('\n', pos);
    if (end == std::string_view::npos) end = b.size();
    std::string_view line = b.substr(pos, end - pos);
    const std::size_t line_start = pos;
    pos = end + 1;
    ++line_no;
    if (trim(line).empty()) continue;  // blank lines (the last one, mostly)
    const std::string at = "line " + std::to_string(line_no) + " (byte " + std::to_string(line_start) + ")";
    const bool header = t.columns.empty();
    // a header up to the column cap, a row up to the header's width (plus one, to report it)
    if (!split_line(line, line_start, header ? o.max_columns : t.cols() + 1, fields, starts)) {
      if (header)
        throw Error(ErrorCode::kLimit, "body", "the header has more than " + std::to_string(o.max_columns) + " columns, the limit");
    }
    if (header) {
      for (std::string_view f : fields) {
        f = trim(f);
        if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
        t.columns.emplace_back(f);
      }
      try {
        check_names(t.columns);
      } catch (const Error& e) {
        throw Error("body", "the header, " + at + ": " + e.message());
      }
      check_shape(1, t.columns.size(), o);
      for (const std::string& c : t.columns) {
        double v = 0;
        auto r = std::from_chars(c.data(), c.data() + c.size(), v);
        if (r.ec == std::errc() && r.ptr == c.data() + c.size())
          throw Error("body", "the first line must be a header of column names, " + at + " starts with the number " + printable(c, 40));
      }
      continue;
    }
    if (fields.size() != t.columns.size())
      throw Error("body", at + (fields.size() > t.cols() ? " has more values than" : " has " + std::to_string(fields.size()) + " values,") +
                              " the header " + std::to_string(t.columns.size()) + " columns");
    if (t.rows + 1 > o.max_rows) check_shape(t.rows + 1, t.columns.size(), o);
    for (std::size_t c = 0; c < fields.size(); ++c) {
      std::string_view f = trim(fields[c]);
      double v = 0;
      auto r = std::from_chars(f.data(), f.data() + f.size(), v);
      const bool ok = !f.empty() && r.ec == std::errc() && r.ptr == f.data() + f.size() && std::isfinite(v);
      if (!ok) {  // the message only on error: building it for every value cost much of the parse
        const std::string where = at + ", column '" + printable(t.columns[c], 60) + "' (byte " + std::to_string(starts[c]) + ")";
        if (f.empty()) throw Error("body", where + " is empty");
        if (r.ec == std::errc::result_out_of_range) throw Error("body", where + ": " + printable(f, 40) + " is out of range");
        if (r.ec != std::errc() || r.ptr != f.data() + f.size()) throw Error("body", where + ": '" + printable(f, 40) + "' is not a number");
        throw Error("body", where + ": " + printable(f, 40) + " is not finite");
      }
      t.values.push_back(v);
    }
    ++t.rows;
    check_shape(t.rows, t.columns.size(), o);
  }
  if (t.columns.empty()) throw Error("body", "the file is empty: a CSV needs a header row and at least one row of values");
  check_shape(t.rows, t.columns.size(), o);
  return t;
}

// the values of one array as doubles, checked finite; `what` names it in errors
std::vector<double> finite_values(const NpyArray& a, const std::string& what, std::size_t cols) {
  std::vector<double> v = a.to_doubles();
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw Error("body", what + ": row " + std::to_string(i / cols) + ", column " + std::to_string(i % cols) +
                              " is not finite (" + std::to_string(v[i]) + ")");
  return v;
}

// a 1-D or 2-D array as columns appended to t (names: the given ones, or base / base_j)
void add_array(Table& t, const NpyArray& a, const std::vector<std::string>& names, const std::string& base,
               const std::string& what, const TableReadOptions& o) {
  if (a.shape.empty() || a.shape.size() > 2)
    throw Error("body", what + " has " + std::to_string(a.shape.size()) + " dimensions; a column needs 1 (T,) or 2 (T, k)");
  const std::size_t rows = a.shape[0], cols = a.shape.size() == 2 ? a.shape[1] : 1;
  check_shape(rows, t.cols() + cols, o);
  if (!t.columns.empty() && rows != t.rows)
    throw Error("body", what + " has " + std::to_string(rows) + " rows, the arrays before it " + std::to_string(t.rows));
  std::vector<std::string> cn = names;
  if (cn.empty()) {
    if (cols == 1) cn.push_back(base);
    else for (std::size_t j = 0; j < cols; ++j) cn.push_back(base + "_" + std::to_string(j));
  }
  if (cn.size() != cols)
    throw Error("columns", std::to_string(cn.size()) + " names for the " + std::to_string(cols) + " columns of " + what);
  std::vector<double> v = finite_values(a, what, cols);
  // interleave into the row-major table
  const std::size_t old = t.cols(), width = old + cols;
  std::vector<double> out(rows * width);
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < old; ++c) out[r * width + c] = t.values[r * old + c];
    for (std::size_t c = 0; c < cols; ++c) out[r * width + old + c] = v[r * cols + c];
  }
  t.values.swap(out);
  t.rows = rows;
  for (auto& n : cn) t.columns.push_back(std::move(n));
  check_names(t.columns);
}

Table parse_npy_table(std::string_view b, const TableReadOptions& o) {
  Table t;
  t.source = "npy";
  NpyArray a = parse_npy(std::string(b), "body");
  if (a.shape.size() == 1 || a.shape.size() == 2) check_shape(a.shape[0], a.shape.size() == 2 ? a.shape[1] : 1, o);
  std::vector<std::string> names = o.columns;
  if (names.empty() && a.shape.size() == 1) names.push_back("value");
  if (names.empty() && a.shape.size() == 2)
    for (std::size_t j = 0; j < a.shape[1]; ++j) names.push_back("c" + std::to_string(j));
  add_array(t, a, names, "value", "the array", o);
  return t;
}

Table parse_npz_table(std::string_view b, const TableReadOptions& o) {
  Table t;
  t.source = "npz";
  const std::size_t cap = o.max_values * 8 + 1024;  // the values and room for a .npy header
  std::map<std::string, NpyArray> members = parse_npz(std::string(b), "body", cap, cap + (1u << 20));
  // the shapes first (rows agree, columns within the cap), then one pass that fills the table
  std::vector<std::pair<std::string, const NpyArray*>> arrays;
  std::size_t cols = 0;
  for (const auto& [name, a] : members) {
    if (name == "meta" && a.dtype == DType::kU8 && a.shape.size() == 1) continue;
    const std::string what = "member '" + printable(name, 60) + "'";
    if (a.shape.empty() || a.shape.size() > 2)
      throw Error("body", what + " has " + std::to_string(a.shape.size()) + " dimensions; a column needs 1 (T,) or 2 (T, k)");
    if (!arrays.empty() && a.shape[0] != arrays.front().second->shape[0])
      throw Error("body", what + " has " + std::to_string(a.shape[0]) + " rows, the arrays before it " +
                              std::to_string(arrays.front().second->shape[0]));
    cols += a.shape.size() == 2 ? a.shape[1] : 1;
    check_shape(a.shape[0], cols, o);
    arrays.emplace_back(name, &a);
  }
  if (arrays.empty()) throw Error("body", "the .npz holds no array of values");
  t.rows = arrays.front().second->shape[0];
  t.values.resize(t.rows * cols);
  std::size_t at = 0;
  for (const auto& [name, a] : arrays) {
    const std::size_t k = a->shape.size() == 2 ? a->shape[1] : 1;
    const std::vector<double> v = finite_values(*a, "member '" + printable(name, 60) + "'", k);
    for (std::size_t r = 0; r < t.rows; ++r)
      for (std::size_t c = 0; c < k; ++c) t.values[r * cols + at + c] = v[r * k + c];
    if (k == 1) t.columns.push_back(name);
    else for (std::size_t j = 0; j < k; ++j) t.columns.push_back(name + "_" + std::to_string(j));
    at += k;
  }
  check_names(t.columns);
  return t;
}

constexpr const char* kTableFormat = "rcnav.table";

}  // namespace

Table parse_table(std::string_view bytes, TableFormat format, const TableReadOptions& options) {
  switch (format) {
    case TableFormat::kCsv: return parse_csv(bytes, options);
    case TableFormat::kNpy: return parse_npy_table(bytes, options);
    case TableFormat::kNpz: return parse_npz_table(bytes, options);
  }
  throw Error("format", "unknown table format");
}

void write_table(const Table& t, const std::string& path) {
  Json meta = {{"format", kTableFormat}, {"version", 1}, {"columns", t.columns}, {"rows", t.rows}, {"source", t.source}};
  const std::string m = dump_json(meta);
  std::map<std::string, NpyArray> arrays;
  arrays["values"] = NpyArray::from(t.values.data(), {t.rows, t.cols()});
  arrays["meta"] = NpyArray::from(reinterpret_cast<const std::uint8_t*>(m.data()), {m.size()});
  write_npz(path, arrays);
}

namespace {

Json table_meta(const std::map<std::string, NpyArray>& z, const std::string& path) {
  auto it = z.find("meta");
  if (it == z.end() || it->second.dtype != DType::kU8) return Json();
  const std::string text(it->second.data.begin(), it->second.data.end());
  try {
    Json j = Json::parse(text);
    return j.is_object() && j.value("format", "") == kTableFormat ? j : Json();
  } catch (const std::exception&) {
    return Json();
  }
}

}  // namespace

bool is_table_file(const std::string& path) {
  try {
    return !table_meta(read_npz(path), path).is_null();
  } catch (const Error&) {
    return false;
  }
}

Table read_table(const std::string& path) {
  std::map<std::string, NpyArray> z = read_npz(path);
  Json meta = table_meta(z, path);
  if (meta.is_null()) throw Error(path, "not an rcnav table (its meta does not say \"rcnav.table\")");
  auto v = z.find("values");
  if (v == z.end() || v->second.shape.size() != 2) throw Error(path, "an rcnav table needs a 2-D 'values' array");
  Table t;
  t.columns = meta.at("columns").get<std::vector<std::string>>();
  t.source = meta.value("source", "");
  t.rows = v->second.shape[0];
  if (v->second.shape[1] != t.columns.size()) throw Error(path, "'values' has a column count other than the meta's names");
  t.values = v->second.to_doubles();
  return t;
}

ChannelMatrix table_columns(const Table& t, const std::vector<std::string>& names, std::size_t begin, std::size_t end,
                            const std::string& field) {
  if (begin > end || end > t.rows) throw Error(field, "rows [" + std::to_string(begin) + ", " + std::to_string(end) + ") outside the table's " + std::to_string(t.rows));
  std::vector<int> idx;
  for (std::size_t i = 0; i < names.size(); ++i) {
    int c = t.find(names[i]);
    if (c < 0) {
      std::string list;
      for (std::size_t k = 0; k < t.columns.size() && k < 40; ++k) list += (k ? ", " : "") + t.columns[k];
      if (t.columns.size() > 40) list += ", ...";
      throw Error(field + "[" + std::to_string(i) + "]",
                  "the dataset has no column '" + printable(names[i], 60) + "' (its columns: " + list + ")");
    }
    idx.push_back(c);
  }
  ChannelMatrix m;
  m.rows = end - begin;
  m.cols = names.size();
  m.column_names = names;
  m.data.resize(m.rows * m.cols);
  for (std::size_t r = 0; r < m.rows; ++r)
    for (std::size_t c = 0; c < m.cols; ++c) m.data[r * m.cols + c] = t.values[(begin + r) * t.cols() + static_cast<std::size_t>(idx[c])];
  return m;
}

}  // namespace rcnav::data
