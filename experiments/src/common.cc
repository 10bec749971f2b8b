#include "rcnav/exp/common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include "rcnav/core/size_check.h"
#include "rcnav/esn/estimate.h"

#include "rcnav/exp/experiment.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::exp {

SimulationConfig SimulationConfig::from_json(const Json& j, const std::string& prefix) {
  JsonReader r(j, prefix);
  SimulationConfig s;
  r.get("steps", s.steps);
  r.get("episodes", s.episodes);
  r.finish();
  check_size(r.field("steps"), static_cast<double>(s.steps), 0, kMaxSteps);
  check_size(r.field("episodes"), s.episodes, 0, kMaxEpisodes);
  if ((s.steps > 0) == (s.episodes > 0)) throw Error(prefix, "give exactly one of \"steps\" and \"episodes\"");
  return s;
}

Json SimulationConfig::to_json() const {
  return episodes > 0 ? Json{{"episodes", episodes}} : Json{{"steps", steps}};
}

double PreprocessConfig::factor() const {
  return decimate   ? decimate_options.factor
         : resample ? static_cast<double>(resample_options.q) / resample_options.p
                    : 1.0;
}

Json PreprocessConfig::to_json() const {
  Json j = Json::object();
  if (noise) {
    const data::SensorNoiseOptions& n = noise_options;
    j["noise"] = {{"distance_sigma", n.distance_sigma}, {"colour_sigma", n.colour_sigma},
                  {"contact_sigma", n.contact_sigma},   {"clip", n.clip},
                  {"first_step", n.first_step}};
    if (n.seed) j["noise"]["seed"] = *n.seed;
  }
  if (resample) {
    const data::DatasetResampleOptions& r = resample_options;
    j["resample"] = {{"p", r.p},
                     {"q", r.q},
                     {"per_episode", r.per_episode},
                     {"unwrap_heading", r.unwrap_heading},
                     {"half_length_factor", r.filter.half_length_factor},
                     {"kaiser_beta", r.filter.kaiser_beta},
                     {"filter", r.causal ? "causal" : "matlab"}};
  }
  if (decimate) j["decimate"] = {{"factor", decimate_options.factor}, {"phase", decimate_options.phase}};
  return j;
}

PreprocessConfig PreprocessConfig::from_json(const Json& j, const std::string& prefix) {
  JsonReader r(j, prefix);
  PreprocessConfig p;
  if (const Json* n = r.find("noise")) {
    p.noise = true;
    p.noise_options = data::sensor_noise_options_from_json(*n, r.field("noise"));
  }
  if (const Json* s = r.find("resample")) {
    p.resample = true;
    p.resample_options = data::resample_options_from_json(*s, r.field("resample"));
  }
  if (const Json* d = r.find("decimate")) {
    JsonReader dr(*d, r.field("decimate"));
    p.decimate = true;
    p.decimate_options.factor = dr.required<int>("factor");
    dr.get("phase", p.decimate_options.phase);
    dr.finish();
    check_size(dr.field("factor"), p.decimate_options.factor, 1, kMaxDecimateFactor);
    if (p.decimate_options.phase < 0 || p.decimate_options.phase >= p.decimate_options.factor)
      throw Error(dr.field("phase"), "must be in [0, factor)");
  }
  r.finish();
  if (p.resample && p.decimate) throw Error(prefix, "give \"resample\" or \"decimate\", not both");
  return p;
}

std::vector<data::Dataset> simulate_datasets(const sim::Environment& env, const SimulationConfig& s,
                                            std::uint64_t master_seed, int count, ExecutionContext& ctx) {
  sim::SimulateOptions o;
  o.seed = run_seed(master_seed, kPurposeSimulation, 0);
  o.steps = s.steps;
  o.episodes = s.episodes;
  o.robots = count;
  o.first_robot_id = 0;
  return sim::simulate(env, o, ctx);
}

data::Dataset preprocess(const data::Dataset& raw, const PreprocessConfig& pp, std::uint64_t master_seed,
                        ExecutionContext& ctx) {
  data::Dataset ds = raw;
  if (pp.noise) {
    data::SensorNoiseOptions n = pp.noise_options;
    if (!n.seed) n.seed = run_seed(master_seed, kPurposeNoise, static_cast<std::uint64_t>(raw.robot));
    data::add_sensor_noise(ds, n, &ctx);
  }
  if (pp.resample) return data::resample_dataset(ds, pp.resample_options, &ctx);
  if (pp.decimate) return data::decimate(ds, pp.decimate_options);
  return ds;
}

esn::ReservoirParams reservoir_from_json(const Json& j, const std::string& prefix) {
  if (!j.is_object()) throw Error(prefix, "expected an object");
  for (const char* k : {"inputs", "outputs", "feedback", "seed"})
    if (j.contains(k)) throw Error(join_field(prefix, k), "is set by the experiment kind; remove it");
  return esn::ReservoirParams::from_json(j, prefix);
}

Json reservoir_to_json(const esn::ReservoirParams& p) {
  Json j = p.to_json();
  for (const char* k : {"inputs", "outputs", "feedback", "seed"}) j.erase(k);
  return j;
}

std::vector<esn::Reservoir> build_reservoirs(const esn::ReservoirParams& base, int runs, std::uint64_t master_seed,
                                             ExecutionContext& ctx) {
  std::vector<esn::Reservoir> out(static_cast<std::size_t>(runs));
  ctx.parallel_for(out.size(), [&](std::size_t r) {
    esn::ReservoirParams p = base;
    p.seed = run_seed(master_seed, kPurposeReservoir, r);
    out[r] = esn::build_reservoir(p);
  });
  return out;
}

std::vector<const esn::Reservoir*> pointers(const std::vector<esn::Reservoir>& rs) {
  std::vector<const esn::Reservoir*> p;
  p.reserve(rs.size());
  for (const auto& r : rs) p.push_back(&r);
  return p;
}

void read_step_split(const Json& j, const std::string& field, int* train, int* test, int* washout) {
  JsonReader s(j, field);
  s.get("train", *train);
  s.get("test", *test);
  s.get("washout", *washout);
  s.finish();
  check_size(s.field("train"), *train, 10, kMaxSplitSamples);
  check_size(s.field("test"), *test, 1, kMaxSplitSamples);
  if (*washout < 0) throw Error(s.field("washout"), "must be >= 0");
}

void check_split(const SimulationConfig& sim, const PreprocessConfig& pp, const esn::ReadoutOptions& readout,
                 int train, int test, int washout) {
  int folds = readout.cv.lambdas.empty() ? 1 : readout.cv.folds;
  if (train / folds <= washout + 10)
    throw Error("split.washout", "each of the " + std::to_string(folds) +
                                     " training segments must be longer than the washout + 10 samples");
  const double factor = pp.factor();
  double samples = std::floor(static_cast<double>(sim.steps) / factor);
  if (samples < train + test + 1)
    throw Error("simulation.steps", "gives about " + std::to_string(static_cast<long long>(samples)) +
                                        " samples; split.train + split.test + 1 = " +
                                        std::to_string(train + test + 1) + " are needed");
}

int cost_workers(const Experiment& e) {
  return e.threads > 0 ? e.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

Cost data_cost(const sim::Environment& env, const SimulationConfig& s, const PreprocessConfig& pp, double robots,
               double steps) {
  const std::string field = s.episodes > 0 ? "simulation.episodes" : "simulation.steps";
  Cost c = sim::estimate_simulate(env, robots, steps, field);
  const double raw_bytes = robots * steps * data::kDatasetBytesPerRow;
  const double rows = robots * steps / pp.factor();
  if (pp.noise) {
    c.add_work("preprocessing.noise", robots * steps * 3 * sim::kSensors * 30.0);
    c.add_bytes(field, raw_bytes);  // the noisy copy beside the recording
  }
  if (pp.resample) {
    // every real channel (3 x 17 + 4) through a polyphase filter of 2·n·max(p, q) + 1 taps
    const data::DatasetResampleOptions& r = pp.resample_options;
    const double taps = 2.0 * r.filter.half_length_factor * std::max(r.p, r.q) + 1.0;
    c.add_work("preprocessing.resample.q", rows * (taps / r.p) * 2.0 * (3 * sim::kSensors + 4) + taps * 50.0);
    c.add_bytes("preprocessing.resample.q", taps * 8.0);  // the filter
    // the channel columns being filtered, in and out, on the threads (measured: a localisation
    // run of 1,000,000 steps with noise and q = 30 peaked at 929 MB; estimated 952 MB)
    c.add_bytes(field, 4.0 * robots * steps * 8.0);
  }
  if (pp.resample || pp.decimate) c.add_bytes(field, rows * data::kDatasetBytesPerRow);
  return c;
}

Cost reservoir_cost(const esn::ReservoirParams& p, int reservoirs, int workers, const esn::ReadoutOptions& readout,
                    double train_rows, int train_runs, double test_rows, const std::string& rows_field) {
  esn::RunShape shape = esn::RunShape::of(p, reservoirs, workers, train_rows, train_runs);
  shape.rows_field = rows_field;
  Cost c = esn::estimate_build(shape);
  Cost train = esn::estimate_train(shape, esn::TrainOptions(readout));
  shape.rows = test_rows;
  Cost test = esn::estimate_run(shape, readout.features, readout.precision);
  train.then(test);
  c += train;  // the reservoirs are held while they train and run
  return c;
}

Cost recorded_run_cost(const Experiment& e, const sim::Environment& env, const SimulationConfig& sim,
                       const PreprocessConfig& pp, const esn::ReservoirParams& p, const esn::ReadoutOptions& readout,
                       double train_rows, double test_rows, const std::string& rows_field) {
  Cost c = data_cost(env, sim, pp, 1, static_cast<double>(sim.steps));
  const int segments = readout.cv.lambdas.empty() ? 1 : readout.cv.folds;
  c += reservoir_cost(p, e.runs, cost_workers(e), readout, train_rows, segments, test_rows, rows_field);
  return c;
}

Json compact(const double* v, std::size_t n, int digits) {
  Json a = Json::array();
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) {
      a.push_back(nullptr);
      continue;
    }
    char b[40];
    std::snprintf(b, sizeof b, "%.*g", digits, v[i]);
    a.push_back(std::strtod(b, nullptr));
  }
  return a;
}
Json compact(const std::vector<double>& v, int digits) { return compact(v.data(), v.size(), digits); }

std::vector<double> column(const double* data, std::size_t rows, std::size_t cols, std::size_t c) {
  std::vector<double> out(rows);
  for (std::size_t i = 0; i < rows; ++i) out[i] = data[i * cols + c];
  return out;
}

}  // namespace rcnav::exp
