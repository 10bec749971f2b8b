#include "rcnav/exp/experiment.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <memory>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "rcnav/core/data_dir.h"
#include "rcnav/core/rng.h"
#include "rcnav/core/size_check.h"
#include "kinds.h"

namespace rcnav::exp {

namespace {
// The one list of the built-in kinds.
std::map<std::string, ExperimentKind>& mutable_kinds() {
  static std::map<std::string, ExperimentKind> k = [] {
    std::map<std::string, ExperimentKind> m;
    for (ExperimentKind kind : {tmaze::kind(), loc::localisation_kind(), loc::faulty_sensors_kind(), map_kind(),
                                path_kind()})
      m[kind.name] = std::move(kind);
    return m;
  }();
  return k;
}
}  // namespace

void add_kind(ExperimentKind kind) {
  std::string name = kind.name;
  mutable_kinds()[name] = std::move(kind);
}

KindRegistrar::KindRegistrar(ExperimentKind kind) { add_kind(std::move(kind)); }

const std::map<std::string, ExperimentKind>& kinds() { return mutable_kinds(); }

const ExperimentKind& find_kind(const std::string& name) {
  auto it = kinds().find(name);
  if (it == kinds().end()) {
    std::string known;
    for (const auto& [k, v] : kinds()) known += (known.empty() ? "" : ", ") + k;
    throw Error("kind", "unknown experiment kind '" + name + "' (known: " + known + ")");
  }
  return it->second;
}

void RunContext::check_cancel() const {
  if (cancel && cancel->load(std::memory_order_relaxed))
    throw Error(ErrorCode::kCancelled, "", "experiment cancelled");
}

static void check_name(const std::string& name) {
  if (name.empty() || name.size() > 64) throw Error("name", "must be 1 to 64 characters");
  for (char c : name)
    if (!(std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
      throw Error("name", "may contain only a-z, 0-9, '_' and '-'");
}

Experiment Experiment::parse(const Json& j) {
  if (!j.is_object()) throw Error("", "an experiment must be a JSON object");
  JsonReader r(j, "");
  Experiment e;
  e.name = r.required<std::string>("name");
  check_name(e.name);
  e.kind = r.required<std::string>("kind");
  const ExperimentKind& kind = find_kind(e.kind);
  e.runs = r.get_or<int>("runs", 1);
  check_size("runs", e.runs, 1, kMaxRuns);
  e.seed = r.get_or<std::uint64_t>("seed", 1);
  e.threads = r.get_or<int>("threads", 0);
  check_size("threads", e.threads, 0, 256);
  e.description = r.get_or<std::string>("description", "");
  if (const Json* p = r.find("paper")) {
    if (!p->is_object()) throw Error("paper", "expected an object");
    e.paper = *p;
  }
  // the kind reads the rest; what nobody read is an unknown key
  e.config = kind.parse(r, e);
  r.finish();
  return e;
}

Json Experiment::to_json() const {
  Json j = Json::object();
  j["name"] = name;
  j["kind"] = kind;
  if (!description.empty()) j["description"] = description;
  j["seed"] = seed;
  j["runs"] = runs;
  j["threads"] = threads;
  if (!paper.empty()) j["paper"] = paper;
  if (config) {
    const Json fields = config->to_json();  // named: items() of a temporary would dangle
    for (const auto& [k, v] : fields.items()) j[k] = v;
  }
  return j;
}

Cost Experiment::cost() const { return config ? config->cost(*this) : Cost{}; }

bool Experiment::operator==(const Experiment& o) const {
  if (name != o.name || kind != o.kind || description != o.description || seed != o.seed || runs != o.runs ||
      threads != o.threads || paper != o.paper)
    return false;
  if (!config || !o.config) return !config && !o.config;
  return config->equals(*o.config);
}

std::string estimate_line(const Experiment& e) {
  const Cost c = e.cost();
  return "estimate: " + format_flops(c.work) + " (" + c.dominant_work_field() + "), " + format_bytes(c.peak_bytes) +
         " peak (" + c.dominant_memory_field() + ")";
}

void validate_experiment(const Json& config) { (void)Experiment::parse(config); }

std::string experiments_dir() {
  return data_dir("RCNAV_EXPERIMENTS_DIR", RCNAV_EXPERIMENTS_DIR, RCNAV_EXPERIMENTS_INSTALL_DIR);
}

Json read_experiment(const std::string& name_or_path, const std::string& dir) {
  namespace fs = std::filesystem;
  std::string d = dir.empty() ? experiments_dir() : dir;
  Json j;
  std::error_code ec;  // a name too long for the file system is a missing file, not an exception
  if (fs::is_regular_file(name_or_path, ec)) {
    j = read_json_file(name_or_path);
  } else {
    bool plain = !name_or_path.empty() && name_or_path.find('/') == std::string::npos &&
                 name_or_path.find("..") == std::string::npos;
    fs::path p = fs::path(d) / (name_or_path + ".json");
    if (!plain || !fs::exists(p, ec))
      throw Error(ErrorCode::kNotFound, "experiment", "no experiment file or preset named '" + name_or_path + "'");
    j = read_json_file(p.string());
  }
  return j;
}

Json load_experiment(const std::string& name_or_path, const std::string& dir) {
  Json j = read_experiment(name_or_path, dir);
  validate_experiment(j);
  return j;
}

// reproduce.json: {"description", "order": [names], "start_first": [names] (optional)}
PresetPlan preset_plan(const std::string& dir) {
  std::string d = dir.empty() ? experiments_dir() : dir;
  Json j = read_json_file(d + "/reproduce.json");
  JsonReader r(j, "reproduce.json");
  PresetPlan p;
  p.order = r.required<std::vector<std::string>>("order");
  p.start_first = r.get_or<std::vector<std::string>>("start_first", {});
  r.get_or<std::string>("description", "");
  r.finish();
  for (std::size_t i = 0; i < p.start_first.size(); ++i)
    if (std::find(p.order.begin(), p.order.end(), p.start_first[i]) == p.order.end())
      throw Error(index_field("reproduce.json.start_first", i), "'" + p.start_first[i] + "' is not in \"order\"");
  return p;
}

std::vector<std::string> preset_names(const std::string& dir) { return preset_plan(dir).order; }

std::uint64_t run_seed(std::uint64_t master, std::uint64_t purpose, std::uint64_t run) {
  // 53 bits so the seed survives a round trip through JSON numbers in any client
  return make_key(master, purpose, run) >> 11;
}

Json summary(const std::vector<double>& v) {
  Json s = Json::object();
  s["n"] = v.size();
  if (v.empty()) return s;
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  s["mean"] = mean;
  s["std"] = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  s["min"] = *std::min_element(v.begin(), v.end());
  s["max"] = *std::max_element(v.begin(), v.end());
  return s;
}

Json run_experiment(const Experiment& e, const RunContext& rc_in) {
  const ExperimentKind& kind = find_kind(e.kind);
  RunContext rc = rc_in;
  std::unique_ptr<ExecutionContext> own;
  if (e.threads > 0 || rc.ctx == nullptr) {
    own = std::make_unique<ExecutionContext>(e.threads);
    rc.ctx = own.get();
  }
  auto t0 = std::chrono::steady_clock::now();
  rc.report("start", 0.0);
  KindOutput out = kind.run(e, rc);
  double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rc.report("done", 1.0);

  Json res = Json::object();
  res["name"] = e.name;
  res["kind"] = kind.name;
  res["version"] = RCNAV_VERSION;
  res["seed"] = e.seed;
  res["threads"] = rc.ctx->threads();
  res["config"] = e.to_json();
  out.timings["total_s"] = total;
  res["timings"] = std::move(out.timings);
  res["metrics"] = std::move(out.metrics);
  res["per_run"] = std::move(out.per_run);
  res["arrays"] = std::move(out.arrays);
  res["paper"] = e.paper;
  return res;
}

Json run_experiment(const Json& config, const RunContext& rc) { return run_experiment(Experiment::parse(config), rc); }

}  // namespace rcnav::exp
