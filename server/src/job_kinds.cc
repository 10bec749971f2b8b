// The registry of job kinds, parsing and admission of a request, and the kinds that are not
// about models: simulate and experiment (train / evaluate / dream in model_jobs.cc, every kind's
// cost in job_cost.cc).
#include "rcnav/server/job_kinds.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/server/job_configs.h"
#include "rcnav/data/dataset_io.h"
#include "rcnav/sim/environment.h"
#include "rcnav/data/preprocess.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::server {

void JobEnv::check_cancel() const {
  if (cancel && cancel->load(std::memory_order_relaxed)) throw Error(ErrorCode::kCancelled, "", "job cancelled");
}

std::vector<double> thin(const std::vector<double>& v, std::size_t max_points) {
  if (v.size() <= max_points || max_points < 2) return v;
  std::size_t k = (v.size() + max_points - 2) / (max_points - 1);
  std::vector<double> out;
  out.reserve(v.size() / k + 2);
  for (std::size_t i = 0; i < v.size(); i += k) out.push_back(v[i]);
  if ((v.size() - 1) % k != 0) out.push_back(v.back());
  return out;
}

void check_limit(const std::string& field, double value, double limit, const std::string& what) {
  if (value > limit) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "is %.17g; the server's limit is %.17g %s", value, limit, what.c_str());
    throw Error(ErrorCode::kLimit, field, buf);
  }
}

// ---- the registry -------------------------------------------------------------------------------

namespace {

// The typed config C of one kind behind the JobRequest handle.
template <class C>
class TypedJob final : public JobRequest {
 public:
  explicit TypedJob(C c) : c_(std::move(c)) {}
  const std::string& kind() const override {
    static const std::string name = C::kName;
    return name;
  }
  Json to_json() const override { return c_.to_json(); }
  Cost cost() const override { return c_.cost(); }
  JobOutput run(const JobEnv& env) const override { return server::run(c_, env); }

 private:
  C c_;
};

template <class C>
JobKind kind_entry(std::string summary, std::function<Json()> schema, std::vector<std::string> required) {
  return {C::kName, std::move(summary),
          [](const Json& body, const JobContext& ctx) -> JobRequestPtr {
            return std::make_shared<TypedJob<C>>(C::from_json(body, ctx));
          },
          std::move(schema), std::move(required)};
}

// OpenAPI property schemas
Json type(const char* t) { return {{"type", t}}; }
Json strings() { return {{"type", "array"}, {"items", type("string")}}; }
Json state_noise_schema() {
  return {{"type", "boolean"},
          {"default", false},
          {"description", "run with the model's state noise as in its training (default: noise-free)"}};
}

Json arrays_schema() {
  return {{"type", "string"}, {"enum", {"thinned", "full"}},
          {"description", "thinned (default): at most 4000 points per series in the result, the thinning stated in "
                          "its \"thinning\"; full: also every row, stored as a table dataset (result full_arrays: its "
                          "id and .npz download)"}};
}

}  // namespace

const std::vector<JobKind>& job_kinds() {
  static const std::vector<JobKind> kinds = {
      kind_entry<SimulateJob>(
          "robots in a bundled environment; one stored dataset per robot",
          [] {
            return Json{{"environment", type("string")}, {"seed", type("integer")},  {"steps", type("integer")},
                        {"episodes", type("integer")},   {"robots", type("integer")}, {"sensor_noise", type("boolean")}};
          },
          {"environment"}),
      kind_entry<TrainJob>(
          "a reservoir and a ridge readout on a stored dataset; a stored model",
          [] {
            return Json{{"dataset", type("string")}, {"inputs", strings()},  {"outputs", strings()},
                        {"reservoir", type("object")}, {"readout", type("object")}, {"washout", type("integer")},
                        {"begin", type("integer")},  {"end", type("integer")}};
          },
          {"dataset"}),
      kind_entry<SweepJob>(
          "trials over a search space (a grid or a seeded random search of reservoir and readout parameters) x "
          "replicate seeds on a dataset, scored on held-out rows: a leaderboard and the best model",
          [] {
            Json range = {{"type", "object"},
                          {"properties", {{"from", type("number")}, {"to", type("number")}, {"num", type("integer")},
                                          {"log", type("boolean")}}},
                          {"required", {"from", "to"}}};
            Json grid = {{"type", "object"},
                         {"description", "field -> a list of values or a range {from, to, num, log}: size, spectral_radius, "
                                         "leak_rate, connectivity, bias, bias_scale, state_noise, input.scale, "
                                         "feedback_weights.scale, readout.ridge.lambda; or a list of names: input.kind, "
                                         "feedback_weights.kind, distribution, activation"},
                         {"additionalProperties",
                          {{"oneOf", {Json{{"type", "array"}, {"items", type("number")}},
                                      Json{{"type", "array"}, {"items", type("string")}}, range}}}}};
            Json score = {{"type", "string"}, {"enum", {"one_step_nmse", "free_run_nmse", "free_run_valid_time"}}};
            return Json{{"dataset", type("string")}, {"inputs", strings()}, {"outputs", strings()},
                        {"reservoir", type("object")}, {"readout", type("object")}, {"washout", type("integer")},
                        {"begin", type("integer")}, {"end", type("integer")}, {"grid", grid},
                        {"search", {{"type", "string"}, {"enum", {"grid", "random"}}}}, {"samples", type("integer")},
                        {"search_seed", type("integer")},
                        {"seeds", type("integer")}, {"test_begin", type("integer")}, {"test_end", type("integer")},
                        {"mode", {{"type", "string"}, {"enum", {"teacher_forced", "free"}}}},
                        {"scores", {{"type", "array"}, {"items", score}}}, {"horizon", type("integer")},
                        {"warmup", type("integer")}, {"batch_points", type("integer")}};
          },
          {"dataset", "grid"}),
      kind_entry<EvaluateJob>(
          "a stored model on a stored dataset: metrics and predictions",
          [] {
            return Json{{"model", type("string")},
                        {"dataset", type("string")},
                        {"mode", {{"type", "string"}, {"enum", {"teacher_forced", "free"}}}},
                        {"warmup", type("integer")},
                        {"begin", type("integer")},
                        {"end", type("integer")},
                        {"broken_sensors",
                         {{"type", "array"}, {"items", {{"type", "integer"}, {"minimum", 0}, {"maximum", 16}}}}},
                        {"state_noise", state_noise_schema()}, {"arrays", arrays_schema()}};
          },
          {"model", "dataset"}),
      kind_entry<DreamJob>(
          "a stored model teacher-forced through a prefix of a dataset, then free-running",
          [] {
            return Json{{"model", type("string")}, {"dataset", type("string")}, {"prefix", type("integer")},
                        {"steps", type("integer")}, {"state_noise", state_noise_schema()}, {"arrays", arrays_schema()}};
          },
          {"model", "dataset"}),
      kind_entry<ExperimentJob>(
          "a bundled experiment preset or an inline experiment document",
          [] {
            return Json{{"preset", type("string")},
                        {"config", type("object")},
                        {"runs", {{"type", "integer"}, {"minimum", 1}}},
                        {"source", type("string")}};
          },
          {}),
  };
  return kinds;
}

std::vector<std::string> job_kind_names() {
  std::vector<std::string> names;
  for (const auto& k : job_kinds()) names.push_back(k.name);
  return names;
}

JobRequestPtr parse_job(const Json& body, const JobContext& ctx) {
  if (!body.is_object()) throw Error("body", "expected a JSON object");
  const Json* kind = body.contains("kind") ? &body["kind"] : nullptr;
  if (kind == nullptr) throw Error("kind", "is required");
  const std::string name = json_as<std::string>(*kind, "kind");
  std::string list;
  for (const auto& k : job_kinds()) {
    if (k.name == name) return k.parse(body, ctx);
    list += (list.empty() ? "" : ", ") + k.name;
  }
  throw Error("kind", "unknown job kind '" + name + "' (" + list + ")");
}

void check_cost(const Cost& c, const Limits& limits) {
  char buf[256];
  if (c.work > limits.max_job_work) {
    std::snprintf(buf, sizeof buf,
                  "the job's estimated work is %.3g flop, over the server's limit of %.3g flop (--max-job-work); this "
                  "field contributes %.3g flop",
                  c.work, limits.max_job_work, c.work_by_field.at(c.dominant_work_field()));
    throw Error(ErrorCode::kLimit, c.dominant_work_field(), buf);
  }
  if (c.peak_bytes > limits.max_job_memory) {
    std::snprintf(buf, sizeof buf,
                  "the job's estimated peak memory is %s, over the server's limit of %s (--max-job-memory); this field "
                  "contributes %s",
                  format_bytes(c.peak_bytes).c_str(), format_bytes(limits.max_job_memory).c_str(),
                  format_bytes(c.bytes_by_field.at(c.dominant_memory_field())).c_str());
    throw Error(ErrorCode::kLimit, c.dominant_memory_field(), buf);
  }
}

PreparedJob prepare_job(const Json& body, const Limits& limits, Store& store) {
  PreparedJob p;
  p.request = parse_job(body, JobContext{limits, store});
  p.estimate = p.request->cost();
  check_cost(p.estimate, limits);
  return p;
}

namespace {

// A client-supplied name of a bundled file: [a-z0-9_-]{1,64}, so it can never be a path.
void check_plain_name(const std::string& field, const std::string& s) {
  bool ok = !s.empty() && s.size() <= 64;
  for (char c : s)
    ok = ok && (std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) ||
                c == '_' || c == '-');
  if (!ok) throw Error(field, "must be a name of 1 to 64 characters a-z, 0-9, '_' or '-'");
}

sim::Environment load_bundled_environment(const std::string& field, const std::string& name) {
  check_plain_name(field, name);
  auto names = sim::bundled_environments();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw Error(ErrorCode::kNotFound, field, "no environment named '" + name + "'");
  return sim::load_environment(name);
}

}  // namespace

// ---- experiment ---------------------------------------------------------------------------------

void check_free_run_training_limits(const esn::FreeRunTrainingOptions& o, const Limits& limits,
                                    const std::string& field) {
  // validating every CV candidate's rounds costs about folds x λ count times as much: count it 10x
  const int max_rounds = o.validate_candidates ? limits.max_free_run_rounds / 10 : limits.max_free_run_rounds;
  check_limit(join_field(field, "rounds"), o.rounds, max_rounds,
              o.validate_candidates ? "rounds with validate_candidates" : "rounds");
  if (static_cast<std::int64_t>(o.horizon) > 10LL * o.anchor_every)
    throw Error(ErrorCode::kLimit, join_field(field, "horizon"),
                "may be at most 10 x anchor_every on this server (each round would run more than 10x the training "
                "steps)");
}

void check_experiment_limits(const exp::Experiment& e, const Limits& lim) {
  // the experiment's own hard caps were checked by its parse; these are the server's, on the
  // single options of the typed config (what multiplies them together is the cost's)
  check_limit("config.runs", e.runs, lim.max_runs, "runs");
  if (const exp::SimulationConfig* s = e.config->simulation()) {
    check_limit("config.simulation.steps", static_cast<double>(s->steps), static_cast<double>(lim.max_steps), "steps");
    check_limit("config.simulation.episodes", s->episodes, lim.max_episodes, "episodes");
  }
  if (const esn::ReservoirParams* p = e.config->reservoir())
    check_limit("config.reservoir.size", p->size, lim.max_reservoir_size, "units");
  if (const esn::ReadoutOptions* o = e.config->readout()) {
    if (!o->cv.lambdas.empty()) {
      check_limit("config.readout.cv.lambda_count", static_cast<double>(o->cv.lambdas.size()), lim.max_cv_lambdas,
                  "λ candidates");
      check_limit("config.readout.cv.folds", o->cv.folds, lim.max_cv_folds, "folds");
    }
    check_limit("config.readout.free_run_steps", o->free_run_steps, static_cast<double>(lim.max_steps), "steps");
    check_free_run_training_limits(o->free_run_training, lim, "config.readout.free_run_training");
  }
}

namespace {

Json load_preset(const std::string& name) {
  check_plain_name("preset", name);
  std::filesystem::path p = std::filesystem::path(exp::experiments_dir()) / (name + ".json");
  std::error_code ec;
  if (name == "reproduce" || !std::filesystem::is_regular_file(p, ec))
    throw Error(ErrorCode::kNotFound, "preset", "no experiment preset named '" + name + "'");
  try {
    return exp::read_experiment(p.string());
  } catch (const Error& e) {
    throw Error(e.code(), join_field("preset", e.field()), e.message());
  }
}

// An inline experiment names its environments as bundled names only: the experiment readers
// also take a file path (for the command line), which would let a client make the server read
// any file and quote its first bytes in the parse error.
void check_bundled_environments(const Json& j, const std::string& path) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string f = join_field(path, it.key());
      if (it.key() == "environment" && it->is_string()) load_bundled_environment(f, it->get<std::string>());
      else if (it.key() == "environments" && it->is_array())
        for (std::size_t i = 0; i < it->size(); ++i) {
          if ((*it)[i].is_string()) load_bundled_environment(index_field(f, i), (*it)[i].get<std::string>());
        }
      else check_bundled_environments(*it, f);
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) check_bundled_environments(j[i], index_field(path, i));
  }
}

}  // namespace

ExperimentJob ExperimentJob::from_json(const Json& body, const JobContext& ctx) {
  JsonReader r(body, "");
  r.find("kind");
  ExperimentJob c;
  const Json* preset = r.find("preset");
  const Json* inline_cfg = r.find("config");
  if ((preset == nullptr) == (inline_cfg == nullptr)) throw Error("preset", "give exactly one of 'preset' and 'config'");
  Json config;
  std::string field = "config";
  if (preset) {
    std::string name = json_as<std::string>(*preset, "preset");
    config = load_preset(name);
    c.source = "preset:" + name;
    field = "preset";
  } else {
    if (!inline_cfg->is_object()) throw Error("config", "expected an object");
    check_bundled_environments(*inline_cfg, "config");
    config = *inline_cfg;
    c.source = "inline";
  }
  if (const Json* s = r.find("source")) {  // the label of a stored request
    if (preset) throw Error("source", "is set by the server for a preset");
    c.source = json_as<std::string>(*s, "source");
    if (c.source.empty() || c.source.size() > 100) throw Error("source", "must be 1 to 100 characters");
  }
  if (const Json* runs = r.find("runs")) {
    int n = json_as<int>(*runs, "runs");
    if (n < 1) throw Error("runs", "must be >= 1");
    check_limit("runs", n, ctx.limits.max_runs, "runs");
    config["runs"] = n;
  }
  r.finish();
  config["threads"] = 0;  // the worker's context decides
  try {
    c.experiment = exp::Experiment::parse(config);  // parsing is validation
  } catch (const Error& e) {
    throw Error(e.code(), join_field(field, e.field()), e.message());
  }
  check_experiment_limits(c.experiment, ctx.limits);
  return c;
}

Json ExperimentJob::to_json() const {
  return {{"kind", kName}, {"source", source}, {"config", experiment.to_json()}};
}

Cost ExperimentJob::cost() const { return experiment_cost(experiment); }

JobOutput run(const ExperimentJob& c, const JobEnv& env) {
  exp::RunContext rc;
  rc.ctx = env.ctx;
  rc.cancel = env.cancel;
  rc.progress = env.progress;
  Json res = exp::run_experiment(c.experiment, rc);
  JobOutput out;
  out.metrics = res.value("metrics", Json::object());
  out.result = std::move(res);
  return out;
}

// ---- simulate -----------------------------------------------------------------------------------

SimulateJob SimulateJob::from_json(const Json& body, const JobContext& ctx) {
  const Limits& lim = ctx.limits;
  JsonReader r(body, "");
  r.find("kind");
  SimulateJob c;
  c.environment = r.required<std::string>("environment");
  load_bundled_environment("environment", c.environment);
  r.get("seed", c.seed);
  r.get("episodes", c.episodes);
  r.get("robots", c.robots);
  if (c.robots < 1) throw Error("robots", "must be >= 1");
  check_limit("robots", c.robots, lim.max_robots, "robots");
  if (c.episodes < 0) throw Error("episodes", "must be >= 0");
  check_limit("episodes", c.episodes, lim.max_episodes, "episodes");
  // with episodes the steps are a cap per robot, by default as many as the limits allow
  const std::int64_t per_robot = std::min<std::int64_t>(lim.max_steps, lim.max_total_steps / c.robots);
  c.steps = c.episodes > 0 ? per_robot : 20000;
  r.get("steps", c.steps);
  r.get("sensor_noise", c.sensor_noise);
  r.finish();
  if (c.steps < 1) throw Error("steps", "must be >= 1");
  check_limit("steps", static_cast<double>(c.steps), static_cast<double>(lim.max_steps), "steps");
  if (c.steps * c.robots > lim.max_total_steps)
    throw Error(ErrorCode::kLimit, "steps",
                "robots x steps is " + std::to_string(c.steps * c.robots) + "; the server's limit is " +
                    std::to_string(lim.max_total_steps) + " rows");
  return c;
}

Json SimulateJob::to_json() const {
  return {{"kind", kName}, {"environment", environment}, {"seed", seed},    {"steps", steps},
          {"episodes", episodes}, {"robots", robots},     {"sensor_noise", sensor_noise}};
}

namespace {

// the datasets of a finished simulation: written, stored, summarised
JobOutput store_simulation(const SimulateJob& c, sim::Simulation& simulation, const JobEnv& env) {
  JobOutput out;
  Json ids = Json::array(), trajectories = Json::array();
  std::int64_t total_rows = 0, captures = 0, eps = 0;
  for (int r = 0; r < c.robots; ++r) {
    env.check_cancel();
    data::Dataset ds = simulation.take_dataset(r);
    ds.robot = r;
    if (c.sensor_noise) data::add_sensor_noise(ds, {}, env.ctx);
    std::string id = new_id("ds");
    std::string path = env.store->dataset_path(id);
    env.store->write_file(path, [&](const std::string& tmp) { data::write_dataset(ds, tmp, data::DatasetFormat::kNpz); });
    Json meta = {{"environment", ds.environment}, {"seed", ds.seed}, {"robot", r},
                 {"steps", ds.steps()}, {"sample_period", ds.sample_period},
                 {"episodes", simulation.episodes(r)}, {"captures", simulation.captures(r)},
                 {"sensor_noise", c.sensor_noise}};
    env.store->insert_artifact("datasets", {id, env.job_id, now_seconds(), meta});
    ids.push_back(id);
    total_rows += static_cast<std::int64_t>(ds.steps());
    captures += simulation.captures(r);
    eps += simulation.episodes(r);
    trajectories.push_back({{"robot", r}, {"dataset", id}, {"x", thin(ds.x, 4000)}, {"y", thin(ds.y, 4000)}});
  }
  out.metrics = {{"robots", c.robots}, {"steps", total_rows}, {"captures", captures}, {"episodes", eps}};
  out.result = {{"kind", "simulate"},
                {"datasets", ids},
                {"metrics", out.metrics},
                {"environment", environment_json(c.environment)},
                {"arrays", {{"trajectories", trajectories}}}};
  return out;
}

}  // namespace

JobOutput run(const SimulateJob& c, const JobEnv& env) {
  sim::Environment e = sim::load_environment(c.environment);
  std::vector<sim::RobotSpec> specs(c.robots);
  for (int r = 0; r < c.robots; ++r) {
    specs[r].seed = c.seed;
    specs[r].robot_id = static_cast<std::uint64_t>(r);
    specs[r].max_episodes = c.episodes;
  }
  sim::Simulation simulation({e}, specs);
  // step in chunks, polling the cancel flag and reporting progress between them
  const std::int64_t chunk = 2000;
  std::int64_t done_steps = 0;
  auto all_done = [&] {
    for (int r = 0; r < c.robots; ++r)
      if (!simulation.done(r)) return false;
    return true;
  };
  while (done_steps < c.steps && !all_done()) {
    env.check_cancel();
    std::int64_t n = std::min(chunk, c.steps - done_steps);
    simulation.step(*env.ctx, n);
    done_steps += n;
    if (env.sim_steps) env.sim_steps->fetch_add(n * c.robots, std::memory_order_relaxed);
    double f = c.episodes > 0 ? double(std::min(simulation.episodes(0), c.episodes)) / c.episodes
                              : double(done_steps) / double(c.steps);
    env.report("simulate", 0.9 * f);
  }
  if (c.episodes > 0 && !all_done())
    throw Error(ErrorCode::kLimit, "episodes", "the robots did not finish their episodes within the step limit");
  env.report("store", 0.9);
  return store_simulation(c, simulation, env);
}

Json environment_json(const std::string& name) {
  sim::Environment e = load_bundled_environment("environment", name);
  const sim::World& w = e.world;
  Json walls = Json::array(), objects = Json::array(), locations = Json::array();
  for (const auto& wall : w.walls())
    walls.push_back({{"x0", wall.a.x}, {"y0", wall.a.y}, {"x1", wall.b.x}, {"y1", wall.b.y}, {"hue", wall.hue}});
  for (const auto& o : w.objects()) {
    Json j = {{"name", o.name}, {"hue", o.hue}, {"class", o.cls == sim::ObjectClass::kTarget ? "target" : "obstacle"},
              {"visible", o.visible}, {"blinks", o.blinks}};
    if (o.shape == sim::Shape::kCircle) {
      j["shape"] = "circle";
      j["cx"] = o.centre.x;
      j["cy"] = o.centre.y;
      j["r"] = o.radius;
    } else {
      j["shape"] = "box";
      j["x0"] = o.lo.x;
      j["y0"] = o.lo.y;
      j["x1"] = o.hi.x;
      j["y1"] = o.hi.y;
    }
    objects.push_back(j);
  }
  for (const auto& l : w.locations()) locations.push_back({{"id", l.id}, {"x", l.p.x}, {"y", l.p.y}});
  return {{"name", e.name},
          {"description", e.description},
          {"bounds", {{"x_min", w.lo().x}, {"y_min", w.lo().y}, {"x_max", w.hi().x}, {"y_max", w.hi().y}}},
          {"protocol", sim::protocol_name(e.protocol.kind)},
          {"start", {{"x", e.protocol.start.x}, {"y", e.protocol.start.y}, {"heading", e.protocol.start.heading}}},
          {"walls", walls},
          {"objects", objects},
          {"locations", locations}};
}

}  // namespace rcnav::server
