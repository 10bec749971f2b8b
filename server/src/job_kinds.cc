// The job kinds: request validation at submission and the work on a worker (experiment,
// simulate here; train / evaluate / dream in model_jobs.cc).
#include "rcnav/server/job_kinds.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "rcnav/esn/trainer.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/sim/dataset_io.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/preprocess.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::server {

void JobEnv::check_cancel() const {
  if (cancel && cancel->load(std::memory_order_relaxed)) throw Error(ErrorCode::kCancelled, "", "job cancelled");
}

std::vector<std::string> job_kind_names() { return {"simulate", "train", "evaluate", "dream", "experiment"}; }

std::vector<double> thin(const std::vector<double>& v, std::size_t max_points) {
  if (v.size() <= max_points || max_points < 2) return v;
  std::size_t k = (v.size() + max_points - 2) / (max_points - 1);
  std::vector<double> out;
  out.reserve(v.size() / k + 2);
  for (std::size_t i = 0; i < v.size(); i += k) out.push_back(v[i]);
  if ((v.size() - 1) % k != 0) out.push_back(v.back());
  return out;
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
  if (o.rounds > max_rounds)
    throw Error(ErrorCode::kLimit, join_field(field, "rounds"),
                "exceeds the server's limit of " + std::to_string(max_rounds) + " rounds" +
                    (o.validate_candidates ? " with validate_candidates" : ""));
  if (static_cast<std::int64_t>(o.horizon) > 10LL * o.anchor_every)
    throw Error(ErrorCode::kLimit, join_field(field, "horizon"),
                "may be at most 10 x anchor_every on this server (each round would run more than 10x the training "
                "steps)");
}

namespace {

// Caps an experiment against the limits: runs, every "size" inside a "reservoir" object, every
// "steps", and every "free_run_training" object.
void check_experiment_limits(const Json& cfg, const Limits& limits, const std::string& path) {
  if (cfg.is_object()) {
    for (const auto& [k, v] : cfg.items()) {
      std::string f = join_field(path, k);
      if (k == "free_run_training" && v.is_object())
        check_free_run_training_limits(esn::FreeRunTrainingOptions::from_json(v, f), limits, f);
      if (k == "reservoir" && v.is_object() && v.contains("size") && v["size"].is_number() &&
          v["size"].get<double>() > limits.max_reservoir_size)
        throw Error(ErrorCode::kLimit, join_field(f, "size"),
                    "exceeds the server's limit of " + std::to_string(limits.max_reservoir_size) + " units");
      if ((k == "steps" || k == "train_steps" || k == "test_steps") && v.is_number() &&
          v.get<double>() > static_cast<double>(limits.max_steps))
        throw Error(ErrorCode::kLimit, f, "exceeds the server's limit of " + std::to_string(limits.max_steps) + " steps");
      check_experiment_limits(v, limits, f);
    }
  } else if (cfg.is_array()) {
    for (std::size_t i = 0; i < cfg.size(); ++i) check_experiment_limits(cfg[i], limits, index_field(path, i));
  }
}

Json prepare_experiment(JsonReader& r, const Limits& limits) {
  Json cfg;
  const Json* preset = r.find("preset");
  const Json* inline_cfg = r.find("config");
  if ((preset == nullptr) == (inline_cfg == nullptr)) throw Error("preset", "give exactly one of 'preset' and 'config'");
  std::string source;
  if (preset) {
    std::string name = json_as<std::string>(*preset, "preset");
    check_plain_name("preset", name);
    std::filesystem::path p = std::filesystem::path(exp::experiments_dir()) / (name + ".json");
    if (name == "reproduce" || !std::filesystem::is_regular_file(p))
      throw Error(ErrorCode::kNotFound, "preset", "no experiment preset named '" + name + "'");
    try {
      cfg = exp::load_experiment(p.string());
    } catch (const Error& e) {
      throw Error(e.code(), join_field("preset", e.field()), e.message());
    }
    source = "preset:" + name;
  } else {
    if (!inline_cfg->is_object()) throw Error("config", "expected an object");
    cfg = *inline_cfg;
    try {
      exp::validate_experiment(cfg);
    } catch (const Error& e) {
      throw Error(e.code(), join_field("config", e.field()), e.message());
    }
    source = "inline";
  }
  if (const Json* runs = r.find("runs")) {
    int n = json_as<int>(*runs, "runs");
    if (n < 1) throw Error("runs", "must be >= 1");
    cfg["runs"] = n;
  }
  int runs = cfg.value("runs", 1);
  if (runs > limits.max_runs)
    throw Error(ErrorCode::kLimit, "runs", "exceeds the server's limit of " + std::to_string(limits.max_runs) + " runs");
  check_experiment_limits(cfg, limits, "config");
  cfg["threads"] = 0;  // the worker's context decides
  r.finish();
  return Json{{"kind", "experiment"}, {"source", source}, {"config", cfg}};
}

JobOutput run_experiment_job(const Json& req, const JobEnv& env) {
  exp::RunContext rc;
  rc.ctx = env.ctx;
  rc.cancel = env.cancel;
  rc.progress = env.progress;
  Json res = exp::run_experiment(req.at("config"), rc);
  JobOutput out;
  out.metrics = res.value("metrics", Json::object());
  out.result = std::move(res);
  return out;
}

// ---- simulate -----------------------------------------------------------------------------------

Json prepare_simulate(JsonReader& r, const Limits& limits) {
  Json req = {{"kind", "simulate"}};
  std::string env = r.required<std::string>("environment");
  load_bundled_environment("environment", env);
  req["environment"] = env;
  req["seed"] = r.get_or<std::uint64_t>("seed", 1);
  std::int64_t steps = r.get_or<std::int64_t>("steps", 0);
  int episodes = r.get_or<int>("episodes", 0);
  int robots = r.get_or<int>("robots", 1);
  bool noise = r.get_or<bool>("sensor_noise", false);
  r.finish();
  if (steps < 0) throw Error("steps", "must be >= 0");
  if (episodes < 0) throw Error("episodes", "must be >= 0");
  if (steps == 0 && episodes == 0) steps = 20000;
  if (steps > 0 && episodes > 0) throw Error("steps", "give 'steps' or 'episodes', not both");
  if (steps > limits.max_steps)
    throw Error(ErrorCode::kLimit, "steps", "exceeds the server's limit of " + std::to_string(limits.max_steps) + " steps");
  if (robots < 1) throw Error("robots", "must be >= 1");
  if (robots > limits.max_robots)
    throw Error(ErrorCode::kLimit, "robots", "exceeds the server's limit of " + std::to_string(limits.max_robots) + " robots");
  if (steps > 0 && steps * robots > limits.max_total_steps)
    throw Error(ErrorCode::kLimit, "steps",
                "robots x steps exceeds the server's limit of " + std::to_string(limits.max_total_steps) + " rows");
  req["steps"] = steps;
  req["episodes"] = episodes;
  req["robots"] = robots;
  req["sensor_noise"] = noise;
  // with episodes: the per-robot safety cap keeps the whole batch within the row limit
  req["max_steps"] = std::min<std::int64_t>(limits.max_steps, limits.max_total_steps / robots);
  return req;
}

JobOutput run_simulate(const Json& req, const JobEnv& env) {
  sim::Environment e = sim::load_environment(req.at("environment").get<std::string>());
  const std::uint64_t seed = req.at("seed").get<std::uint64_t>();
  const int robots = req.at("robots").get<int>();
  const int episodes = req.at("episodes").get<int>();
  const std::int64_t steps = episodes > 0 ? req.at("max_steps").get<std::int64_t>() : req.at("steps").get<std::int64_t>();
  std::vector<sim::RobotSpec> specs(robots);
  for (int r = 0; r < robots; ++r) {
    specs[r].seed = seed;
    specs[r].robot_id = static_cast<std::uint64_t>(r);
    specs[r].max_episodes = episodes;
  }
  sim::Simulation simulation({e}, specs);
  // step in chunks, polling the cancel flag and reporting progress between them
  const std::int64_t chunk = 2000;
  std::int64_t done_steps = 0;
  auto all_done = [&] {
    for (int r = 0; r < robots; ++r)
      if (!simulation.done(r)) return false;
    return true;
  };
  while (done_steps < steps && !all_done()) {
    env.check_cancel();
    std::int64_t n = std::min(chunk, steps - done_steps);
    simulation.step(*env.ctx, n);
    done_steps += n;
    if (env.sim_steps) env.sim_steps->fetch_add(n * robots, std::memory_order_relaxed);
    double f = episodes > 0 ? double(std::min(simulation.episodes(0), episodes)) / episodes
                            : double(done_steps) / double(steps);
    env.report("simulate", 0.9 * f);
  }
  if (episodes > 0 && !all_done())
    throw Error(ErrorCode::kLimit, "episodes", "the robots did not finish their episodes within the step limit");

  env.report("store", 0.9);
  JobOutput out;
  Json ids = Json::array(), trajectories = Json::array();
  std::int64_t total_rows = 0, captures = 0, eps = 0;
  for (int r = 0; r < robots; ++r) {
    env.check_cancel();
    sim::Dataset ds = simulation.take_dataset(r);
    ds.robot = r;
    if (req.at("sensor_noise").get<bool>()) sim::add_sensor_noise(ds, {}, env.ctx);
    std::string id = new_id("ds");
    std::string path = env.store->dataset_path(id);
    sim::write_dataset(ds, path + ".tmp.npz", sim::DatasetFormat::kNpz);
    std::filesystem::rename(path + ".tmp.npz", path);
    Json meta = {{"environment", ds.environment}, {"seed", ds.seed}, {"robot", r},
                 {"steps", ds.steps()}, {"sample_period", ds.sample_period},
                 {"episodes", simulation.episodes(r)}, {"captures", simulation.captures(r)},
                 {"sensor_noise", req.at("sensor_noise")}};
    env.store->insert_artifact("datasets", {id, env.job_id, now_seconds(), meta});
    ids.push_back(id);
    total_rows += static_cast<std::int64_t>(ds.steps());
    captures += simulation.captures(r);
    eps += simulation.episodes(r);
    trajectories.push_back({{"robot", r}, {"dataset", id}, {"x", thin(ds.x, 4000)}, {"y", thin(ds.y, 4000)}});
  }
  out.metrics = {{"robots", robots}, {"steps", total_rows}, {"captures", captures}, {"episodes", eps}};
  out.result = {{"kind", "simulate"},
                {"datasets", ids},
                {"metrics", out.metrics},
                {"environment", environment_json(req.at("environment").get<std::string>())},
                {"arrays", {{"trajectories", trajectories}}}};
  return out;
}

}  // namespace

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

Json prepare_job(const Json& body, const Limits& limits, Store& store) {
  JsonReader r(body, "");
  std::string kind = r.required<std::string>("kind");
  if (kind == "experiment") return prepare_experiment(r, limits);
  if (kind == "simulate") return prepare_simulate(r, limits);
  if (kind == "train") return prepare_train(r, limits, store);
  if (kind == "evaluate") return prepare_evaluate(r, limits, store);
  if (kind == "dream") return prepare_dream(r, limits, store);
  throw Error("kind", "unknown job kind '" + kind + "' (simulate, train, evaluate, dream, experiment)");
}

JobOutput run_job(const Json& req, const JobEnv& env) {
  const std::string kind = req.at("kind").get<std::string>();
  if (kind == "experiment") return run_experiment_job(req, env);
  if (kind == "simulate") return run_simulate(req, env);
  if (kind == "train") return run_train(req, env);
  if (kind == "evaluate") return run_evaluate(req, env);
  if (kind == "dream") return run_dream(req, env);
  throw Error("kind", "unknown job kind '" + kind + "'");
}

}  // namespace rcnav::server
