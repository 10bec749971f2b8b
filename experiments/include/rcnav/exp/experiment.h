// rcnav/exp/experiment.h — named, data-driven experiments and their results documents.
//
// An experiment is a JSON document (the presets are experiments/*.json; a user copies one and
// edits it). Every experiment has these common fields, validated here:
//
//   { "name": "tmaze_e1",            // identifier, [a-z0-9_-]+
//     "kind": "tmaze",               // which experiment kind runs it (see kinds())
//     "description": "...",          // optional, for people
//     "seed": 1,                     // master seed; everything random derives from it
//     "runs": 30,                    // independent reservoirs (seeds derived from seed + run index)
//     "threads": 0,                  // optional; 0 = the caller's execution context
//     "paper": { ... },              // optional: the published figures the report compares with
//     ... kind-specific fields (environment, protocol, preprocessing, reservoir, readout) }
//
// and the kind validates the rest strictly (unknown keys are errors naming the field).
// Experiment::parse turns the JSON into a typed Experiment once, at the boundary (the CLI, the
// server); the kinds run on their typed configs and never see the JSON again.
//
// A result document is
//
//   { "name", "kind", "version", "seed", "config": <the experiment as run: canonical JSON>,
//     "timings": { "total_s": ..., <stage>_s: ... },
//     "metrics": { ... summary (means, stds) ... },
//     "per_run": [ { ... one entry per reservoir ... } ],
//     "arrays": { ... what a plot needs: trajectories, map points, curves ... },
//     "paper": <copied from the config> }
//
// Same config and seed give the same numbers whatever the number of threads.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/cost.h"
#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"

namespace rcnav::esn {
struct ReadoutOptions;  // rcnav/esn/trainer.h
struct ReservoirParams;  // rcnav/esn/reservoir.h
}  // namespace rcnav::esn

namespace rcnav::exp {

struct SimulationConfig;  // rcnav/exp/common.h

// What a running experiment may use: the threads, a progress callback and a cancel flag.
struct RunContext {
  ExecutionContext* ctx = nullptr;
  // stage name and fraction in [0, 1] of the whole experiment; may be empty
  std::function<void(std::string_view stage, double fraction)> progress;
  const std::atomic<bool>* cancel = nullptr;  // polled between stages and inside long runs

  void report(std::string_view stage, double fraction) const {
    if (progress) progress(stage, fraction);
  }
  // throws Error(kCancelled) when the cancel flag is set
  void check_cancel() const;
};

// Output of a kind's run: the parts of the result document it owns.
struct KindOutput {
  Json metrics = Json::object();
  Json per_run = Json::array();
  Json arrays = Json::object();
  Json timings = Json::object();  // stage -> seconds (the framework adds total_s)
};

struct Experiment;

// The typed config of one kind (its own struct, behind this interface so that an Experiment can
// hold any kind's). Made by the kind's parse; immutable and shared.
class KindConfig {
 public:
  virtual ~KindConfig() = default;
  virtual Json to_json() const = 0;  // the kind's fields, canonical (every field, explicit)
  virtual bool equals(const KindConfig& other) const = 0;
  virtual Cost cost(const Experiment& e) const = 0;
  // the kind's "readout" / "reservoir" / "simulation" block (nullptr when the kind has none): typed
  // access for limits that look at one option (the server's free-run training rounds, λ count,
  // reservoir size, simulated steps)
  virtual const esn::ReadoutOptions* readout() const = 0;
  virtual const esn::ReservoirParams* reservoir() const = 0;
  virtual const SimulationConfig* simulation() const = 0;
};

// A validated experiment: the common fields and the kind's typed config. Parse once, at the
// boundary; everything after works on this value.
struct Experiment {
  static constexpr int kMaxRuns = 1000;  // hard cap of runs (Error(kLimit) above; core/size_check.h)
  std::string name;
  std::string kind;
  std::string description;           // "" when absent
  std::uint64_t seed = 1;
  int runs = 1;                      // [1, kMaxRuns]
  int threads = 0;                   // [0, 256] (above: Error(kLimit)); 0 = the caller's execution context
  Json paper = Json::object();       // the published figures ({} when absent)
  std::shared_ptr<const KindConfig> config;  // the kind's fields (never null after parse)

  // Parsing is validation: the common fields, then the kind's (unknown keys and wrong types are
  // Errors naming the field, e.g. "readout.cv.folds"; every size field of every kind is bounded
  // by a hard cap, Error(kLimit) above it, checked before anything is built from it).
  static Experiment parse(const Json& j);
  // Canonical JSON: the common fields ("description" and "paper" only when not empty) and every
  // field of the kind's config, defaults made explicit; parse(to_json()) == *this.
  Json to_json() const;
  // Estimated work and peak memory, from the typed config (core/cost.h).
  Cost cost() const;
  bool operator==(const Experiment& other) const;

  // The kind's config as its own type (Error when the kind holds another type).
  template <class C>
  const C& typed() const;
};

// One experiment kind (tmaze, localisation, faulty_sensors, map, path). Built by typed_kind().
struct ExperimentKind {
  std::string name;
  std::string summary;
  // reads the kind's own fields from the top-level reader (the common fields are read and in
  // `common`); the caller then calls r.finish(). Throws Error naming the field.
  std::function<std::shared_ptr<const KindConfig>(JsonReader& r, const Experiment& common)> parse;
  std::function<KindOutput(const Experiment& e, const RunContext& rc)> run;
  // Markdown for the report: the result's table next to the paper's numbers, with comments
  std::function<std::string(const Json& result)> report_markdown;
  // SVG figures for the report: file stem -> SVG text
  std::function<std::map<std::string, std::string>(const Json& result)> figures;
};

// The holder of a kind's config type C (its blocks are members readout / reservoir / simulation,
// or those of a member `base`, a config it extends). C provides
//   static C parse(JsonReader& r, const Experiment& common);   the kind's fields
//   Json to_json() const;                                       the kind's fields, canonical
//   Cost cost(const Experiment& e) const;
//   bool operator==(const C&) const;
template <class C>
struct TypedConfig final : KindConfig {
  C value;
  explicit TypedConfig(C v) : value(std::move(v)) {}
  Json to_json() const override { return value.to_json(); }
  bool equals(const KindConfig& other) const override {
    const auto* o = dynamic_cast<const TypedConfig*>(&other);
    return o != nullptr && o->value == value;
  }
  Cost cost(const Experiment& e) const override { return value.cost(e); }
  const esn::ReadoutOptions* readout() const override {
    if constexpr (requires { value.readout; }) return &value.readout;
    else if constexpr (requires { value.base.readout; }) return &value.base.readout;
    else return nullptr;
  }
  const esn::ReservoirParams* reservoir() const override {
    if constexpr (requires { value.reservoir; }) return &value.reservoir;
    else if constexpr (requires { value.base.reservoir; }) return &value.base.reservoir;
    else return nullptr;
  }
  const SimulationConfig* simulation() const override {
    if constexpr (requires { value.simulation; }) return &value.simulation;
    else if constexpr (requires { value.base.simulation; }) return &value.base.simulation;
    else return nullptr;
  }
};

template <class C>
const C& Experiment::typed() const {
  const auto* t = dynamic_cast<const TypedConfig<C>*>(config.get());
  if (t == nullptr) throw Error("kind", "experiment '" + name + "' does not hold a config of this kind");
  return t->value;
}

// A kind from its config type and its run (see TypedConfig for what C provides).
template <class C>
ExperimentKind typed_kind(std::string name, std::string summary,
                          KindOutput (*run)(const Experiment&, const C&, const RunContext&),
                          std::function<std::string(const Json&)> report_markdown = {},
                          std::function<std::map<std::string, std::string>(const Json&)> figures = {}) {
  ExperimentKind k;
  k.name = std::move(name);
  k.summary = std::move(summary);
  k.parse = [](JsonReader& r, const Experiment& common) -> std::shared_ptr<const KindConfig> {
    return std::make_shared<TypedConfig<C>>(C::parse(r, common));
  };
  k.run = [run](const Experiment& e, const RunContext& rc) { return run(e, e.typed<C>(), rc); };
  k.report_markdown = std::move(report_markdown);
  k.figures = std::move(figures);
  return k;
}

// Every kind, by name: the built-in table (experiment.cc lists them once) and any added with
// add_kind.
const std::map<std::string, ExperimentKind>& kinds();
const ExperimentKind& find_kind(const std::string& name);  // Error("kind", ...) when unknown

// Compatibility: Experiment::parse(config), result discarded.
void validate_experiment(const Json& config);

// The JSON of an experiment by path, or by preset name from the experiments folder (the folder
// given, else $RCNAV_EXPERIMENTS_DIR, else experiments/ or its installed copy:
// rcnav/core/data_dir.h), not yet parsed. Error(kNotFound) when absent.
Json read_experiment(const std::string& name_or_path, const std::string& dir = "");
// read_experiment, validated (parsed once); returns the JSON as written.
Json load_experiment(const std::string& name_or_path, const std::string& dir = "");
// The bundled presets, in reproduction order (the order of experiments/reproduce.json).
std::vector<std::string> preset_names(const std::string& dir = "");
// experiments/reproduce.json whole: "order" (the presets, in report order) and "start_first"
// (may be empty: presets `rcnav reproduce` starts before the others, longest first, so that the
// cores finish together). Every start_first name is in order (else Error naming the entry).
struct PresetPlan {
  std::vector<std::string> order, start_first;
};
PresetPlan preset_plan(const std::string& dir = "");
std::string experiments_dir();

// Runs the kind on the typed config and wraps its output into the result document ("config" is
// e.to_json(), the canonical JSON).
Json run_experiment(const Experiment& e, const RunContext& rc);
// "estimate: 3.1e+11 flop (reservoir.size), 420 MB peak (simulation.steps)": e.cost() for people.
std::string estimate_line(const Experiment& e);
// Compatibility: run_experiment(Experiment::parse(config), rc).
Json run_experiment(const Json& config, const RunContext& rc);

// Seed of run r of an experiment (reservoir seeds, dataset seeds): distinct and stable.
std::uint64_t run_seed(std::uint64_t master, std::uint64_t purpose, std::uint64_t run);

// Summary statistics of per-run values: {"mean", "std" (sample, n-1), "min", "max", "n"}.
Json summary(const std::vector<double>& values);

}  // namespace rcnav::exp

namespace rcnav::exp {
// Adds a kind beside the built-in ones (tests and tools); a kind of the same name is replaced.
void add_kind(ExperimentKind kind);
// add_kind from a static initialiser (test binaries): static KindRegistrar reg(make_test_kind());
struct KindRegistrar {
  explicit KindRegistrar(ExperimentKind kind);
};
}  // namespace rcnav::exp
