// The standard tasks as table datasets (rcnav/server/task_datasets.h).
#include "rcnav/server/task_datasets.h"

#include <charconv>
#include <cmath>
#include <functional>

#include <Eigen/Core>

#include "rcnav/core/error.h"
#include "rcnav/core/text.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/tasks.h"
#include "rcnav/server/job_configs.h"
#include "service_impl.h"

namespace rcnav::server {

namespace {

void in_range(const char* field, std::int64_t v, std::int64_t lo, std::int64_t hi) {
  if (v < lo || v > hi)
    throw Error(field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
}

}  // namespace

TaskTable make_task_table(const Json& spec, const Limits& limits) {
  if (!spec.is_object()) throw Error("body", "expected a JSON object {\"task\": ..., \"length\": ..., \"seed\": ...}");
  JsonReader r(spec, "");
  const std::string name = r.required<std::string>("task");
  const std::int64_t length = r.get_or<std::int64_t>("length", 10000);
  const std::int64_t seed = r.get_or<std::int64_t>("seed", 1);
  in_range("length", length, 10, 10'000'000);
  check_limit("length", static_cast<double>(length), static_cast<double>(limits.max_steps), "rows");
  in_range("seed", seed, 0, std::int64_t{1} << 53);
  const int T = static_cast<int>(length);
  const auto s = static_cast<std::uint64_t>(seed);
  TaskTable out;
  out.task = {{"task", name}, {"length", length}, {"seed", seed}};
  std::function<esn::TaskData()> generate;  // run once the spec and its size are checked
  std::vector<std::string> in_cols, out_cols;
  double interval = 1;  // time units per row
  Json metrics = {"one_step_nmse", "free_run_nmse"};
  if (name == "mackey_glass") {
    const std::int64_t every = r.get_or<std::int64_t>("sample_every", 1), transient = r.get_or<std::int64_t>("transient", 1000);
    in_range("sample_every", every, 1, 100);
    in_range("transient", transient, 0, 100000);
    check_limit("length", static_cast<double>(length * every), static_cast<double>(limits.max_steps) * 10,
                "time units (length x sample_every)");
    generate = [=] { return esn::mackey_glass(T, s, static_cast<int>(every), static_cast<int>(transient)); };
    out.task["sample_every"] = every;
    out.task["transient"] = transient;
    in_cols = out_cols = {"x"};
    interval = static_cast<double>(every);
    metrics.push_back("valid_time");
  } else if (name == "lorenz63") {
    const std::int64_t every = r.get_or<std::int64_t>("sample_every", 1), transient = r.get_or<std::int64_t>("transient", 5000);
    in_range("sample_every", every, 1, 1000);
    in_range("transient", transient, 0, 10'000'000);
    check_limit("length", static_cast<double>(length * every), static_cast<double>(limits.max_steps) * 10,
                "integration steps (length x sample_every)");
    generate = [=] { return esn::lorenz63(T, s, static_cast<int>(every), static_cast<int>(transient)); };
    out.task["sample_every"] = every;
    out.task["transient"] = transient;
    out.task["lyapunov_exponent"] = esn::kLorenzLyapunov;
    in_cols = out_cols = {"x", "y", "z"};
    interval = static_cast<double>(every) * esn::kLorenzDt;
    metrics.push_back("valid_time_lyapunov");
  } else if (name == "narma") {
    const std::int64_t order = r.get_or<std::int64_t>("order", 10);
    in_range("order", order, 2, 100);
    generate = [=] { return esn::narma(static_cast<int>(order), T, s); };
    out.task["order"] = order;
    in_cols = {"u"};
    out_cols = {"y"};
  } else if (name == "memory_capacity") {
    const std::int64_t k = r.get_or<std::int64_t>("max_delay", 40);
    in_range("max_delay", k, 1, std::min<std::int64_t>(1000, length - 1));
    check_limit("max_delay", static_cast<double>(k), limits.max_channels, "outputs (one per delay: the train job's limit)");
    generate = [=] { return esn::memory_capacity_task(T, static_cast<int>(k), s); };
    out.task["max_delay"] = k;
    in_cols = {"u"};
    for (std::int64_t j = 1; j <= k; ++j) out_cols.push_back("y_" + std::to_string(j));
    metrics = {"memory_capacity"};
  } else if (name == "sine") {
    const double period = r.get_or<double>("period", 50);
    if (!(period > 1 && period <= 1e6)) throw Error("period", "must be in (1, 1e6]");
    generate = [=] { return esn::sine_task(T, period); };
    out.task["period"] = period;
    out_cols = {"y"};
    metrics = {"free_run_nmse", "valid_time"};
  } else {
    throw Error("task", "must be mackey_glass, lorenz63, narma, memory_capacity or sine, got '" + printable(name, 40) + "'");
  }
  r.finish();
  // the table's size, before anything is generated: the value cap of an upload of the same bytes
  const double values = static_cast<double>(length) * static_cast<double>(in_cols == out_cols ? in_cols.size() : in_cols.size() + out_cols.size());
  check_limit("length", values, std::min(2e7, static_cast<double>(limits.max_dataset_bytes) / 8),
              "values (length x columns)");
  const esn::TaskData d = generate();
  out.task["sample_interval"] = interval;
  out.task["metrics"] = metrics;
  // the table: the input columns then the output columns, except where they are the same series
  data::Table& t = out.table;
  t.rows = static_cast<std::size_t>(d.length);
  t.source = "task";
  const bool same = in_cols == out_cols;  // u = y (mackey_glass, lorenz63): stored once
  t.columns = in_cols;
  if (!same) t.columns.insert(t.columns.end(), out_cols.begin(), out_cols.end());
  t.values.resize(t.rows * t.cols());
  for (std::size_t row = 0; row < t.rows; ++row) {
    std::size_t c = 0;
    for (int i = 0; i < d.inputs && !in_cols.empty(); ++i) t.values[row * t.cols() + c++] = d.u[row * d.inputs + i];
    if (!same)
      for (int o = 0; o < d.outputs; ++o) t.values[row * t.cols() + c++] = d.y[row * d.outputs + o];
  }
  out.roles.inputs = in_cols;
  out.roles.outputs = out_cols;
  out.roles.name = name;
  if (d.redraws > 0) out.task["redraws"] = d.redraws;
  return out;
}

ImportedDataset store_task_dataset(Store& store, const Json& spec, const Limits& limits) {
  TaskTable tt = make_task_table(spec, limits);
  Json meta = table_meta(tt.table, tt.roles);
  meta["task"] = tt.task;
  return store_table(store, tt.table, meta);
}

ImportedDataset task_dataset_into(const std::string& data_dir, const Json& spec, const Limits& limits) {
  DataDirLock lock(data_dir);
  Store store(data_dir);
  return store_task_dataset(store, spec, limits);
}

Json task_metrics(const Json& task, bool free_run, const Eigen::MatrixXd& predicted, const Eigen::MatrixXd& desired,
                  const std::vector<std::string>& names, Json& arrays) {
  if (!task.is_object()) return Json();
  const std::string name = task.value("task", "");
  if (name == "memory_capacity" && !free_run) {
    // MC = Σ_k r²(u(t-k), ŷ_k(t)) over the scored rows (Jaeger 2001)
    Json per = Json::array(), ks = Json::array();
    double total = 0;
    for (Eigen::Index c = 0; c < predicted.cols(); ++c) {
      const std::string& n = names.at(static_cast<std::size_t>(c));
      int k = 0;
      if (n.rfind("y_", 0) != 0 || std::from_chars(n.data() + 2, n.data() + n.size(), k).ptr != n.data() + n.size() || k < 1)
        continue;  // not a delayed input (a model may also predict other columns)
      const double r2 = esn::squared_correlation(predicted.col(c), desired.col(c));
      per.push_back(r2);
      ks.push_back(k);
      total += std::isfinite(r2) ? r2 : 0.0;
    }
    if (ks.empty()) return Json();
    arrays["memory_curve"] = {{"x", ks}, {"y", per}, {"title", "memory capacity: r² of each delay"},
                              {"x_label", "delay k"}, {"y_label", "r²(u(t-k), ŷ_k(t))"}};
    return {{"memory_capacity", {{"total", total}, {"per_delay", per}}}};
  }
  const bool chaotic = name == "mackey_glass" || name == "lorenz63" || name == "sine";
  if (!chaotic || !free_run) return Json();
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> p = predicted, q = desired;
  const int rows = esn::valid_time(p.data(), q.data(), static_cast<int>(p.rows()), static_cast<int>(p.cols()));
  const double interval = task.value("sample_interval", 1.0);
  Json vt = {{"rows", rows}, {"time", rows * interval}, {"threshold", 0.4}};
  if (task.contains("lyapunov_exponent")) vt["lyapunov_times"] = rows * interval * task["lyapunov_exponent"].get<double>();
  return {{"valid_time", vt}};
}

}  // namespace rcnav::server
