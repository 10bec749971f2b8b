// `rcnav dataset import FILE`: a user's dataset file into a data directory, as POST /v1/datasets
// does (rcnav/server/dataset_import.h).
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "command.h"
#include "rcnav/core/error.h"
#include "rcnav/server/dataset_import.h"

namespace {

const char* kUsage =
    "usage: rcnav dataset import FILE [--data-dir DIR] [--format csv|npy|npz] [--columns A,B,...]\n"
    "                              [--inputs A,...] [--outputs B,...] [--sequence C] [--name LABEL]\n\n"
    "Imports FILE (CSV with a header row, .npy, .npz) into DIR's store as POST /v1/datasets does: the same\n"
    "table of named columns, the same content-addressed id (ds_ + 16 hex digits of its SHA-256), listed by\n"
    "GET /v1/datasets of a server on DIR and usable by its train / evaluate / dream jobs. A running\n"
    "`rcnav serve` holds DIR: stop it, or POST the file to it instead.\n\n"
    "  --data-dir DIR   the server's data directory (default rcnav-data, as `rcnav serve`)\n"
    "  --format F       csv | npy | npz (default: from the first bytes)\n"
    "  --columns LIST   names of a .npy's columns (default c0, c1, ...; a 1-D array: value)\n"
    "  --inputs LIST    input columns, the train job's default\n"
    "  --outputs LIST   output columns, the train job's default\n"
    "  --sequence C     a column of sequence / episode ids\n"
    "  --name LABEL     a label for lists\n"
    "  --max-bytes N    largest file (default 268435456, as --max-dataset-bytes)\n"
    "Prints the dataset's id, rows and columns, and whether it was new.";

int run_dataset(rcnav::cli::Args& args) {
  using namespace rcnav;
  server::DatasetImport o;
  const std::string dir = args.str("data-dir", "rcnav-data");
  const std::string format = args.str("format", "");
  o.columns = server::split_names(args.str("columns", ""));
  o.inputs = server::split_names(args.str("inputs", ""));
  o.outputs = server::split_names(args.str("outputs", ""));
  o.sequence = args.str("sequence", "");
  o.name = args.str("name", "");
  const long long max_bytes = args.integer("max-bytes", 256ll << 20);
  args.finish();
  const auto& pos = args.positional();
  if (pos.empty() || pos[0] != "import") throw Error("command", "expected 'rcnav dataset import FILE'");
  if (pos.size() != 2) throw Error("FILE", pos.size() < 2 ? "is required" : "give one file");
  if (max_bytes < 1024) throw Error("--max-bytes", "must be >= 1024");
  if (!format.empty()) o.format = data::parse_table_format(format, "--format");
  std::ifstream in(pos[1], std::ios::binary);
  if (!in) throw Error(ErrorCode::kNotFound, pos[1], "cannot open the file");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<long long>(in.tellg());
  if (size > max_bytes)
    throw Error(ErrorCode::kLimit, pos[1], std::to_string(size) + " bytes, over --max-bytes " + std::to_string(max_bytes));
  in.seekg(0);
  std::ostringstream ss;
  ss << in.rdbuf();
  data::TableReadOptions caps;
  caps.max_values = static_cast<std::size_t>(max_bytes / 2);
  server::ImportedDataset d = server::import_dataset_into(dir, ss.str(), o, caps);
  const Json& m = d.artifact.meta;
  std::string cols;
  for (const auto& c : m.at("columns")) cols += (cols.empty() ? "" : ", ") + c.get<std::string>();
  std::printf("%s %s: %lld rows, columns %s\n", d.artifact.id.c_str(), d.created ? "imported" : "already there",
              m.at("rows").get<long long>(), cols.c_str());
  return 0;
}

}  // namespace

RCNAV_COMMAND(dataset, "import a dataset file (CSV, .npy, .npz) into a data directory", kUsage, run_dataset);
