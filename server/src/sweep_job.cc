// The sweep job: a search space (grid or seeded random search) x replicate seeds on any dataset,
// each trial a train job and a scored test, batched over points; the leaderboard, partial results
// while it runs, and the best point's stored model (job_configs.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include "model_data.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/model_io.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/tasks.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/core/farm.h"
#include "rcnav/server/job_configs.h"

namespace rcnav::server {

namespace {

constexpr const char* kLambdaKey = "readout.ridge.lambda";

// The bytes of test-run states one reservoir of n units keeps through its training when the sweep
// scores the one-step NMSE (esn::train_evaluate fuses the test runs when the training runs in
// double, as the test runs do, and the states fit its cap; otherwise it keeps none).
double fused_state_bytes(const TrainJob& base, bool one_step, std::int64_t test_rows, int n) {
  const double bytes = static_cast<double>(test_rows) * n * sizeof(double);
  return one_step && base.readout.precision == esn::Precision::kDouble && bytes <= esn::kMaxFusedStateBytes ? bytes : 0.0;
}

bool scores_one_step(const std::vector<std::string>& scores) {
  return std::find(scores.begin(), scores.end(), "one_step_nmse") != scores.end();
}

// the reservoir fields a sweep may vary: the field's path in ReservoirParams JSON
const std::vector<std::pair<std::string, std::vector<std::string>>>& reservoir_fields() {
  static const std::vector<std::pair<std::string, std::vector<std::string>>> f = {
      {"size", {"size"}},
      {"spectral_radius", {"spectral_radius"}},
      {"leak_rate", {"leak_rate"}},
      {"connectivity", {"connectivity"}},
      {"bias", {"bias"}},
      {"bias_scale", {"bias_scale"}},
      {"state_noise", {"state_noise"}},
      {"input.scale", {"input", "scale"}},
      {"feedback_weights.scale", {"feedback_weights", "scale"}},
      {"input.kind", {"input", "kind"}},
      {"feedback_weights.kind", {"feedback_weights", "kind"}},
      {"distribution", {"distribution"}},
      {"activation", {"activation"}},
  };
  return f;
}

// the fields whose values are names (a list of strings; the reservoir reader checks each name)
bool is_categorical(const std::string& key) {
  return key == "input.kind" || key == "feedback_weights.kind" || key == "distribution" || key == "activation";
}

void set_label(Json& j, const std::vector<std::string>& path, const std::string& v) {
  Json* at = &j;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) at = &(*at)[path[i]];
  (*at)[path.back()] = v;
}

constexpr int kMaxSweepValues = 50;
constexpr std::int64_t kMaxSweepTrials = 2000;
constexpr int kBatchTrials = 40;  // reservoirs per batched call when memory allows (load balance on the pool)
constexpr std::uint64_t kStreamSweep = 0x7377656570;  // "sweep": random search draws

void set_path(Json& j, const std::vector<std::string>& path, double v) {
  Json* at = &j;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    if (!at->contains(path[i]) || !(*at)[path[i]].is_object()) (*at)[path[i]] = Json::object();
    at = &(*at)[path[i]];
  }
  if (path.size() == 1 && path[0] == "size") (*at)[path.back()] = static_cast<std::int64_t>(v);
  else (*at)[path.back()] = v;
}

// the reservoir path of a key; nullptr for the readout's λ; Error for an unknown key
const std::vector<std::string>* path_of(const std::string& key) {
  if (key == kLambdaKey) return nullptr;
  for (const auto& [k, p] : reservoir_fields())
    if (k == key) return &p;
  std::string list;
  for (const auto& k : sweep_field_names()) list += (list.empty() ? "" : ", ") + k;
  throw Error("grid." + key, "is not a field a sweep varies (" + list + ")");
}

// a value of `key` rounded as the field takes it (size: a whole number of units)
double as_field_value(const std::string& key, double v) { return key == "size" ? std::round(v) : v; }

SweepDim read_dim(const std::string& key, const Json& v, bool random) {
  const std::string field = "grid." + key;
  SweepDim d;
  d.key = key;
  if (is_categorical(key)) {
    if (!v.is_array() || v.empty()) throw Error(field, "must be a non-empty list of names, e.g. [\"ternary\", \"uniform\"]");
    check_limit(field, static_cast<double>(v.size()), kMaxSweepValues, "values");
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_string()) throw Error(index_field(field, i), "must be a name (a string)");
      d.labels.push_back(v[i].get<std::string>());
      d.values.push_back(static_cast<double>(i));
    }
    return d;
  }
  if (v.is_array()) {
    if (v.empty()) throw Error(field, "must be a non-empty list of numbers or a range {\"from\", \"to\", \"num\", \"log\"}");
    check_limit(field, static_cast<double>(v.size()), kMaxSweepValues, "values");
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_number()) throw Error(index_field(field, i), "must be a number");
      const double x = v[i].get<double>();
      if (!std::isfinite(x)) throw Error(index_field(field, i), "must be finite");
      if (key == "size" && x != std::round(x)) throw Error(index_field(field, i), "must be a whole number of units");
      d.values.push_back(x);
    }
    return d;
  }
  if (!v.is_object())
    throw Error(field, "must be a list of numbers or a range {\"from\", \"to\", \"num\", \"log\"}, e.g. {\"from\": 0.1, \"to\": 1, \"num\": 4}");
  JsonReader r(v, field);
  d.range = true;
  d.from = r.required<double>("from");
  d.to = r.required<double>("to");
  r.get("log", d.log);
  const bool has_num = r.get("num", d.num);
  r.finish();
  if (!std::isfinite(d.from)) throw Error(field + ".from", "must be finite");
  if (!std::isfinite(d.to)) throw Error(field + ".to", "must be finite");
  if (d.to < d.from) throw Error(field + ".to", "must be >= from");
  if (d.log && !(d.from > 0)) throw Error(field + ".from", "must be > 0 for a log range");
  if (!has_num && !random) throw Error(field + ".num", "a grid needs the number of values of the range (num >= 1)");
  if (has_num) {
    if (d.num < 1) throw Error(field + ".num", "must be >= 1");
    check_limit(field + ".num", d.num, kMaxSweepValues, "values");
    for (int i = 0; i < d.num; ++i) {
      // weighted ends (from (n-1-i) + to i) / (n-1): 0.3 .. 1 in 3 gives 0.65, not 0.6499999999999999
      const double n1 = d.num - 1, w0 = d.num == 1 ? 1.0 : (n1 - i) / n1, w1 = d.num == 1 ? 0.0 : i / n1;
      const double x = d.log ? std::exp(w0 * std::log(d.from) + w1 * std::log(d.to)) : w0 * d.from + w1 * d.to;
      d.values.push_back(as_field_value(key, i == 0 ? d.from : i == d.num - 1 ? d.to : x));
    }
  }
  return d;
}

// point p's value of dim i under a random search
double draw(const SweepDim& d, RngStream& rng) {
  if (!d.values.empty()) return d.values[static_cast<std::size_t>(rng.below(d.values.size()))];
  const double u = rng.uniform();
  const double x = d.log ? std::exp(std::log(d.from) + u * (std::log(d.to) - std::log(d.from))) : d.from + u * (d.to - d.from);
  return as_field_value(d.key, std::min(std::max(x, d.from), d.to));
}

const char* kScoreNames[] = {"one_step_nmse", "free_run_nmse", "free_run_valid_time"};
bool higher_is_better(const std::string& score) { return score == "free_run_valid_time"; }
bool is_free_score(const std::string& score) { return score != "one_step_nmse"; }

struct Stats {
  double mean = 0, sd = 0;
};
Stats stats(const std::vector<double>& v) {
  Stats s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  double var = 0;
  for (double x : v) var += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0.0;
  return s;
}

// a JSON number for a score (null when it is not finite: JSON has no inf / NaN)
Json number(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

// the board order: the ranking score's mean, best first, a non-finite mean last, ties by point
void sort_board(Json& board, const std::string& score) {
  const bool up = higher_is_better(score);
  std::sort(board.begin(), board.end(), [&](const Json& a, const Json& b) {
    const Json& x = a["metrics"][score]["mean"];
    const Json& y = b["metrics"][score]["mean"];
    if (x.is_null() != y.is_null()) return y.is_null();
    if (!x.is_null() && x.get<double>() != y.get<double>())
      return up ? x.get<double>() > y.get<double>() : x.get<double>() < y.get<double>();
    return a["point"].get<std::int64_t>() < b["point"].get<std::int64_t>();
  });
  for (std::size_t i = 0; i < board.size(); ++i) board[i]["rank"] = i + 1;
}

}  // namespace

const std::vector<std::string>& sweep_field_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [k, p] : reservoir_fields()) n.push_back(k);
    n.push_back(kLambdaKey);
    return n;
  }();
  return names;
}

Json SweepDim::to_json() const {
  if (!labels.empty()) return labels;
  if (!range) return values;
  Json j = {{"from", from}, {"to", to}, {"log", log}};
  if (num > 0) j["num"] = num;
  return j;
}

esn::ReservoirParams SweepJob::params(std::int64_t p, int s, Json* values) const {
  Json j = base.reservoir.to_json();
  Json chosen = Json::object();
  const auto& pv = point_values.at(static_cast<std::size_t>(p));
  for (std::size_t i = 0; i < space.size(); ++i) {
    const SweepDim& d = space[i];
    if (!d.labels.empty()) {
      const std::string& label = d.labels.at(static_cast<std::size_t>(pv[i]));
      chosen[d.key] = label;
      set_label(j, *path_of(d.key), label);
      continue;
    }
    chosen[d.key] = pv[i];
    if (const auto* path = path_of(d.key)) set_path(j, *path, pv[i]);
  }
  j["seed"] = base.reservoir.seed + static_cast<std::uint64_t>(s);
  if (values) *values = chosen;
  esn::ReservoirParams r = esn::ReservoirParams::from_json(j, "reservoir");
  r.validate("reservoir");
  return r;
}

esn::TrainOptions SweepJob::readout(std::int64_t p) const {
  esn::TrainOptions o = base.readout;
  for (std::size_t i = 0; i < space.size(); ++i)
    if (space[i].key == kLambdaKey) o.ridge.lambda = point_values.at(static_cast<std::size_t>(p))[i];
  return o;
}

SweepJob SweepJob::from_json(const Json& body, const JobContext& ctx) {
  if (!body.is_object()) throw Error("body", "expected a JSON object");
  Json train = body;
  SweepJob c;
  const Json grid = train.value("grid", Json());
  if (!grid.is_object() || grid.empty())
    throw Error("grid", "needs an object of fields, each a list of values or a range, e.g. {\"spectral_radius\": [0.8, 0.9], \"leak_rate\": {\"from\": 0.1, \"to\": 1, \"num\": 4}}");
  JsonReader r(body, "");
  c.seeds = r.get_or<int>("seeds", 3);
  const std::string search = r.get_or<std::string>("search", "grid");
  if (search != "grid" && search != "random") throw Error("search", "must be 'grid' or 'random'");
  c.random = search == "random";
  const bool has_samples = r.get("samples", c.samples);
  r.get("search_seed", c.search_seed);
  if (c.random && !has_samples) throw Error("samples", "a random search needs the number of points to draw (samples >= 1)");
  if (!c.random && has_samples) throw Error("samples", "is for \"search\": \"random\" (a grid runs every point)");
  if (!c.random && body.contains("search_seed")) throw Error("search_seed", "is for \"search\": \"random\"");
  std::string mode;
  const bool has_mode = r.get("mode", mode);
  const Json* scores = r.find("scores");
  if (has_mode && scores) throw Error("scores", "give either mode or scores");
  if (has_mode) {
    if (mode != "free" && mode != "teacher_forced") throw Error("mode", "must be 'free' or 'teacher_forced'");
    c.scores = {mode == "free" ? "free_run_nmse" : "one_step_nmse"};
  }
  if (scores) {
    if (!scores->is_array() || scores->empty())
      throw Error("scores", "must be a non-empty list of one_step_nmse, free_run_nmse, free_run_valid_time (the first ranks)");
    c.scores.clear();
    for (std::size_t i = 0; i < scores->size(); ++i) {
      const Json& s = (*scores)[i];
      if (!s.is_string() || std::find(std::begin(kScoreNames), std::end(kScoreNames), s.get<std::string>()) == std::end(kScoreNames))
        throw Error(index_field("scores", i), "must be one of one_step_nmse, free_run_nmse, free_run_valid_time");
      if (std::find(c.scores.begin(), c.scores.end(), s.get<std::string>()) != c.scores.end())
        throw Error(index_field("scores", i), "is given twice");
      c.scores.push_back(s.get<std::string>());
    }
  }
  c.warmup = r.get_or<int>("warmup", 100);
  c.horizon = r.get_or<int>("horizon", 0);
  c.batch_points_request = r.get_or<int>("batch_points", 0);
  if (c.batch_points_request < 0) throw Error("batch_points", "must be >= 0 (0: chosen from the memory limit)");
  for (const char* k : {"batch_points", "grid", "seeds", "mode", "scores", "horizon", "warmup", "test_begin", "test_end", "search", "samples",
                        "search_seed"})
    train.erase(k);
  train["kind"] = "train";
  c.base = TrainJob::from_json(train, ctx);
  if (c.seeds < 1 || c.seeds > 100) throw Error("seeds", "must be in [1, 100]");
  if (c.random && (c.samples < 1 || c.samples > kMaxSweepTrials))
    throw Error(c.samples < 1 ? ErrorCode::kInvalidArgument : ErrorCode::kLimit, "samples",
                "must be in [1, " + std::to_string(kMaxSweepTrials) + "]");
  for (const auto& [key, vals] : grid.items()) {
    path_of(key);
    c.space.push_back(read_dim(key, vals, c.random));
  }
  std::sort(c.space.begin(), c.space.end(), [](const SweepDim& a, const SweepDim& b) { return a.key < b.key; });
  // fields that change nothing for these trials are a mistake, not a slow no-op
  for (const SweepDim& d : c.space) {
    if ((d.key == "input.scale" || d.key == "input.kind") && c.base.reservoir.inputs == 0)
      throw Error(ErrorCode::kUnprocessable, "grid." + d.key,
                  "the trials have no inputs (\"inputs\": []), so the input weights change nothing; a generative model's drive is its feedback: feedback_weights");
    if ((d.key == "feedback_weights.scale" || d.key == "feedback_weights.kind") && !c.base.reservoir.feedback)
      throw Error(ErrorCode::kUnprocessable, "grid." + d.key,
                  "the reservoir has no output feedback (\"reservoir\": {\"feedback\": false}), so the feedback weights change nothing");
    if (d.key == kLambdaKey && !c.base.readout.cv.lambdas.empty())
      throw Error(ErrorCode::kUnprocessable, "grid.readout.ridge.lambda",
                  "λ is chosen by cross-validation inside each trial (readout.cv); give \"readout\": {\"cv\": null} to sweep a fixed λ");
  }
  double trials = static_cast<double>(c.seeds);
  if (c.random) trials *= c.samples;
  else
    for (const SweepDim& d : c.space) trials *= static_cast<double>(d.values.size());
  check_limit(c.random ? "samples" : "grid", trials, static_cast<double>(kMaxSweepTrials), "trials (points x seeds)");
  // the points: every combination (the last key fastest), or the seeded draws
  if (c.random) {
    for (int p = 0; p < c.samples; ++p) {
      RngStream rng(make_key(c.search_seed, kStreamSweep, static_cast<std::uint64_t>(p)));
      std::vector<double> v;
      for (const SweepDim& d : c.space) v.push_back(draw(d, rng));
      c.point_values.push_back(v);
    }
  } else {
    const std::int64_t P = static_cast<std::int64_t>(trials) / c.seeds;
    for (std::int64_t p = 0; p < P; ++p) {
      std::vector<double> v(c.space.size());
      std::int64_t rest = p;
      for (std::size_t i = c.space.size(); i-- > 0;) {
        const auto n = static_cast<std::int64_t>(c.space[i].values.size());
        v[i] = c.space[i].values[static_cast<std::size_t>(rest % n)];
        rest /= n;
      }
      c.point_values.push_back(v);
    }
  }
  // every point must make a valid reservoir and readout (checked per field first, to name the value)
  for (const SweepDim& d : c.space) {
    const std::vector<double> check = d.values.empty() ? std::vector<double>{d.from, d.to} : d.values;
    for (std::size_t i = 0; i < check.size(); ++i) {
      const std::string field = d.values.empty() ? "grid." + d.key + (i ? ".to" : ".from") : index_field("grid." + d.key, i);
      try {
        if (const auto* path = path_of(d.key)) {
          Json j = c.base.reservoir.to_json();
          if (!d.labels.empty()) set_label(j, *path, d.labels[i]);
          else set_path(j, *path, as_field_value(d.key, check[i]));
          esn::ReservoirParams p = esn::ReservoirParams::from_json(j, "reservoir");
          p.validate("reservoir");
          check_limit("size", p.size, ctx.limits.max_reservoir_size, "units");
        } else if (!(check[i] > 0)) {
          throw Error("readout.ridge.lambda", "must be > 0");
        }
      } catch (const Error& e) {
        throw Error(e.code(), field, e.message());
      }
    }
  }
  double units = 0;
  for (std::int64_t p = 0; p < c.points(); ++p) units += c.params(p, 0).size * static_cast<double>(c.seeds);
  check_limit(c.random ? "samples" : "grid", units, static_cast<double>(ctx.limits.max_runs) * ctx.limits.max_reservoir_size,
              "units over all trials (trials x reservoir size: the server's runs x reservoir limits)");
  c.test_begin = r.get_or<std::int64_t>("test_begin", c.base.end);
  c.test_end = r.get_or<std::int64_t>("test_end", c.base.dataset_rows);
  if (c.warmup < 0) throw Error("warmup", "must be >= 0");
  if (c.horizon < 0) throw Error("horizon", "must be >= 0 (0: to the end of the test rows)");
  if (c.test_begin < 0 || c.test_end > c.base.dataset_rows || c.test_end - c.test_begin < c.warmup + 2)
    throw Error("test_end", "the test rows [test_begin, test_end) must lie in the dataset's " +
                                std::to_string(c.base.dataset_rows) + " rows and hold more than warmup + 1 (by default they follow the training rows: give \"end\" below the row count)");
  if (c.horizon > 0 && c.test_end - c.test_begin < c.warmup + c.horizon + 1)
    throw Error("horizon", "the test rows [" + std::to_string(c.test_begin) + ", " + std::to_string(c.test_end) +
                               ") hold " + std::to_string(c.test_end - c.test_begin - c.warmup - 1) +
                               " steps after the warm-up, fewer than the horizon");
  check_segments(c.base.sequence_starts, c.test_begin, c.test_end, c.warmup + c.horizon, c.horizon > 0 ? "horizon" : "warmup");
  const bool free = std::any_of(c.scores.begin(), c.scores.end(), is_free_score);
  if (free && !c.base.reservoir.feedback && !c.base.readout.features.output)
    throw Error(ErrorCode::kUnprocessable, has_mode ? "mode" : "scores",
                "a free-run score needs outputs that reach the next step: \"reservoir\": {\"feedback\": true}");
  if (!free && body.contains("horizon")) throw Error("horizon", "is for free-run scores (free_run_nmse, free_run_valid_time)");
  // points per batched call: about kBatchTrials reservoirs, fewer when their memory would pass half
  // the job memory limit (at least one point)
  TrainJob biggest = c.base;
  for (std::int64_t p = 0; p < c.points(); ++p) biggest.reservoir.size = std::max(biggest.reservoir.size, c.params(p, 0).size);
  const double one_point =
      (biggest.cost().peak_bytes +
       fused_state_bytes(c.base, scores_one_step(c.scores), c.test_end - c.test_begin, biggest.reservoir.size)) *
      c.seeds;
  const int by_count = std::max(1, kBatchTrials / c.seeds);
  const int by_memory = static_cast<int>(std::min<double>(by_count, std::floor(0.5 * ctx.limits.max_job_memory / std::max(one_point, 1.0))));
  c.batch_points = static_cast<int>(std::min<std::int64_t>(std::max(1, by_memory), c.points()));
  if (c.batch_points_request > 0) c.batch_points = static_cast<int>(std::min<std::int64_t>(c.batch_points_request, c.points()));
  return c;
}

Json SweepJob::to_json() const {
  Json j = base.to_json();
  j["kind"] = kName;
  Json g = Json::object();
  for (const SweepDim& d : space) g[d.key] = d.to_json();
  j["grid"] = g;
  j["search"] = random ? "random" : "grid";
  if (random) {
    j["samples"] = samples;
    j["search_seed"] = search_seed;
  }
  j["seeds"] = seeds;
  j["test_begin"] = test_begin;
  j["test_end"] = test_end;
  j["scores"] = scores;
  if (std::any_of(scores.begin(), scores.end(), is_free_score)) j["horizon"] = horizon;
  j["warmup"] = warmup;
  if (batch_points_request > 0) j["batch_points"] = batch_points_request;
  return j;
}

bool SweepJob::operator==(const SweepJob& o) const {
  return base == o.base && space == o.space && random == o.random && samples == o.samples && search_seed == o.search_seed &&
         seeds == o.seeds && test_begin == o.test_begin && test_end == o.test_end && scores == o.scores &&
         horizon == o.horizon && warmup == o.warmup && batch_points_request == o.batch_points_request && point_values == o.point_values && batch_points == o.batch_points;
}

Cost SweepJob::cost() const {
  // every trial is a train job of its point's size and a test run of each mode it needs; the
  // memory is one batch's reservoirs (batch_points points x seeds, at the largest size)
  TrainJob biggest = base;
  Cost c;
  const double T = static_cast<double>(test_end - test_begin);
  const bool one_step = scores_one_step(scores);
  const bool free = std::any_of(scores.begin(), scores.end(), is_free_score);
  const double test_steps = (one_step ? T : 0.0) + (free ? (horizon > 0 ? warmup + horizon : T) : 0.0);
  std::map<int, std::int64_t> points_by_size;
  for (std::int64_t p = 0; p < points(); ++p) ++points_by_size[params(p, 0).size];
  for (const auto& [n, count] : points_by_size) {
    TrainJob t = base;
    t.reservoir.size = n;
    c.then(t.cost().scaled(static_cast<double>(count) * seeds));
    const double nnz = n * std::max(1.0, std::round(base.reservoir.connectivity * n));
    c.add_reservoir("grid", static_cast<double>(count) * seeds * n * test_steps,
                    static_cast<double>(count) * seeds * test_steps * 2 * (nnz + 4.0 * n));
    biggest.reservoir.size = std::max(biggest.reservoir.size, n);
  }
  Cost one = biggest.cost().scaled(static_cast<double>(seeds) * batch_points);
  // the one-step test run's states, kept through each reservoir's training (esn::train_evaluate,
  // which keeps at most kMaxFusedStateBytes per reservoir and otherwise evaluates after training)
  if (const double kept = fused_state_bytes(base, one_step, test_end - test_begin, biggest.reservoir.size); kept > 0)
    one.add_bytes("test_end", kept * static_cast<double>(seeds) * batch_points);
  c.peak_bytes = one.peak_bytes;
  c.bytes_by_field = one.bytes_by_field;
  return c;
}

// launched_sweep.cc: the sweep run by `rcnav sweep` under the service's --sweep-launcher
JobOutput run_launched_sweep(const SweepJob& c, const JobEnv& env, const std::vector<std::string>& scores,
                             const std::function<void(Json&)>& sort);

JobOutput run(const SweepJob& c, const JobEnv& env) {
  using Clock = std::chrono::steady_clock;
  if (!env.sweep_launcher.empty() && !env.farm)
    return run_launched_sweep(c, env, c.scores, [&](Json& board) { sort_board(board, c.scores.front()); });
  env.report("load", 0.0);
  const TrainJob& b = c.base;
  // one load of the rows both ranges need, two views of it
  const std::int64_t lo = std::min(b.begin, c.test_begin), hi = std::max(b.end, c.test_end);
  const LoadedRows l = load_rows(*env.store, b.dataset, b.inputs, b.outputs, lo, hi, {});
  auto view = [&](std::int64_t from, std::int64_t to) {
    const std::size_t off = static_cast<std::size_t>(from - lo);
    return esn::SequenceView{l.u.cols ? l.u.data.data() + off * l.u.cols : nullptr, l.y.data.data() + off * l.y.cols,
                             static_cast<int>(to - from)};
  };
  const esn::SequenceView seq = view(b.begin, b.end), test = view(c.test_begin, c.test_end);
  const std::vector<esn::TrainingRun> runs = training_runs(b, seq);
  const bool one_step = scores_one_step(c.scores);
  const bool free = std::any_of(c.scores.begin(), c.scores.end(), is_free_score);
  // the test runs, one per sequence of the test rows: teacher forced over the rows, free over the
  // warm-up and the horizon; runs [0, S) one step, then [free_first, free_first + S) free
  const auto segments = sequence_segments(b.sequence_starts, c.test_begin, c.test_end);
  const std::size_t S = segments.size();
  std::vector<esn::EvalRun> eval_runs;
  std::int64_t test_steps = 0;
  auto add_runs = [&](esn::RunMode mode, bool horizon) {
    for (const auto& [a, e] : segments) {
      esn::EvalRun er;
      er.seq = test;
      er.t_begin = a;
      er.t_end = horizon ? a + c.warmup + c.horizon : e - 1;
      er.warmup = c.warmup;
      er.mode = mode;
      er.run_id = 1 + static_cast<std::uint64_t>(eval_runs.size() % S);
      eval_runs.push_back(er);
      test_steps += er.t_end - a + 1;
    }
  };
  if (one_step) add_runs(esn::RunMode::kTeacherForced, false);
  if (free) add_runs(esn::RunMode::kFree, c.horizon > 0);
  const std::size_t free_first = one_step ? S : 0;
  const std::int64_t P = c.points(), trials = P * c.seeds;
  // the reservoirs of a batch, in parallel: first one per shape not seen yet (its radius
  // computed), then the rest with each seed's Wres radius computed once per shape (per process)
  std::map<esn::UnscaledKey, double> radius;
  auto build_batch = [&](const std::vector<esn::ReservoirParams>& params) {
    const std::size_t K = params.size();
    std::vector<esn::Reservoir> res(K);
    std::vector<std::size_t> first, rest;
    std::map<esn::UnscaledKey, std::size_t> claimed;
    for (std::size_t k = 0; k < K; ++k) {
      const esn::UnscaledKey key(params[k]);
      if (radius.count(key) || claimed.count(key)) rest.push_back(k);
      else claimed[key] = k, first.push_back(k);
    }
    env.ctx->parallel_for(first.size(), [&](std::size_t i) { res[first[i]] = esn::build_reservoir(params[first[i]]); });
    for (std::size_t k : first) radius[esn::UnscaledKey(params[k])] = res[k].unscaled_radius;
    env.ctx->parallel_for(rest.size(), [&](std::size_t i) {
      const std::size_t k = rest[i];
      res[k] = esn::build_reservoir(params[k], radius.at(esn::UnscaledKey(params[k])));
    });
    return res;
  };
  Json board = Json::array();
  const std::string& rank_by = c.scores.front();
  // the batches: the points of one readout λ (in the order λ first appears), batch_points at a
  // time; over several MPI ranks (and no batch_points asked for) guided: each batch a share
  // 1 / (2 ranks) of the points not yet in a batch, at most batch_points, so that the batches
  // shrink towards the end (handed out largest first, the last ones small enough that the ranks
  // finish together) while most points still run in large batches. The numbers do not depend on
  // the batching.
  Farm here;
  Farm& farm = env.farm ? *env.farm : here;
  // (a resumed run keeps the split of the run it resumes, over any number of ranks)
  Json split = farm.ranks() > 1 && c.batch_points_request == 0 ? farm.ranks() : 1;
  if (farm.coordinator() && env.resume && !env.journal.empty()) {
    const Json head = UnitJournal::header_of(env.journal);
    if (head.contains("ranks_split") && head["ranks_split"].is_number_integer()) split = head["ranks_split"];
  }
  farm.share(split);
  const int split_ranks = std::max(1, split.get<int>());
  const std::size_t per_batch = static_cast<std::size_t>(c.batch_points);
  std::size_t unbatched = static_cast<std::size_t>(P);
  auto next_batch = [&] {
    const std::size_t n = split_ranks > 1 ? std::clamp<std::size_t>((unbatched + 2 * split_ranks - 1) / (2 * split_ranks), 1, per_batch)
                                          : per_batch;
    return n;
  };
  std::vector<std::vector<std::int64_t>> batches;
  {
    std::vector<std::pair<double, std::vector<std::int64_t>>> by_lambda;
    for (std::int64_t p = 0; p < P; ++p) {
      const double lam = c.readout(p).ridge.lambda;
      auto it = std::find_if(by_lambda.begin(), by_lambda.end(), [&](const auto& g) { return g.first == lam; });
      if (it == by_lambda.end()) by_lambda.push_back({lam, {p}});
      else it->second.push_back(p);
    }
    for (const auto& [lam, pts] : by_lambda)
      for (std::size_t i = 0; i < pts.size();) {
        const std::size_t n = std::min(pts.size() - i, next_batch());
        batches.emplace_back(pts.begin() + static_cast<std::ptrdiff_t>(i), pts.begin() + static_cast<std::ptrdiff_t>(i + n));
        i += n;
        unbatched -= n;
      }
  }
  // the units handed out (to MPI ranks, or run here one after the other): one batch each
  std::vector<FarmUnit> units;
  for (std::size_t bi = 0; bi < batches.size(); ++bi) {
    const std::vector<std::int64_t>& batch = batches[bi];
    double cost = 0;
    for (std::int64_t p : batch) cost += c.params(p, 0).size;
    units.push_back({"batch " + std::to_string(bi) + ": " + std::to_string(batch.size()) + " points from point " +
                         std::to_string(batch.front()),
                     cost * c.seeds});
  }
  // one batch: its points' leaderboard entries (the same numbers whatever the batching)
  auto compute = [&](std::size_t bi) -> Json {
    const std::vector<std::int64_t>& batch = batches[bi];
    env.check_cancel();
    const esn::TrainOptions readout = c.readout(batch.front());
    const std::int64_t np = static_cast<std::int64_t>(batch.size());
    const auto t0 = Clock::now();
    const std::size_t K = static_cast<std::size_t>(np * c.seeds);
    std::vector<esn::ReservoirParams> params(K);
    std::vector<Json> values(batch.size());
    for (std::size_t k = 0; k < K; ++k) {
      const std::size_t i = k / static_cast<std::size_t>(c.seeds);
      const int s = static_cast<int>(k % static_cast<std::size_t>(c.seeds));
      params[k] = c.params(batch[i], s, s == 0 ? &values[i] : nullptr);
    }
    std::vector<esn::Reservoir> res = build_batch(params);
    env.check_cancel();
    std::vector<const esn::Reservoir*> ptrs;
    for (const auto& r : res) ptrs.push_back(&r);
    esn::TrainOptions opts = readout;
    opts.cancel = env.cancel;
    // training and test runs in one pass per reservoir (esn::train_evaluate: the numbers of
    // esn::train, then esn::evaluate in double). A trial whose training fails numerically (states
    // that diverge: non-finite Gram sums) is scored non-finite and ranked last, not the end of the
    // sweep: the batch is trained again one reservoir at a time (each trial's numbers do not
    // depend on its batch)
    std::vector<esn::TrainedReadout> tr(K);
    std::vector<esn::EvalResult> ev(K);
    std::vector<std::string> failure(K);
    try {
      tr = esn::train_evaluate(*env.ctx, ptrs, runs, opts, eval_runs, esn::Precision::kDouble, ev);
    } catch (const Error& e) {
      if (e.code() != ErrorCode::kNumerical) throw;
      for (std::size_t k = 0; k < K; ++k) {
        try {
          std::vector<esn::EvalResult> one;
          tr[k] = esn::train_evaluate(*env.ctx, {ptrs[k]}, runs, opts, eval_runs, esn::Precision::kDouble, one).at(0);
          ev[k] = std::move(one.at(0));
        } catch (const Error& e1) {
          if (e1.code() != ErrorCode::kNumerical) throw;
          failure[k] = e1.message();
        }
      }
    }
    env.check_cancel();
    if (env.reservoir_steps) env.reservoir_steps->fetch_add(static_cast<std::int64_t>(K) * (seq.length + test_steps));
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    double batch_units = 0;
    for (const auto& pr : params) batch_units += pr.size;
    Json entries = Json::array();
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const std::int64_t p = batch[i];
      std::map<std::string, std::vector<double>> per_seed;
      std::vector<double> lambdas;
      Json failures = Json::array();
      double units_p = 0;
      for (int s = 0; s < c.seeds; ++s) {
        const std::size_t k = i * static_cast<std::size_t>(c.seeds) + static_cast<std::size_t>(s);
        units_p += params[k].size;
        if (!failure[k].empty()) {
          for (const std::string& sc : c.scores) per_seed[sc].push_back(std::numeric_limits<double>::quiet_NaN());
          lambdas.push_back(std::numeric_limits<double>::quiet_NaN());
          failures.push_back({{"seed", s}, {"message", failure[k]}});
          continue;
        }
        const esn::EvalResult& e = ev[k];
        if (one_step)
          per_seed["one_step_nmse"].push_back(
              esn::compute_errors(stack_rows(e.predictions, 0, S), stack_rows(e.desired, 0, S)).nmse_mean);
        if (free) {
          const Eigen::MatrixXd fp = stack_rows(e.predictions, free_first, S), fd = stack_rows(e.desired, free_first, S);
          for (const std::string& sc : c.scores) {
            if (sc == "free_run_nmse") per_seed[sc].push_back(esn::compute_errors(fp, fd).nmse_mean);
            if (sc == "free_run_valid_time") {  // the mean over the sequences' free runs
              double vt = 0;
              for (std::size_t q = 0; q < S; ++q) {
                const data::ChannelMatrix::RowMajor pr = e.predictions[free_first + q], de = e.desired[free_first + q];
                vt += esn::valid_time(pr.data(), de.data(), static_cast<int>(pr.rows()), static_cast<int>(pr.cols()));
              }
              per_seed[sc].push_back(vt / static_cast<double>(S));
            }
          }
        }
        lambdas.push_back(tr[k].readout.lambda);
      }
      Json metrics = Json::object();
      for (const std::string& sc : c.scores) {
        const Stats st = stats(per_seed[sc]);
        Json ps = Json::array();
        for (double x : per_seed[sc]) ps.push_back(number(x));
        metrics[sc] = {{"mean", number(st.mean)}, {"std", number(st.sd)}, {"n", c.seeds}, {"per_seed", ps}};
      }
      Json entry = {{"point", p}, {"params", values[i]}, {"metrics", metrics},
                    {"lambda_per_seed", lambdas},
                    {"cost", {{"reservoir_steps", static_cast<std::int64_t>(c.seeds) * (seq.length + test_steps)},
                              {"unit_steps", units_p * static_cast<double>(seq.length + test_steps)},
                              {"wall_seconds", seconds * units_p / batch_units}}}};
      if (!failures.empty()) entry["failures"] = failures;  // seeds whose training failed (scored non-finite)
      // "nmse": the first NMSE score (the one the CLI prints)
      for (const std::string& sc : c.scores)
        if (sc != "free_run_valid_time") {
          entry["nmse"] = {{"mean", metrics[sc]["mean"]}, {"std", metrics[sc]["std"]}, {"n", c.seeds}, {"score", sc}};
          entry["nmse_per_seed"] = metrics[sc]["per_seed"];
          break;
        }
      entries.push_back(std::move(entry));
    }
    return entries;
  };
  std::int64_t done = 0;
  auto finished = [&](std::size_t bi, Json entries, const UnitRecord&) {
    for (Json& e : entries) board.push_back(std::move(e));
    done += static_cast<std::int64_t>(batches[bi].size());
    env.report("trials: " + std::to_string(done * c.seeds) + " of " + std::to_string(trials) + " done",
               0.02 + 0.93 * static_cast<double>(done) / static_cast<double>(P));
    // the leaderboard so far, readable while the sweep runs (GET /v1/jobs/{id}/partial); not
    // made when nobody reads it (a copy and sort of the board per batch: rank 0's time over MPI)
    if (!env.partial) return;
    Json partial = board;
    sort_board(partial, rank_by);
    env.publish({{"kind", "sweep"}, {"partial", true}, {"trials_done", done * c.seeds}, {"trials", trials},
                 {"scores", c.scores}, {"leaderboard", partial}});
  };
  env.report("trials: 0 of " + std::to_string(trials) + " done", 0.02);
  std::unique_ptr<UnitJournal> journal;
  if (farm.coordinator() && !env.journal.empty()) {
    Json labels = Json::array();
    for (const FarmUnit& u : units) labels.push_back(u.label);
    journal = std::make_unique<UnitJournal>(env.journal, Json{{"kind", "sweep"}, {"request", c.to_json()}, {"ranks_split", split_ranks}, {"units", labels}},
                                            env.resume);
  }
  run_units(farm, journal.get(), units, compute, finished);
  if (!farm.coordinator()) return {};
  // the best point (the board's first: the best mean of the ranking score, ties to the lower
  // point) trained again alone, the same bits as in its batch, as the stored model
  sort_board(board, rank_by);
  std::int64_t best_point = -1;
  double best = std::numeric_limits<double>::quiet_NaN();
  std::optional<esn::Model> best_model;
  if (!board.empty() && !board[0]["metrics"][rank_by]["mean"].is_null()) {
    best_point = board[0]["point"].get<std::int64_t>();
    best = board[0]["metrics"][rank_by]["mean"].get<double>();
    std::vector<esn::Reservoir> one = build_batch({c.params(best_point, 0)});
    esn::TrainOptions opts = c.readout(best_point);
    opts.cancel = env.cancel;
    esn::TrainedReadout t = esn::train(*env.ctx, {&one[0]}, runs, opts).at(0);
    best_model = esn::Model{std::move(one[0]), t.readout, {}, {}};
  }
  env.report("store", 0.97);
  JobOutput out;
  Json best_json = Json();
  std::vector<std::string> keys;
  for (const SweepDim& d : c.space) keys.push_back(d.key);
  if (best_model) {
    const std::string id = new_id("mdl");
    env.store->write_file(env.store->model_path(id), [&](const std::string& tmp) { esn::save_model(*best_model, tmp); });
    Json values;
    c.params(best_point, 0, &values);
    TrainJob trained = b;
    trained.readout = c.readout(best_point);
    Json meta = trained_model_meta(trained, l, best_model->reservoir.params, best_model->readout.lambda);
    meta["sweep"] = {{"job", env.job_id}, {"params", values}, {"seed", 0}, {"score", rank_by}};
    env.store->insert_artifact("models", {id, env.job_id, now_seconds(), meta});
    best_json = {{"params", values}, {"score", rank_by}, {rank_by, best}, {"model", id}, {"point", best_point}};
    if (rank_by != "free_run_valid_time") best_json["nmse"] = best;
  }
  out.metrics = {{"points", P}, {"seeds", c.seeds}, {"trials", trials}, {"scores", c.scores}, {"parameters", keys},
                 {"search", c.random ? "random" : "grid"}, {"best", best_json}};
  // a plot: the ranking score of each point by rank
  Json ranks = Json::array(), means = Json::array();
  for (const auto& e : board)
    if (!e["metrics"][rank_by]["mean"].is_null()) ranks.push_back(e["rank"]), means.push_back(e["metrics"][rank_by]["mean"]);
  const bool vt = rank_by == "free_run_valid_time";
  out.result = {{"kind", "sweep"}, {"metrics", out.metrics}, {"leaderboard", board},
                {"arrays", {{"leaderboard", {{"x", ranks}, {"y", means}, {"title", rank_by + " of each point, best first"},
                                              {"x_label", "rank"}, {"y_label", rank_by + " (mean over seeds)"},
                                              {"log_y", !vt}}}}}};
  return out;
}

}  // namespace rcnav::server
