// dataset_io.cc — CSV / npy-directory / npz export and import of data::Dataset.
#include "rcnav/data/dataset_io.h"

#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <cerrno>
#include <fstream>
#include <map>
#include <sstream>

#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/core/npy.h"
#include "rcnav/core/file_io.h"

namespace rcnav::data {

namespace fs = std::filesystem;

DatasetFormat parse_dataset_format(const std::string& name, const std::string& field) {
  if (name == "csv") return DatasetFormat::kCsv;
  if (name == "npy") return DatasetFormat::kNpy;
  if (name == "npz") return DatasetFormat::kNpz;
  throw Error(field, "unknown dataset format '" + name + "' (expected csv, npy or npz)");
}

const char* dataset_format_name(DatasetFormat f) {
  switch (f) {
    case DatasetFormat::kCsv: return "csv";
    case DatasetFormat::kNpy: return "npy";
    case DatasetFormat::kNpz: return "npz";
  }
  return "?";
}

namespace {

template <class V>
void check_len(const V& v, std::size_t want, const char* name) {
  if (v.size() != want)
    throw Error(std::string("dataset.") + name,
                "has " + std::to_string(v.size()) + " values, expected " + std::to_string(want));
}

Json meta_json(const Dataset& ds) {
  return Json{{"format", "rcnav.dataset"}, {"version", 1},
              {"environment", ds.environment}, {"seed", ds.seed},
              {"robot", ds.robot}, {"sample_period", ds.sample_period},
              {"steps", ds.steps()}};
}

std::map<std::string, NpyArray> to_arrays(const Dataset& ds) {
  const std::size_t t = ds.steps();
  const std::size_t s = kSensors;
  std::map<std::string, NpyArray> a;
  a["distance"] = NpyArray::from(ds.distance.data(), {t, s});
  a["colour"] = NpyArray::from(ds.colour.data(), {t, s});
  a["contact"] = NpyArray::from(ds.contact.data(), {t, s});
  a["actuator"] = NpyArray::from(ds.actuator.data(), {t});
  a["x"] = NpyArray::from(ds.x.data(), {t});
  a["y"] = NpyArray::from(ds.y.data(), {t});
  a["heading"] = NpyArray::from(ds.heading.data(), {t});
  a["location"] = NpyArray::from(ds.location.data(), {t});
  a["target"] = NpyArray::from(ds.target.data(), {t});
  a["episode"] = NpyArray::from(ds.episode.data(), {t});
  return a;
}

// appends v with 17 significant digits (reads back to exactly v)
void put_double(std::string& out, double v) {
  char buf[32];
  int n = std::snprintf(buf, sizeof buf, "%.17g", v);
  out.append(buf, static_cast<std::size_t>(n));
}
void put_int(std::string& out, long long v) {
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void write_csv(const Dataset& ds, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(ErrorCode::kIo, path, "cannot open file for writing");
  std::string line = "step,episode,location,target,x,y,heading,actuator";
  for (const char* g : {"distance", "colour", "contact"})
    for (int j = 0; j < kSensors; ++j) {
      line += ',';
      line += g;
      line += '_';
      line += std::to_string(j);
    }
  line += "\n";
  out << line;
  const std::size_t t = ds.steps();
  for (std::size_t i = 0; i < t; ++i) {
    line.clear();
    put_int(line, static_cast<long long>(i));
    for (std::int32_t v : {ds.episode[i], ds.location[i], ds.target[i]}) {
      line += ',';
      put_int(line, v);
    }
    for (double v : {ds.x[i], ds.y[i], ds.heading[i], ds.actuator[i]}) {
      line += ',';
      put_double(line, v);
    }
    for (const std::vector<double>* g : {&ds.distance, &ds.colour, &ds.contact})
      for (int j = 0; j < kSensors; ++j) {
        line += ',';
        put_double(line, (*g)[i * kSensors + j]);
      }
    line += '\n';
    out.write(line.data(), static_cast<std::streamsize>(line.size()));
  }
  out.close();  // the last buffered bytes are written here: a full disk can show only now
  if (!out) throw_write_error(path, errno);
}

// copies array `name` into out, checking dtype and shape
template <class T>
void take(const std::map<std::string, NpyArray>& arrays, const std::string& name, std::size_t rows,
          std::size_t cols, const std::string& where, std::vector<T>& out) {
  auto it = arrays.find(name);
  if (it == arrays.end()) throw Error(ErrorCode::kInvalidArgument, where, "missing channel '" + name + "'");
  const NpyArray& a = it->second;
  std::vector<std::size_t> want = cols == 0 ? std::vector<std::size_t>{rows}
                                            : std::vector<std::size_t>{rows, cols};
  if (a.shape != want) {
    std::string got;
    for (std::size_t d : a.shape) got += (got.empty() ? "" : ", ") + std::to_string(d);
    std::string exp;
    for (std::size_t d : want) exp += (exp.empty() ? "" : ", ") + std::to_string(d);
    throw Error(where, "channel '" + name + "' has shape (" + got + "), expected (" + exp + ")");
  }
  if (a.dtype != dtype_of<T>())
    throw Error(where, "channel '" + name + "' has dtype " + dtype_descr(a.dtype) + ", expected " +
                           dtype_descr(dtype_of<T>()));
  out.resize(a.size());
  if (!out.empty()) std::memcpy(out.data(), a.data.data(), out.size() * sizeof(T));
}

Dataset from_arrays(const std::map<std::string, NpyArray>& arrays, const Json& meta_j,
                    const std::string& where) {
  Dataset ds;
  std::size_t t = 0;
  {
    JsonReader r(meta_j, where + ":meta");
    std::string format = r.required<std::string>("format");
    if (format != "rcnav.dataset") throw Error(r.field("format"), "not an rcnav dataset");
    int version = r.required<int>("version");
    if (version != 1) throw Error(r.field("version"), "unsupported version " + std::to_string(version));
    ds.environment = r.required<std::string>("environment");
    ds.seed = r.required<std::uint64_t>("seed");
    ds.robot = r.required<int>("robot");
    ds.sample_period = r.required<double>("sample_period");
    t = r.required<std::uint64_t>("steps");
    r.finish();
  }
  const std::size_t s = kSensors;
  take(arrays, "distance", t, s, where, ds.distance);
  take(arrays, "colour", t, s, where, ds.colour);
  take(arrays, "contact", t, s, where, ds.contact);
  take(arrays, "actuator", t, 0, where, ds.actuator);
  take(arrays, "x", t, 0, where, ds.x);
  take(arrays, "y", t, 0, where, ds.y);
  take(arrays, "heading", t, 0, where, ds.heading);
  take(arrays, "location", t, 0, where, ds.location);
  take(arrays, "target", t, 0, where, ds.target);
  take(arrays, "episode", t, 0, where, ds.episode);
  return ds;
}

}  // namespace

void validate_dataset(const Dataset& ds) {
  const std::size_t t = ds.steps();
  check_len(ds.distance, t * kSensors, "distance");
  check_len(ds.colour, t * kSensors, "colour");
  check_len(ds.contact, t * kSensors, "contact");
  check_len(ds.actuator, t, "actuator");
  check_len(ds.y, t, "y");
  check_len(ds.heading, t, "heading");
  check_len(ds.location, t, "location");
  check_len(ds.target, t, "target");
  check_len(ds.episode, t, "episode");
}

void write_dataset(const Dataset& ds, const std::string& path, DatasetFormat format) {
  validate_dataset(ds);
  switch (format) {
    case DatasetFormat::kCsv:
      write_csv(ds, path);
      return;
    case DatasetFormat::kNpz: {
      auto arrays = to_arrays(ds);
      std::string meta = meta_json(ds).dump();
      arrays["meta"] = NpyArray::from(reinterpret_cast<const std::uint8_t*>(meta.data()), {meta.size()});
      write_npz(path, arrays);
      return;
    }
    case DatasetFormat::kNpy: {
      std::error_code ec;
      fs::create_directories(path, ec);
      if (ec || !fs::is_directory(path, ec))
        throw Error(ErrorCode::kIo, path, "cannot create directory: " + ec.message());
      for (const auto& [name, a] : to_arrays(ds)) write_npy((fs::path(path) / (name + ".npy")).string(), a);
      std::string meta_path = (fs::path(path) / "meta.json").string();
      write_file(meta_path, meta_json(ds).dump(2) + "\n", meta_path);
      return;
    }
  }
}

void write_dataset(const Dataset& ds, const std::string& path, const std::string& format) {
  write_dataset(ds, path, parse_dataset_format(format));
}

Dataset read_dataset(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::map<std::string, NpyArray> arrays;
    for (const char* name : {"distance", "colour", "contact", "actuator", "x", "y", "heading",
                             "location", "target", "episode"}) {
      fs::path p = fs::path(path) / (std::string(name) + ".npy");
      if (!fs::exists(p, ec)) throw Error(ErrorCode::kNotFound, p.string(), "missing channel file");
      arrays[name] = read_npy(p.string());
    }
    std::string meta_path = (fs::path(path) / "meta.json").string();
    return from_arrays(arrays, read_json_file(meta_path), meta_path);
  }
  if (!fs::exists(path, ec)) throw Error(ErrorCode::kNotFound, path, "no such dataset file or directory");
  auto arrays = read_npz(path);
  auto it = arrays.find("meta");
  if (it == arrays.end()) throw Error(path, "missing 'meta' array (not an rcnav dataset)");
  if (it->second.dtype != DType::kU8 || it->second.shape.size() != 1)
    throw Error(path, "'meta' must be a 1-D uint8 array of JSON text");
  std::string meta(it->second.data.begin(), it->second.data.end());
  return from_arrays(arrays, parse_json(meta, path + ":meta"), path);
}

}  // namespace rcnav::data
