// tmaze_findings.cc — The paper's findings that the T-maze kind ("tmaze", tmaze.cc) checks: the
// test error grows from E1 to E3 (tmaze_e1..e3), the reservoir remembers the sign (each maze's
// result against its sign-removed control), and E3 loses effective trajectories. Every verdict is
// computed from the result documents and every memory claim cites the sign-removed control; each
// check runs only when its presets are among the results; findings_markdown (findings.cc) puts the
// rows in the report.
#include "rcnav/exp/kind_reports.h"

#include <cmath>
#include <string>

#include "rcnav/exp/report.h"

namespace rcnav::exp {

namespace {

// metrics.controls.<control>.memory of a result, or null
const Json* memory_of(const Json* r, const char* control = "sign_removed") {
  if (!r || !r->contains("metrics")) return nullptr;
  const Json& m = (*r)["metrics"];
  if (!m.contains("controls") || !m["controls"].contains(control)) return nullptr;
  const Json& s = m["controls"][control];
  return s.contains("memory") ? &s["memory"] : nullptr;
}

std::string pair_text(const Json& mt) {
  return fmt_num(mt["with_sign"].value("mean", NAN), 3) + " vs " + fmt_num(mt["sign_removed"].value("mean", NAN), 3) +
         (mt.value("clearly_beats", false) ? " (yes)" : " (no)");
}

// "E1 18.6 vs 11.2 (yes)", and the causal pair when the result has it
std::string memory_text(const char* maze, const Json* r) {
  std::string t = std::string(maze) + " " + pair_text(*memory_of(r));
  if (const Json* c = memory_of(r, "causal_resampling_sign_removed")) t += ", causal " + pair_text(*c);
  return t;
}

}  // namespace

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
      f.verdict = grows ? (c / a > 0.5 * pc / pa ? "holds" : "holds, weaker") : "does not hold";
      f.why = "E3's error is " + fmt_num(c / pc, 2) + "x the paper's. " +
              (grows ? std::string("The growth is ") + fmt_num(c / a, 3) + "x against the paper's " + fmt_num(pc / pa, 3) +
                           "x (\"holds\" needs at least half of the paper's ratio)."
                     : std::string("The error does not rise maze after maze."));
      out.push_back(f);
    }
  }
  {
    const Json *m1 = memory_of(e1), *m2 = memory_of(e2), *m3 = memory_of(e3);
    if (m1 && m2 && m3) {
      Finding f;
      f.finding = "The reservoir remembers the sign: effective test tracks with the sign vs the sign removed (of 20)";
      f.paper = "E1 20, E2 19, E3 8 with the sign (no control published)";
      f.ours = memory_text("E1", e1) + "; " + memory_text("E2", e2) + "; " + memory_text("E3", e3);
      const bool c1 = m1->value("clearly_beats", false), c2 = m2->value("clearly_beats", false),
                 c3 = m3->value("clearly_beats", false);
      // the paper's pattern: memory in E1 and E2 (20 and 19 of 20), lost in E3 (8 of 20)
      f.verdict = c1 && c2 && !c3 ? "holds" : c1 ? "holds only in E1" : "does not hold";
      f.why = "\"yes\" when the sign clearly beats its removal: " + m1->value("rule", std::string()) +
              " (same reservoirs, paired; the controller's motion along the stem does not depend on the sign); "
              "\"causal\": the same pair with causal resampling, no future samples. The verdict is the Matlab-filter "
              "pair's, as in the paper. Without the sign the readout can still follow the turn once the recorded "
              "sensors show it (the test is open loop), which is what the sign-removed score counts; the tmaze_e1 "
              "section's stem sweep shows where the sign stops helping.";
      out.push_back(f);
    }
  }
  {
    const double a = metric(e1, {"effective_test"}), c = metric(e3, {"effective_test"});
    const double pc = paper_number(e3, {"effective_test"});
    const double base = metric(e3, {"inputs_only_baseline", "effective_test"});
    const double removed = metric(e3, {"controls", "sign_removed", "effective_test"});
    if (all_finite({a, c})) {
      Finding f;
      f.finding = "E3 loses effective trajectories (test, of 20)";
      f.paper = "E3: " + fmt_num(pc, 3) + " of 20";
      f.ours = "E1 " + fmt_num(a, 3) + ", E3 " + fmt_num(c, 3) + " of 20" +
               (std::isfinite(removed) ? "; E3 sign removed " + fmt_num(removed, 3) : "") +
               (std::isfinite(base) ? ", inputs only " + fmt_num(base, 3) : "");
      f.verdict = c <= a - 2.0 ? (c <= 15.0 ? "holds" : "holds, weaker") : "does not hold";
      f.why = "\"holds\" needs E3 at least 2 tracks below E1 and at most 15 of 20. E3's episodes are " +
              fmt_num(metric(e3, {"samples_per_episode"}), 3) + " samples at ÷100" +
              (memory_of(e3) ? std::string(memory_of(e3)->value("clearly_beats", false)
                                               ? "; E3's tracks clearly beat its sign-removed control ("
                                               : "; E3's tracks do not clearly beat its sign-removed control (") +
                                   fmt_num(removed, 3) + "), see the row above"
                             : "") +
              ".";
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
