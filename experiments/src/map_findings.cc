// map_findings.cc — The paper's findings that the map kind (map.cc) checks: Fig. 11: the colour
// inputs remove the shifted walls of the generated map (map_e4_targets_colour vs _nocolour). Each
// check runs only when its presets are among the results; findings_markdown (findings.cc) puts the
// rows in the report.
#include "rcnav/exp/kind_reports.h"

#include <cmath>

#include "rcnav/exp/report.h"

namespace rcnav::exp {

std::vector<Finding> map_findings(const std::vector<Json>& results) {
  std::vector<Finding> out;
  {
    const Json *col = result_named(results, "map_e4_targets_colour"), *nocol = result_named(results, "map_e4_targets_nocolour");
    const double a = metric(col, {"generated_map", "mean"}), b = metric(nocol, {"generated_map", "mean"});
    const double wa = metric(col, {"generated_map", "within"}), wb = metric(nocol, {"generated_map", "within"});
    if (all_finite({a, b})) {
      Finding f;
      f.finding = "Fig. 11: colour inputs remove the shifted walls of the generated map";
      f.paper = "pictures only (shifted walls without colour, none with it)";
      f.ours = "mean distance to the walls " + fmt_num(a, 3) + " (colour) vs " + fmt_num(b, 3) +
               " d.u. (none); share within tolerance " + fmt_num(wa, 3) + " vs " + fmt_num(wb, 3);
      f.verdict = a < b ? "holds" : "does not hold";
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
