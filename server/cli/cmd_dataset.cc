// `rcnav dataset import FILE`: a user's dataset file into a data directory, as POST /v1/datasets
// does (rcnav/server/dataset_import.h).
#include <cstdio>
#include <string>

#include "command.h"
#include "rcnav/core/error.h"
#include "rcnav/server/dataset_import.h"
#include "rcnav/server/task_datasets.h"

namespace {

const char* kUsage =
    "usage: rcnav dataset import FILE [--data-dir DIR] [--format csv|npy|npz] [--columns A,B,...]\n"
    "                              [--inputs A,...] [--outputs B,...] [--sequence C] [--name LABEL]\n"
    "       rcnav dataset task NAME [--length N] [--seed S] [--sample-every K] [--transient T] [--order N]\n"
    "                              [--max-delay K] [--period P] [--data-dir DIR]\n\n"
    "task: generates a standard task (mackey_glass, lorenz63, narma, memory_capacity, sine) from its seed\n"
    "and stores it as POST /v1/datasets/tasks does (rcnav/server/task_datasets.h: columns, roles, the\n"
    "task's usual metrics, which evaluate and dream then report).\n\n"
    "import: "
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

// `rcnav dataset task NAME ...`: the spec from the flags
int run_task(rcnav::cli::Args& args, const std::string& dir) {
  using namespace rcnav;
  Json spec = Json::object();
  for (const char* f : {"length", "seed", "sample-every", "transient", "order", "max-delay"})
    if (args.has(f)) {
      std::string key = f;
      for (char& c : key) c = c == '-' ? '_' : c;
      spec[key] = args.integer(f, 0);
    }
  if (args.has("period")) spec["period"] = args.number("period", 0);
  args.finish();
  const auto& pos = args.positional();
  if (pos.size() != 2) throw Error("NAME", "give one task name");
  spec["task"] = pos[1];
  server::ImportedDataset d = server::task_dataset_into(dir, spec);
  std::printf("%s %s: %lld rows, columns %zu (%s)\n", d.artifact.id.c_str(), d.created ? "generated" : "already there",
              d.artifact.meta.at("rows").get<long long>(), d.artifact.meta.at("columns").size(), pos[1].c_str());
  return 0;
}

int run_dataset(rcnav::cli::Args& args) {
  using namespace rcnav;
  if (!args.positional().empty() && args.positional()[0] == "task") return run_task(args, args.str("data-dir", "rcnav-data"));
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
  const std::string bytes = server::read_file_capped(pos[1], static_cast<std::size_t>(max_bytes), pos[1]);
  data::TableReadOptions caps;
  caps.max_values = static_cast<std::size_t>(max_bytes / 2);
  server::ImportedDataset d = server::import_dataset_into(dir, bytes, o, caps);
  const Json& m = d.artifact.meta;
  std::string cols;
  for (const auto& c : m.at("columns")) cols += (cols.empty() ? "" : ", ") + c.get<std::string>();
  std::printf("%s %s: %lld rows, columns %s\n", d.artifact.id.c_str(), d.created ? "imported" : "already there",
              m.at("rows").get<long long>(), cols.c_str());
  return 0;
}

}  // namespace

RCNAV_COMMAND(dataset, "import a dataset file (CSV, .npy, .npz) or generate a standard task into a data directory", kUsage,
              run_dataset);
