// map_findings.cc — The paper's findings that the map kind (map.cc) checks: Fig. 11: the colour
// inputs remove the shifted walls of the generated map (map_e4_targets_colour vs _nocolour), with
// a verdict for the free run (the paper's generated map) and one for the one-step (teacher-forced)
// test of the same readouts. Each check runs only when its presets are among the results;
// findings_markdown (findings.cc) puts the rows in the report.
#include "rcnav/exp/kind_reports.h"

#include <cmath>

#include "rcnav/exp/report.h"

namespace rcnav::exp {

namespace {

// The Fig. 11 verdict for the mean wall distances a (colour) and b (none).
std::string colour_verdict(double a, double b) { return a < b ? "holds" : "does not hold"; }

}  // namespace

std::vector<Finding> map_findings(const std::vector<Json>& results) {
  std::vector<Finding> out;
  {
    // the top-level measures are the free run's (also in documents from before both modes)
    const Json *col = result_named(results, "map_e4_targets_colour"), *nocol = result_named(results, "map_e4_targets_nocolour");
    const double a = metric(col, {"generated_map", "mean"}), b = metric(nocol, {"generated_map", "mean"});
    const double wa = metric(col, {"generated_map", "within"}), wb = metric(nocol, {"generated_map", "within"});
    const double oa = metric(col, {"one_step", "generated_map", "mean"}),
                 ob = metric(nocol, {"one_step", "generated_map", "mean"});
    const double owa = metric(col, {"one_step", "generated_map", "within"}),
                 owb = metric(nocol, {"one_step", "generated_map", "within"});
    if (all_finite({a, b})) {
      const bool one_step = all_finite({oa, ob});
      Finding f;
      f.finding = "Fig. 11: colour inputs remove the shifted walls of the generated map";
      f.paper = "pictures only (shifted walls without colour, none with it)";
      f.ours = std::string(one_step ? "free run: " : "") + "mean distance to the walls " + fmt_num(a, 3) +
               " (colour) vs " + fmt_num(b, 3) + " d.u. (none); share within tolerance " + fmt_num(wa, 3) + " vs " +
               fmt_num(wb, 3);
      if (one_step)
        f.ours += "; one step (teacher-forced): mean distance " + fmt_num(oa, 3) + " vs " + fmt_num(ob, 3) +
                  " d.u., share within " + fmt_num(owa, 3) + " vs " + fmt_num(owb, 3);
      f.verdict = mode_verdict(colour_verdict(a, b), one_step ? colour_verdict(oa, ob) : "");
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
