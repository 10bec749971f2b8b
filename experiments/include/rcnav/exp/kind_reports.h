// rcnav/exp/kind_reports.h — the report pieces of the experiment kinds kept in files of their own,
// beside their kind; they read result documents only (experiment.h) and run nothing.
//
// The paper's findings: each kind checks the findings of the paper its presets reproduce, in
// <kind>_findings.cc; findings_markdown (report.h, findings.cc) calls them in the order of
// kind_findings() and writes the section "The paper's findings on our simulator". A check runs
// only when the presets it needs are among the results; its verdict is computed from the numbers,
// its "why" text is our reading of the diagnosis in docs/ (it names the doc).
//
// The path kind's report section and figures are in path_report.cc (path.cc registers them).
#pragma once

#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "rcnav/core/json_read.h"

namespace rcnav::exp {

// One row of the findings table, and its explanation below the table ("why", may be empty).
struct Finding {
  std::string finding, paper, ours, verdict, why;
};

// ---- reading result documents ------------------------------------------------------------------
// the result named `name`, or null
const Json* result_named(const std::vector<Json>& results, const std::string& name);
// r.metrics[path...] as a number: a summary's mean, or the number itself; NaN when r is null or
// the path is absent
double metric(const Json* r, std::initializer_list<const char*> path);
// r.config.paper[path...], the same way
double paper_number(const Json* r, std::initializer_list<const char*> path);
bool all_finite(std::initializer_list<double> v);
// The verdict of a finding checked in both test modes: `free_run` alone when the results give no
// one-step number (one_step empty), else "<free_run> (free run); one step: <one_step>".
std::string mode_verdict(const std::string& free_run, const std::string& one_step);

// ---- each kind's findings (in report order) ----------------------------------------------------
std::vector<Finding> tmaze_findings(const std::vector<Json>& results);
std::vector<Finding> localisation_findings(const std::vector<Json>& results);
std::vector<Finding> faulty_sensors_findings(const std::vector<Json>& results);
std::vector<Finding> map_findings(const std::vector<Json>& results);
std::vector<Finding> path_findings(const std::vector<Json>& results);

using FindingsFn = std::vector<Finding> (*)(const std::vector<Json>& results);
// the kinds' findings functions above, in the order the report lists their rows
const std::vector<FindingsFn>& kind_findings();

// ---- the path kind's report pieces (path_report.cc) --------------------------------------------
std::string report_path(const Json& result);
std::map<std::string, std::string> figures_path(const Json& result);

// ---- the T-maze kind's report pieces (tmaze_report.cc) -------------------------------------------
namespace tmaze {
std::string report(const Json& result);
std::map<std::string, std::string> figures(const Json& result);
}  // namespace tmaze

}  // namespace rcnav::exp
