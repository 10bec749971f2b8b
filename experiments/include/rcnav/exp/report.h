// rcnav/exp/report.h — `rcnav reproduce`: run every preset and write the reproduction report.
//
// Writes into a folder:
//   REPORT.md                 every experiment's table next to the paper's numbers, the figures
//   results/<name>.json       the full result documents (metrics, per-run values, arrays) without
//                             their timings and thread count
//   figures/<name>_<fig>.svg  the figures the report embeds
//   TIMINGS.md, timings.json  this run's times: per experiment (and its MPI rank), the whole
//   journal.jsonl             (with a journal) the finished experiments, for --resume
// REPORT.md, results/ and figures/ are the same bytes for any number of threads and MPI ranks.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "rcnav/core/farm.h"
#include "rcnav/exp/experiment.h"

namespace rcnav::exp {

struct ReproduceOptions {
  std::string out_dir = "reproduction";
  std::vector<std::string> names;   // presets to run; empty = all, in experiments/reproduce.json order
  std::string experiments_dir;      // empty = the bundled folder
  int max_runs = 0;                 // > 0: cap every experiment's "runs" (a quicker, smaller reproduction)
  // called with the parsed experiments before any of them runs (the CLI prints their estimates)
  std::function<void(const std::vector<Experiment>&)> on_parsed;
  // an MPI run (rcnav/core/farm.h): the experiments go over the ranks (every rank calls
  // reproduce(); rank 0 writes the folder); null: this process, side by side
  Farm* farm = nullptr;
  std::string journal;  // the finished experiments, appended (empty: none)
  bool resume = false;  // take the journal's finished experiments instead of running them
};

// Runs the experiments and writes the folder; returns the result documents (on rank 0; empty on
// the other ranks). rc.progress receives
// "<name>: <stage>" with the fraction of the whole reproduction.
std::vector<Json> reproduce(const ReproduceOptions& options, const RunContext& rc);

// The Markdown report for finished results (also used by reproduce()): numbers only.
std::string report_markdown(const std::vector<Json>& results);

// TIMINGS.md: the run's times (each result's "timings"), where each experiment ran (from[i].rank;
// -1: the journal), the whole wall time; cpu_seconds < 0: not reported.
std::string timings_markdown(const std::vector<Json>& results, double total_seconds, int threads, int ranks,
                             double cpu_seconds, const std::vector<UnitRecord>& from);

// The section "The paper's findings on our simulator": each qualitative finding of the paper the
// issue lists, with the published and our numbers and a verdict computed from them, for the
// presets present in results (empty when none is). Part of report_markdown(); each kind's checks
// are beside the kind (kind_reports.h), this assembles their rows (findings.cc).
std::string findings_markdown(const std::vector<Json>& results);

// Markdown helpers for the kinds' sections.
std::string fmt_mean_std(const Json& summary, int digits = 4);  // "0.0144 ± 0.0009"
std::string fmt_num(double v, int digits = 4);

}  // namespace rcnav::exp
