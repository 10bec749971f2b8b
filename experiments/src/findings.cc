// findings.cc — the section "The paper's findings on our simulator" of the reproduction report:
// reads the result documents and asks every kind for its findings (kind_reports.h).
#include <cmath>

#include "rcnav/exp/kind_reports.h"
#include "rcnav/exp/report.h"

namespace rcnav::exp {

namespace {

// j[path...] as a number: a summary's mean, or the number itself; NaN when absent
double number_at(const Json* j, std::initializer_list<const char*> path) {
  for (const char* k : path) {
    if (j == nullptr || !j->is_object() || !j->contains(k)) return std::nan("");
    j = &(*j)[k];
  }
  if (j->is_object() && j->contains("mean")) return (*j)["mean"].get<double>();
  return j->is_number() ? j->get<double>() : std::nan("");
}

}  // namespace

const Json* result_named(const std::vector<Json>& results, const std::string& name) {
  for (const Json& r : results)
    if (r.value("name", "") == name) return &r;
  return nullptr;
}

double metric(const Json* r, std::initializer_list<const char*> path) {
  return number_at(r != nullptr && r->contains("metrics") ? &(*r)["metrics"] : nullptr, path);
}
double paper_number(const Json* r, std::initializer_list<const char*> path) {
  const Json* paper = nullptr;
  if (r != nullptr && r->contains("config") && (*r)["config"].contains("paper")) paper = &(*r)["config"]["paper"];
  return number_at(paper, path);
}

bool all_finite(std::initializer_list<double> v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

std::string mode_verdict(const std::string& free_run, const std::string& one_step) {
  return one_step.empty() ? free_run : free_run + " (free run); one step: " + one_step;
}

const std::vector<FindingsFn>& kind_findings() {
  static const std::vector<FindingsFn> k = {tmaze_findings, localisation_findings, faulty_sensors_findings,
                                            map_findings, path_findings};
  return k;
}

std::string findings_markdown(const std::vector<Json>& results) {
  std::vector<Finding> fs;
  for (FindingsFn kind : kind_findings())
    for (Finding& f : kind(results)) fs.push_back(std::move(f));
  if (fs.empty()) return "";
  std::string md =
      "## The paper's findings on our simulator\n\n"
      "Computed from the results below (\"holds, much weaker\": the direction holds, the effect is far smaller "
      "than published). Our environments' dimensions and our reactive controller are inferred "
      "(docs/simulator.md); nothing was tuned to the paper's numbers.\n\n";
  md += "| finding | paper | rcnav | verdict |\n|---|---|---|---|\n";
  for (const Finding& f : fs) md += "| " + f.finding + " | " + f.paper + " | " + f.ours + " | " + f.verdict + " |\n";
  md += "\n";
  for (const Finding& f : fs)
    if (!f.why.empty()) md += "- **" + f.finding + "** (" + f.verdict + "): " + f.why + "\n";
  md += "\n";
  return md;
}


}  // namespace rcnav::exp
