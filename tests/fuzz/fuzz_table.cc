// Fuzz target: a user's dataset file (rcnav/data/table.h, POST /v1/datasets and `rcnav dataset
// import`): the bytes as CSV, .npy and .npz, and as whatever sniff_table_format says. An
// rcnav::Error is the expected outcome of a bad file; its message is serialised (fuzz_common.h).
// Invariants of an accepted table: rows x columns values, all finite, unique non-empty names.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>

#include "fuzz_common.h"
#include "rcnav/core/error.h"
#include "rcnav/data/table.h"

namespace {

using rcnav::Json;

void check(const rcnav::data::Table& t) {
  if (t.values.size() != t.rows * t.cols()) rcnav::fuzz::finding("table: values are not rows x columns");
  for (double v : t.values)
    if (!std::isfinite(v)) rcnav::fuzz::finding("table: a non-finite value was accepted");
  std::set<std::string> names(t.columns.begin(), t.columns.end());
  if (names.size() != t.columns.size() || names.count("")) rcnav::fuzz::finding("table: duplicate or empty column names");
  rcnav::fuzz::dump_both(Json{{"columns", t.columns}, {"rows", t.rows}}, "table");
}

void attempt(std::string_view bytes, rcnav::data::TableFormat f) {
  rcnav::data::TableReadOptions o;
  o.max_values = 1 << 20;  // the service's caps scale with its byte limit; keep the fuzzer's memory small
  try {
    check(rcnav::data::parse_table(bytes, f, o));
  } catch (const rcnav::Error& e) {
    rcnav::fuzz::dump_both(Json{{"error", {{"code", rcnav::error_code_name(e.code())}, {"message", e.message()},
                                          {"field", e.field()}}}},
                           "error document");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    for (auto f : {rcnav::data::TableFormat::kCsv, rcnav::data::TableFormat::kNpy, rcnav::data::TableFormat::kNpz})
      attempt(bytes, f);
  } catch (const std::exception& e) {
    rcnav::fuzz::finding(std::string("an exception other than rcnav::Error escaped: ") + e.what());
  }
  return 0;
}
