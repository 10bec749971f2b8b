// What the model jobs share: stored artifacts, channel matrices, JSON of metrics and arrays.
#include "model_data.h"

#include <algorithm>

#include "rcnav/server/job_configs.h"
#include "rcnav/data/dataset_io.h"
#include "rcnav/data/table.h"
#include "rcnav/server/dataset_import.h"
#include "rcnav/core/text.h"
#include "rcnav/sim/environment.h"

namespace rcnav::server {

ArtifactRecord need_artifact(Store& store, const std::string& table, const std::string& field, const std::string& id) {
  auto a = store.get_artifact(table, id);
  if (!a) throw Error(ErrorCode::kNotFound, field, "no " + table.substr(0, table.size() - 1) + " with id '" + id + "'");
  return *a;
}

bool is_table_dataset(const ArtifactRecord& dataset) { return dataset.meta.value("kind", "") == "table"; }

double loaded_row_bytes(const ArtifactRecord& dataset) {
  if (!is_table_dataset(dataset)) return 2 * data::kDatasetBytesPerRow;
  return 4.0 * 8.0 * static_cast<double>(dataset.meta.value("columns", Json::array()).size());
}

std::vector<std::string> table_columns_of(const ArtifactRecord& dataset, const std::vector<std::string>& names,
                                          const std::string& field) {
  const auto columns = dataset.meta.at("columns").get<std::vector<std::string>>();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (std::find(columns.begin(), columns.end(), names[i]) == columns.end()) {
      std::string list;
      for (std::size_t k = 0; k < columns.size() && k < 40; ++k) list += (k ? ", " : "") + columns[k];
      throw Error(field + "[" + std::to_string(i) + "]",
                  "dataset " + dataset.id + " has no column '" + printable(names[i], 60) + "' (its columns: " + list + ")");
    }
  return names;
}

data::ChannelMatrixOptions channel_options(const std::string& environment) {
  sim::Environment e = sim::load_environment(environment);
  data::ChannelMatrixOptions o;
  o.pose = data::PoseTransform::from_box(e.world.lo().x, e.world.hi().x, e.world.lo().y, e.world.hi().y);
  o.num_locations = 0;
  for (const auto& l : e.world.locations()) o.num_locations = std::max(o.num_locations, l.id + 1);
  o.num_targets = static_cast<int>(e.world.objects().size());
  return o;
}

std::vector<std::string> channel_columns_of(const std::vector<std::string>& channels, const std::string& environment,
                                            const std::string& field) {
  try {
    return data::channel_columns(channels, channel_options(environment));
  } catch (const Error& e) {
    std::string f = e.field();
    if (f.rfind("channels", 0) == 0) f = field + f.substr(8);
    throw Error(e.code(), f, e.message());
  }
}

Json pose_json(const data::PoseTransform& p) {
  return {{"x_min", p.x_min}, {"x_max", p.x_max}, {"y_min", p.y_min}, {"y_max", p.y_max}};
}

LoadedRows load_rows(Store& store, const std::string& dataset_id, const std::vector<std::string>& inputs,
                     const std::vector<std::string>& outputs, std::int64_t begin, std::int64_t end,
                     const std::vector<int>& broken_sensors) {
  LoadedRows l;
  const std::string path = store.dataset_path(dataset_id);
  // which kind of file it is, from its row (is_table_file would parse the whole file once more)
  if (is_table_dataset(need_artifact(store, "datasets", "dataset", dataset_id))) {
    if (!broken_sensors.empty())
      throw Error("broken_sensors", "applies to a recorded robot dataset; dataset " + dataset_id + " is a table of columns");
    const data::Table t = data::read_table(path);
    const auto b = static_cast<std::size_t>(begin), e = static_cast<std::size_t>(end);
    if (!inputs.empty()) l.u = data::table_columns(t, inputs, b, e, "inputs");
    l.y = data::table_columns(t, outputs, b, e, "outputs");
    return l;  // no environment, no pose box
  }
  l.ds = data::read_dataset(path);
  if (!broken_sensors.empty()) data::mask_sensors(l.ds, broken_sensors);
  data::ChannelMatrixOptions o = channel_options(l.ds.environment);
  l.pose = pose_json(*o.pose);
  const auto b = static_cast<std::size_t>(begin), e = static_cast<std::size_t>(end);
  if (!inputs.empty()) l.u = data::channel_matrix(l.ds, inputs, o, b, e);
  l.y = data::channel_matrix(l.ds, outputs, o, b, e);
  return l;
}

std::vector<std::int64_t> sequence_starts_of(const ArtifactRecord& dataset) {
  return dataset.meta.value("sequence_starts", std::vector<std::int64_t>{});
}

std::vector<std::pair<int, int>> sequence_segments(const std::vector<std::int64_t>& starts, std::int64_t begin,
                                                   std::int64_t end) {
  std::vector<std::pair<int, int>> seg;
  std::int64_t a = begin;
  for (std::int64_t s : starts)
    if (s > begin && s < end) {
      seg.emplace_back(static_cast<int>(a - begin), static_cast<int>(s - begin));
      a = s;
    }
  seg.emplace_back(static_cast<int>(a - begin), static_cast<int>(end - begin));
  return seg;
}

void check_segments(const std::vector<std::int64_t>& starts, std::int64_t begin, std::int64_t end, int leading,
                    const std::string& field) {
  const auto seg = sequence_segments(starts, begin, end);
  if (seg.size() < 2) return;  // one run: the caller's own check
  for (std::size_t i = 0; i < seg.size(); ++i)
    if (seg[i].second - seg[i].first <= leading + 1)
      throw Error(field, "the rows [" + std::to_string(begin) + ", " + std::to_string(end) + ") hold " +
                             std::to_string(seg.size()) + " sequences and sequence " + std::to_string(i) + " (rows " +
                             std::to_string(begin + seg[i].first) + " .. " + std::to_string(begin + seg[i].second - 1) +
                             ") has " + std::to_string(seg[i].second - seg[i].first) + " rows: each needs more than " +
                             field + " + 1");
}

Eigen::MatrixXd stack_rows(const std::vector<Eigen::MatrixXd>& parts, std::size_t first, std::size_t count) {
  if (count == 1) return parts.at(first);
  Eigen::Index rows = 0;
  for (std::size_t i = first; i < first + count; ++i) rows += parts.at(i).rows();
  Eigen::MatrixXd m(rows, parts.at(first).cols());
  Eigen::Index r = 0;
  for (std::size_t i = first; i < first + count; ++i) {
    m.middleRows(r, parts[i].rows()) = parts[i];
    r += parts[i].rows();
  }
  return m;
}

Json columns_json(const Eigen::MatrixXd& m, const std::vector<std::string>& names) {
  Json o = Json::object();
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    std::vector<double> v(static_cast<std::size_t>(m.rows()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) v[static_cast<std::size_t>(i)] = m(i, c);
    o[names[static_cast<std::size_t>(c)]] = thin(v, kPlotPoints);
  }
  return o;
}

Json thinning_json(std::size_t rows) {
  const std::size_t every = rows <= kPlotPoints ? 1 : (rows + kPlotPoints - 2) / (kPlotPoints - 1);  // as thin()
  const std::size_t points = every == 1 ? rows : (rows + every - 1) / every + ((rows - 1) % every != 0 ? 1 : 0);
  return {{"rows", rows}, {"points", points}, {"every", every},
          {"note", every == 1 ? "every row" : "every " + std::to_string(every) + "-th row and the last; \"arrays\": \"full\" stores them all"}};
}

bool read_full_arrays(JsonReader& r) {
  const std::string a = r.get_or<std::string>("arrays", "thinned");
  if (a != "thinned" && a != "full") throw Error("arrays", "must be 'thinned' (the default: at most 4000 points per series, for plots) or 'full'");
  return a == "full";
}

Json store_full_arrays(Store& store, const std::string& job_id, const std::string& source,
                       const std::vector<std::pair<std::string, const Eigen::MatrixXd*>>& roles,
                       const std::vector<std::string>& names) {
  data::Table t;
  t.source = source;
  t.rows = static_cast<std::size_t>(roles.at(0).second->rows());
  for (const auto& [role, m] : roles)
    for (const auto& n : names) t.columns.push_back(role + "_" + n);
  t.values.resize(t.rows * t.cols());
  for (std::size_t r = 0; r < t.rows; ++r) {
    std::size_t c = 0;
    for (const auto& [role, m] : roles)
      for (Eigen::Index o = 0; o < m->cols(); ++o) t.values[r * t.cols() + c++] = (*m)(static_cast<Eigen::Index>(r), o);
  }
  const std::string id = new_id("ds");
  store.write_file(store.dataset_path(id), [&](const std::string& tmp) { data::write_table(t, tmp); });
  DatasetImport label;
  label.name = "the full " + source + " series of job " + job_id;
  const Json meta = table_meta(t, label);
  store.insert_artifact("datasets", {id, job_id, now_seconds(), meta});
  return {{"dataset", id}, {"url", "/v1/datasets/" + id + "/download"}, {"columns", t.columns}, {"rows", t.rows}};
}

Json path_json(const Eigen::MatrixXd& m, const std::vector<std::string>& names, const Json& pose) {
  auto ix = std::find(names.begin(), names.end(), "x_norm");
  auto iy = std::find(names.begin(), names.end(), "y_norm");
  if (ix == names.end() || iy == names.end() || pose.is_null()) return Json();
  data::PoseTransform t = data::pose_transform_from_json(pose, "pose");
  std::vector<double> x, y;
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    x.push_back(t.world_x(m(i, ix - names.begin())));
    y.push_back(t.world_y(m(i, iy - names.begin())));
  }
  return {{"x", thin(x, kPlotPoints)}, {"y", thin(y, kPlotPoints)}};
}

Json metrics_json(const esn::ErrorMetrics& m, const std::vector<std::string>& names) {
  Json per = Json::object();
  for (Eigen::Index c = 0; c < m.nmse.size(); ++c) per[names[static_cast<std::size_t>(c)]] = m.nmse(c);
  return {{"nmse", m.nmse_mean}, {"nrmse", m.nrmse}, {"mse", m.mean_mse}, {"samples", m.samples}, {"nmse_per_output", per}};
}

void read_row_range(JsonReader& r, std::int64_t rows, std::int64_t& begin, std::int64_t& end) {
  begin = r.get_or<std::int64_t>("begin", 0);
  end = r.get_or<std::int64_t>("end", rows);
  if (begin < 0 || begin >= rows) throw Error("begin", "must be in [0, " + std::to_string(rows) + ")");
  if (end <= begin + 1 || end > rows) throw Error("end", "must be in (begin + 1, " + std::to_string(rows) + "]");
}

}  // namespace rcnav::server
