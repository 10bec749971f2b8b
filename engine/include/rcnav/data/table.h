// rcnav/data/table.h — a user's dataset: named numeric columns over T rows (time steps).
//
// Read from the bytes of a file a user sends:
//  * csv: a header row of column names, then one row per time step of numbers (comma-separated,
//    spaces around a value ignored, "\r\n" or "\n"; names may be double-quoted);
//  * npy: a 1-D array (one column, named by TableReadOptions::columns[0], default "value") or a
//    2-D (T, k) array (k columns, named by TableReadOptions::columns, default c0 .. c{k-1});
//  * npz: every member an array of T rows: 1-D -> one column named after the member, 2-D (T, k)
//    -> member_0 .. member_{k-1} (k = 1: the member's name); a uint8 member "meta" is skipped.
// Values of the dtypes <f4, <f8, <i4, <i8, |u1 and |b1 become doubles (others are refused, naming
// the dtype); every value must be finite.
// Errors are rcnav::Error with field "body" and a message naming the line, the column and the
// byte offset (csv) or the member, column and row (npy/npz); over a size cap, kLimit.
//
// Stored form (write_table / read_table): an .npz with `values` (T x C float64, C order) and
// `meta`, the UTF-8 bytes of {"format": "rcnav.table", "version": 1, "columns": [...],
// "rows": T, "source": "csv" | "npy" | "npz"}. In Python: z = np.load(p); z["values"],
// json.loads(bytes(z["meta"])).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "rcnav/data/preprocess.h"

namespace rcnav::data {

struct Table {
  std::vector<std::string> columns;  // unique, non-empty names
  std::size_t rows = 0;
  std::vector<double> values;        // rows x columns.size(), row-major
  std::string source;                // "csv" | "npy" | "npz"

  std::size_t cols() const { return columns.size(); }
  // index of a column, or -1
  int find(std::string_view name) const;
};

enum class TableFormat { kCsv, kNpy, kNpz };

// "csv" | "npy" | "npz" -> format; Error(field, ...) on anything else
TableFormat parse_table_format(const std::string& name, const std::string& field = "format");
const char* table_format_name(TableFormat f);
// from the first bytes: "\x93NUMPY" npy, "PK\x03\x04" npz, anything else csv
TableFormat sniff_table_format(std::string_view bytes);

struct TableReadOptions {
  std::vector<std::string> columns;    // names of a .npy's columns (see above)
  std::size_t max_rows = 10'000'000;   // kLimit above
  std::size_t max_columns = 10'000;    // kLimit above
  std::size_t max_values = 200'000'000;  // rows x columns, kLimit above (1.6 GB as doubles)
};

Table parse_table(std::string_view bytes, TableFormat format, const TableReadOptions& options = {});

void write_table(const Table& t, const std::string& path);
// the stored form above; Error naming the file when it is not one
Table read_table(const std::string& path);
// true when `path` is an .npz whose meta says "rcnav.table" (a robot dataset's says "rcnav.dataset")
bool is_table_file(const std::string& path);

// The named columns over rows [begin, end) as a ChannelMatrix; Error(field + "[i]", ...) naming a
// column the table lacks, with the table's columns in the message.
ChannelMatrix table_columns(const Table& t, const std::vector<std::string>& names, std::size_t begin, std::size_t end,
                            const std::string& field);

}  // namespace rcnav::data
