// path_findings.cc — The paper's findings that the path kind (path.cc) checks: the dream follows a
// cyclic path through the targets (path_e4) and, beyond the paper, cycles with free-run training
// and a sin/cos heading (path_e4_free_run_training). Both are about the dream's cycle, which only a
// free run has: their verdicts are the dream's, and each row shows the one-step (teacher-forced)
// error of the same readouts beside it, as the reference of what the readout does with its outputs
// fed back correctly. Each check runs only when its presets are among the results;
// findings_markdown (findings.cc) puts the rows in the report.
#include "rcnav/exp/kind_reports.h"

#include <cmath>

#include "rcnav/exp/report.h"

namespace rcnav::exp {

namespace {

// The row's text on the modes: "" for documents without the one-step run, else that the verdict is
// the dream's, with the pose NMSE and mean position error over the test rows of the one step
// beside the dream's.
std::string modes_text(const Json* r) {
  const double op = metric(r, {"one_step", "test_nmse", "pose"}), oe = metric(r, {"one_step", "mean_pose_error"}),
               fp = metric(r, {"free_run", "test_nmse", "pose"}), fe = metric(r, {"free_run", "mean_pose_error"});
  if (!all_finite({op, oe})) return "";
  return "; a cycle exists only in free run, so the verdict is the dream's; pose NMSE over the test rows " +
         (std::isfinite(fp) ? fmt_num(fp, 3) + " (dream) vs " : std::string()) + fmt_num(op, 3) +
         " one step (teacher-forced, the reference), mean position error " +
         (std::isfinite(fe) ? fmt_num(fe, 3) + " vs " : std::string()) + fmt_num(oe, 3) + " d.u.";
}

}  // namespace

std::vector<Finding> path_findings(const std::vector<Json>& results) {
  std::vector<Finding> out;
  {
    const Json* pe = result_named(results, "path_e4");
    const double share = metric(pe, {"periodic_share"}), visits = metric(pe, {"visits"}),
                 close = metric(pe, {"steps_close"});
    if (all_finite({share, visits})) {
      Finding f;
      f.finding = "The dream follows a cyclic path through the targets";
      f.paper = "cyclic predicted path, long corridor rebuilt well (Fig. 12)";
      f.ours = "share of periodic dreams " + fmt_num(share, 3) + ", target visits per dream " + fmt_num(visits, 3) +
               ", dream within 100 d.u. of the real path for " + fmt_num(close, 3) + " samples" + modes_text(pe);
      f.verdict = share >= 0.5 ? "holds" : (visits > 0.0 ? "partly" : "does not hold");
      if (share < 0.5)
        f.why = "The same gap as free-run localisation: at sample 2400 the robot is mid-stem and the dream must "
                "generate the motion itself; the λ that free-run validation picks damps the loop so the dream stops, "
                "smaller λ keep it moving but it overshoots or diverges; cyclic dreams appear only at λ no "
                "validation picks, and free-run training (beyond the paper), which fixes much of the localisation "
                "gap, gives no target visit with the normalised heading: with no inputs nothing re-anchors the dream "
                "(docs/experiments-maps.md, the dream; next row for what does make it cycle).";
      out.push_back(f);
    }
  }
  {
    // beyond the paper: the dream with free-run training and a sin/cos heading
    const Json* pf = result_named(results, "path_e4_free_run_training");
    const double share = metric(pf, {"periodic_share"}), visits = metric(pf, {"visits"}),
                 distinct = metric(pf, {"distinct_targets"});
    if (all_finite({share, visits})) {
      Finding f;
      f.finding = "Beyond the paper: the dream cycles with free-run training and a sin/cos heading";
      f.paper = "– (teacher forcing, normalised heading)";
      f.ours = "share of periodic dreams " + fmt_num(share, 3) + ", target visits per dream " + fmt_num(visits, 3) +
               (std::isfinite(distinct) ? ", distinct targets " + fmt_num(distinct, 3) : "") + modes_text(pf);
      f.verdict = share >= 0.5 ? "holds" : (visits > 0.0 ? "partly" : "does not hold");
      f.why = "Not the paper's method: the heading is fed back as (sin h, cos h), 30 free-run training rounds follow the "
              "teacher-forced fit, and λ is fixed at 10 from a sweep of the dream (the free-run validation of the "
              "teacher-forced fit picks 1000, which stops every dream). Chosen by validation instead — each λ candidate "
              "given the rounds on its own training folds (preset path_e4_free_run_training_validated, not in the "
              "reproduction: 2 min of CPU) — λ is 17.8 or 0.32 and 8 of 10 dreams cycle. The cycles are the right-arm "
              "corner <-> stem-bottom shuttle, which rebuilds the long corridor: two of the three targets, in a fixed "
              "order (docs/experiments-maps.md, the dream).";
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
