// localisation_findings.cc — The paper's findings that the localisation kind (localisation.cc)
// checks: E4's free-run error far below E5's, with the paper's teacher-forced training and, beyond
// the paper, with free-run training; each row shows the one-step (teacher-forced) test error
// beside the free run's. Each check runs only when its presets are among the results;
// findings_markdown (findings.cc) puts the rows in the report.
#include "rcnav/exp/kind_reports.h"

#include <cmath>

#include "rcnav/exp/report.h"

namespace rcnav::exp {

namespace {

// The free-run (the paper's mode) test NMSE of a localisation result; documents from before both
// modes were reported carry it as the headline "nmse" only.
double free_nmse(const Json* r) {
  const double v = metric(r, {"free_run", "nmse"});
  return std::isfinite(v) ? v : metric(r, {"nmse"});
}
// The one-step (teacher-forced) test NMSE, NaN when the document has none.
double one_step_nmse(const Json* r) { return metric(r, {"one_step", "nmse"}); }

// "; one step (teacher-forced): E4 a vs E5 b" when both documents report the one-step mode, else "".
std::string one_step_text(const Json* e4, const Json* e5) {
  const double a = one_step_nmse(e4), b = one_step_nmse(e5);
  if (!all_finite({a, b})) return "";
  return "; one step (teacher-forced): E4 " + fmt_num(a, 3) + " vs E5 " + fmt_num(b, 3);
}

// The verdict of "E4's error far below E5's" (the paper: 11x lower) for errors a (E4), b (E5).
std::string order_verdict(double a, double b) {
  return a * 3.0 <= b ? "holds" : (a < b ? "holds, much weaker" : "does not hold");
}
// order_verdict of the one-step errors, "" when a document has none.
std::string one_step_verdict(const Json* e4, const Json* e5) {
  const double a = one_step_nmse(e4), b = one_step_nmse(e5);
  return all_finite({a, b}) ? order_verdict(a, b) : "";
}

}  // namespace

std::vector<Finding> localisation_findings(const std::vector<Json>& results) {
  std::vector<Finding> out;
  {
    const Json *l4 = result_named(results, "localisation_e4"), *l5 = result_named(results, "localisation_e5"),
               *l4a = result_named(results, "localisation_e4_arms"),
               *l4c = result_named(results, "localisation_e4_cycle");
    const double a = free_nmse(l4), b = free_nmse(l5), arms = free_nmse(l4a), cycle = free_nmse(l4c),
                 frt = free_nmse(result_named(results, "localisation_e4_free_run_training"));
    const double pa = paper_number(l4, {"nmse"}), pb = paper_number(l5, {"nmse"});
    if (all_finite({a, b})) {
      Finding f;
      f.finding = "E4 localisation error (free run) far below E5's";
      f.paper = "E4 " + fmt_num(pa, 3) + " vs E5 " + fmt_num(pb, 3) + " (" + fmt_num(pb / pa, 3) + "x lower)";
      f.ours = "free run: E4 " + fmt_num(a, 3) + " vs E5 " + fmt_num(b, 3) +
               (std::isfinite(arms) ? "; E4 with the two arm targets only: " + fmt_num(arms, 3) : "") +
               (std::isfinite(cycle) ? "; E4 with a periodic target order (diagnostic): " + fmt_num(cycle, 3) : "") +
               one_step_text(l4, l5);
      f.verdict = mode_verdict(order_verdict(a, b), one_step_verdict(l4, l5));
      if (a * 3.0 > b)
        f.why = "E4 " + fmt_num(a / pa, 3) + "x and E5 " + fmt_num(b / pb, 3) +
                "x the paper's error. Teacher-forced (one step) the readout is accurate; free-running it must dead-reckon "
                "through E4's featureless 2400-long stem (about 80 samples) and tell the mirror-image arms apart, and "
                "once off the trajectory nothing brings it back. No change of timing, features, warm-up, noise or "
                "λ choice closes the gap; a reservoir without feedback does better (docs/experiments-localisation.md, "
                "diagnosis, parts 1-3). Even a strictly periodic target order (the e4_cycle diagnostic, a path that repeats "
                "within 1.4 d.u.) only brings E4 to about 0.9: the random order is not the cause. Nor is the inferred stem "
                "length alone: with a 300-long stem instead of 2400 E4 scores 0.69, x still lost along the 700-long arms "
                "(part 4). " +
                (std::isfinite(frt)
                     ? "Most of the gap is the teacher-forced readout's: it never sees the states its own free-run errors "
                       "lead to, and trained on them as well (free-run training, next row, beyond the paper) E4 falls to " +
                           fmt_num(frt, 3) + ". "
                     : std::string()) +
                "With that training and the heading fed back as (sin h, cos h) instead of the normalised angle, which "
                "jumps 0 <-> 1 at ±180°, the median of 30 E4 reservoirs reaches 0.029 after 30 rounds (part 5): on our "
                "simulator the paper's E4 number needs both, and the paper describes neither.";
      out.push_back(f);
    }
  }
  {
    // beyond the paper: the same comparison with free-run training rounds (its own verdict;
    // the paper's finding above keeps the paper's teacher-forced training)
    const Json *c4 = result_named(results, "localisation_e4_free_run_training"),
               *c5 = result_named(results, "localisation_e5_free_run_training");
    const double a = free_nmse(c4), b = free_nmse(c5);
    const double ta = free_nmse(result_named(results, "localisation_e4")),
                 tb = free_nmse(result_named(results, "localisation_e5"));
    if (all_finite({a, b})) {
      Finding f;
      f.finding = "Beyond the paper: E4 localisation far below E5's with free-run training";
      f.paper = "– (teacher forcing only)";
      f.ours = "free run: E4 " + fmt_num(a, 3) + " vs E5 " + fmt_num(b, 3) + " (" + fmt_num(b / a, 3) + "x lower)" +
               (all_finite({ta, tb}) ? "; with teacher-forced training only: E4 " + fmt_num(ta, 3) + ", E5 " + fmt_num(tb, 3)
                                     : "") +
               one_step_text(c4, c5);
      f.verdict = mode_verdict(order_verdict(a, b), one_step_verdict(c4, c5));
      f.why = "Not the paper's method: after the teacher-forced fit, 10 rounds run the readout free from teacher-forced "
              "states along the training data and add those states, with the desired targets, to the regression, so "
              "the readout learns to correct the errors of its own free run (docs/experiments-localisation.md, "
              "part 5). It lowers E4's free-run error" + (std::isfinite(ta) ? " " + fmt_num(ta / a, 2) + "x" : "") +
              " and gives the paper's ordering, but E4 stays " + fmt_num(a / paper_number(c4, {"nmse"}), 2) +
              "x the paper's error.";
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
