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
//
// A result document is
//
//   { "name", "kind", "version", "seed", "config": <the experiment as run>,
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
#include <string>
#include <string_view>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"

namespace rcnav::exp {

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

// One experiment kind (tmaze, localisation, faulty_sensors, map, path).
struct ExperimentKind {
  std::string name;
  std::string summary;
  // strict validation of the whole config (common fields already checked); throws Error
  std::function<void(const Json& config)> validate;
  std::function<KindOutput(const Json& config, const RunContext& rc)> run;
  // Markdown for the report: the result's table next to the paper's numbers, with comments
  std::function<std::string(const Json& result)> report_markdown;
  // SVG figures for the report: file stem -> SVG text
  std::function<std::map<std::string, std::string>(const Json& result)> figures;
};

// Every registered kind, by name.
const std::map<std::string, ExperimentKind>& kinds();
const ExperimentKind& find_kind(const std::string& name);  // Error("kind", ...) when unknown

// Checks the common fields and then the kind's own; throws Error naming the field.
void validate_experiment(const Json& config);

// Loads an experiment by path, or by preset name from the experiments folder
// (the folder given, else $RCNAV_EXPERIMENTS_DIR, else experiments/ or its installed copy:
// rcnav/core/data_dir.h). Error(kNotFound) when absent.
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

// Validates, runs and wraps the kind's output into the result document.
Json run_experiment(const Json& config, const RunContext& rc);

// Seed of run r of an experiment (reservoir seeds, dataset seeds): distinct and stable.
std::uint64_t run_seed(std::uint64_t master, std::uint64_t purpose, std::uint64_t run);

// Summary statistics of per-run values: {"mean", "std" (sample, n-1), "min", "max", "n"}.
Json summary(const std::vector<double>& values);

}  // namespace rcnav::exp

namespace rcnav::exp {
// Registers a kind at static-initialisation time (each kind's .cc file holds one):
//   static KindRegistrar reg(make_tmaze_kind());
struct KindRegistrar {
  explicit KindRegistrar(ExperimentKind kind);
};
}  // namespace rcnav::exp
