// rcnav/server/dataset_import.h — a user's dataset file imported into the store (POST
// /v1/datasets and `rcnav dataset import`): parsed as a table (rcnav/data/table.h), its column
// roles checked, stored content-addressed as datasets/<id>.npz.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rcnav/data/table.h"
#include "rcnav/server/store.h"

namespace rcnav::server {

// sequences a table may hold (a new one wherever its sequence column changes value)
inline constexpr std::size_t kMaxSequences = 100000;

struct DatasetImport {
  std::optional<data::TableFormat> format;  // sniffed from the first bytes when absent
  std::vector<std::string> columns;         // names of a .npy's columns
  std::vector<std::string> inputs, outputs;  // column roles, the train job's defaults (optional)
  std::string sequence;                     // a column of sequence / episode ids (optional)
  std::string name;                         // a label for lists (optional)
};

struct ImportedDataset {
  ArtifactRecord artifact;
  bool created = false;  // false: the same content (and roles) was there already, under this id
};

// The id is "ds_" + the first 16 hex digits of the SHA-256 of the stored table (its values and
// its meta: columns, roles, name), so the same upload gives the same id. Errors name the query
// field ("inputs[1]", "sequence", "format") or "body" (table.h) with the line, column or byte.
ImportedDataset import_dataset(Store& store, std::string_view bytes, const DatasetImport& options,
                               const data::TableReadOptions& caps);

// The meta of a table with the roles of `o` (kind "table", columns, rows, roles, name), and a
// table stored content-addressed under that meta (`unhashed` entries are added to the stored meta
// without entering the id); what import_dataset and the task datasets share.
Json table_meta(const data::Table& t, const DatasetImport& o);
ImportedDataset store_table(Store& store, const data::Table& t, Json meta, const Json& unhashed = Json::object());

// Deletes a dataset's row and file, never while store_table stores the same id; false if unknown
bool delete_dataset(Store& store, const std::string& id);

// The same into the data directory `data_dir` (the CLI): takes the directory's lock, so it fails
// with Error(kIo, "data_dir", "... in use by another rcnav serve ...") while a server runs on it.
ImportedDataset import_dataset_into(const std::string& data_dir, std::string_view bytes, const DatasetImport& options,
                                    const data::TableReadOptions& caps);

// The bytes of a file of at most max_bytes (read in pieces, so a pipe is capped too);
// Error(kNotFound / kLimit, field, ...) naming `field` when it cannot be opened or is larger
std::string read_file_capped(const std::string& path, std::size_t max_bytes, const std::string& field);

// "a,b,c" -> {"a", "b", "c"} (empty -> {})
std::vector<std::string> split_names(const std::string& list);

}  // namespace rcnav::server
