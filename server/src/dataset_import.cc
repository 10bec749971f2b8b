// Importing a user's dataset file into the store (dataset_import.h).
#include <cmath>
#include "rcnav/server/dataset_import.h"

#include <openssl/evp.h>

#include <cstdio>
#include <fstream>
#include <mutex>

#include "rcnav/core/error.h"
#include "rcnav/core/text.h"
#include "service_impl.h"

namespace rcnav::server {

std::vector<std::string> split_names(const std::string& list) {
  std::vector<std::string> out;
  std::size_t p = 0;
  while (p <= list.size() && !list.empty()) {
    std::size_t q = list.find(',', p);
    if (q == std::string::npos) q = list.size();
    out.push_back(list.substr(p, q - p));
    p = q + 1;
  }
  return out;
}

std::string read_file_capped(const std::string& path, std::size_t max_bytes, const std::string& field) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kNotFound, field, "cannot open " + path);
  std::string bytes;
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    bytes.append(buf, static_cast<std::size_t>(in.gcount()));
    if (bytes.size() > max_bytes)
      throw Error(ErrorCode::kLimit, field, path + " is over the dataset limit of " + std::to_string(max_bytes) + " bytes");
  }
  return bytes;
}

namespace {

std::string sha256_hex(const std::string& meta, const std::vector<double>& values) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  const bool ok = ctx != nullptr && EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr) == 1 &&
                  EVP_DigestUpdate(ctx, meta.data(), meta.size()) == 1 &&
                  EVP_DigestUpdate(ctx, values.data(), values.size() * sizeof(double)) == 1 &&
                  EVP_DigestFinal_ex(ctx, md, &len) == 1;
  EVP_MD_CTX_free(ctx);
  if (!ok) throw Error(ErrorCode::kIo, "sha256", "hashing the dataset failed");
  std::string hex;
  char b[3];
  for (unsigned int i = 0; i < len; ++i) {
    std::snprintf(b, sizeof b, "%02x", md[i]);
    hex += b;
  }
  return hex;
}

void check_roles(const data::Table& t, const std::vector<std::string>& names, const std::string& field) {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (t.find(names[i]) < 0) {
      // the same message as a train job naming a missing column
      try {
        data::table_columns(t, {names[i]}, 0, 0, field);
      } catch (const Error& e) {
        throw Error(field + "[" + std::to_string(i) + "]", e.message());
      }
    }
}

// one import at a time: the parse holds the file's values in memory
std::mutex g_import_mu;
// one store of a table at a time: two of the same content must not race for one id
std::mutex g_store_mu;

}  // namespace

ImportedDataset import_dataset(Store& store, std::string_view bytes, const DatasetImport& o,
                               const data::TableReadOptions& caps) {
  std::lock_guard<std::mutex> lock(g_import_mu);
  const data::TableFormat format = o.format ? *o.format : data::sniff_table_format(bytes);
  data::TableReadOptions ro = caps;
  ro.columns = o.columns;
  if (!o.columns.empty() && format != data::TableFormat::kNpy)
    throw Error("columns", "names the columns of a .npy only (a CSV has a header, an .npz its member names)");
  data::Table t = data::parse_table(bytes, format, ro);
  check_roles(t, o.inputs, "inputs");
  check_roles(t, o.outputs, "outputs");
  if (!o.sequence.empty()) {
    check_roles(t, {o.sequence}, "sequence");
    for (const auto* list : {&o.inputs, &o.outputs})
      for (const auto& n : *list)
        if (n == o.sequence) throw Error("sequence", "column '" + printable(n, 60) + "' cannot be both the sequence id and an input or output");
  }
  if (o.name.size() > 200) throw Error("name", "is over 200 bytes");
  return store_table(store, t, table_meta(t, o), {{"bytes", bytes.size()}});
}

Json table_meta(const data::Table& t, const DatasetImport& o) {
  Json meta = {{"kind", "table"},
          {"columns", t.columns},
          {"rows", t.rows},
          {"steps", t.rows},  // what the model jobs read as the row count
          {"environment", ""},
          {"source", t.source},
          {"inputs", o.inputs},
          {"outputs", o.outputs},
          {"sequence", o.sequence.empty() ? Json() : Json(o.sequence)},
          {"name", printable(o.name, 200)}};
  if (!o.sequence.empty()) {
    // the first row of every sequence: a new one starts where the id column changes value
    const int col = t.find(o.sequence);
    std::vector<std::int64_t> starts;
    for (std::size_t r = 0; r < t.rows; ++r) {
      const double v = t.values[r * t.cols() + static_cast<std::size_t>(col)];
      if (std::isnan(v))
        throw Error("sequence", "column '" + printable(o.sequence, 60) + "' row " + std::to_string(r) + " is not a number (a sequence id must be)");
      if (r == 0 || !(v == t.values[(r - 1) * t.cols() + static_cast<std::size_t>(col)])) {
        if (starts.size() == kMaxSequences)
          throw Error(ErrorCode::kLimit, "sequence",
                      "column '" + printable(o.sequence, 60) + "' starts more than " + std::to_string(kMaxSequences) +
                          " sequences (a new one wherever its value changes)");
        starts.push_back(static_cast<std::int64_t>(r));
      }
    }
    meta["sequence_starts"] = starts;
  }
  return meta;
}

ImportedDataset store_table(Store& store, const data::Table& t, Json meta, const Json& unhashed) {
  const std::string hash = sha256_hex(dump_json(meta), t.values);
  meta["sha256"] = hash;
  for (const auto& [k, v] : unhashed.items()) meta[k] = v;
  const std::string id = "ds_" + hash.substr(0, 16);
  std::lock_guard<std::mutex> lock(g_store_mu);
  if (auto existing = store.get_artifact("datasets", id)) return {*existing, false};
  store.write_file(store.dataset_path(id), [&](const std::string& tmp) { data::write_table(t, tmp); });
  ArtifactRecord rec{id, "", now_seconds(), meta};
  store.insert_artifact("datasets", rec);
  return {rec, true};
}

bool delete_dataset(Store& store, const std::string& id) {
  std::lock_guard<std::mutex> lock(g_store_mu);  // not while the same content is being stored again
  return store.delete_artifact("datasets", id);
}

ImportedDataset import_dataset_into(const std::string& data_dir, std::string_view bytes, const DatasetImport& options,
                                    const data::TableReadOptions& caps) {
  DataDirLock lock(data_dir);
  Store store(data_dir);
  return import_dataset(store, bytes, options, caps);
}

}  // namespace rcnav::server
