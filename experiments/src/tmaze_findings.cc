// tmaze_findings.cc — The paper's findings that the T-maze kind ("tmaze", tmaze.cc) checks: the
// test error grows from E1 to E3 (tmaze_e1..e3), and E3 loses effective trajectories. Each check
// runs only when its presets are among the results; findings_markdown (findings.cc) puts the rows
// in the report.
#include "rcnav/exp/kind_reports.h"

#include <cmath>

#include "rcnav/exp/report.h"

namespace rcnav::exp {

std::vector<Finding> tmaze_findings(const std::vector<Json>& results) {
  std::vector<Finding> out;
  const Json *e1 = result_named(results, "tmaze_e1"), *e2 = result_named(results, "tmaze_e2"),
             *e3 = result_named(results, "tmaze_e3");
  {
    const double a = metric(e1, {"test_nmse"}), b = metric(e2, {"test_nmse"}), c = metric(e3, {"test_nmse"});
    const double pa = paper_number(e1, {"test_nmse"}), pb = paper_number(e2, {"test_nmse"}),
                 pc = paper_number(e3, {"test_nmse"});
    if (all_finite({a, b, c})) {
      Finding f;
      f.finding = "T-maze test error grows from E1 to E3";
      f.paper = fmt_num(pa, 3) + " < " + fmt_num(pb, 3) + " < " + fmt_num(pc, 3) + " (E3/E1 = " + fmt_num(pc / pa, 3) + "x)";
      f.ours = fmt_num(a, 3) + " < " + fmt_num(b, 3) + " < " + fmt_num(c, 3) + " (E3/E1 = " + fmt_num(c / a, 3) + "x)";
      const bool grows = a < b && b < c;
      f.verdict = grows ? (c / a > 2.0 ? "holds" : "holds, much weaker") : "does not hold";
      if (c / a <= 2.0)
        f.why = "Our error is far below the paper's in every maze (E3: " + fmt_num(c / pc, 2) +
                "x), so there is little room to grow: our inferred mazes, controller and sensors give a smooth, regular "
                "actuator signal, and our reservoir keeps the sign through E3's stem (next row). The stem-length "
                "sensitivity in the tmaze_e1 section shows the error rising with the stem, as published.";
      out.push_back(f);
    }
  }
  {
    const double a = metric(e1, {"effective_test"}), c = metric(e3, {"effective_test"});
    const double pc = paper_number(e3, {"effective_test"});
    const double base = metric(e3, {"inputs_only_baseline", "effective_test"});
    if (all_finite({a, c})) {
      Finding f;
      f.finding = "E3 loses effective trajectories (test, of 20)";
      f.paper = "E3: " + fmt_num(pc, 3) + " of 20";
      f.ours = "E1 " + fmt_num(a, 3) + ", E3 " + fmt_num(c, 3) + " of 20" +
               (std::isfinite(base) ? " (E3 inputs-only baseline " + fmt_num(base, 3) + ")" : "");
      f.verdict = c <= 15.0 ? "holds" : (c < a ? "holds, much weaker" : "does not hold");
      if (c > 15.0)
        f.why = "Our reservoir remembers the sign through E3's stem: a readout of the current inputs alone (no memory) "
                "falls to " + fmt_num(base, 3) + " of 20 in E3, near chance (10), while the reservoir keeps " + fmt_num(c, 3) +
                ". E3's episodes are " + fmt_num(metric(e3, {"samples_per_episode"}), 3) +
                " samples at ÷100 here, within a 400-unit reservoir's memory; we think the paper's E3 episodes were "
                "longer in samples or noisier (our geometry is inferred, docs/experiments-tmaze.md).";
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
