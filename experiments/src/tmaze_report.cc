// The T-maze kind's report section and figures (kind "tmaze"; the kind itself is tmaze.cc):
// the result's tables next to the paper's numbers, the effective-track and closed-loop figures.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "rcnav/exp/kind_reports.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"

namespace rcnav::exp::tmaze {

namespace {

// ---- report ------------------------------------------------------------------------------------

std::string num(const Json& j, const char* key, int digits = 4) {
  return j.contains(key) && j[key].is_number() ? fmt_num(j[key].get<double>(), digits) : "–";
}
std::string ms(const Json& j, const char* key, int digits = 4) {
  return j.contains(key) ? fmt_mean_std(j[key], digits) : "–";
}

}  // namespace

std::string report(const Json& res) {
  const Json& m = res["metrics"];
  const Json& p = res["paper"];
  const int ntr = m.value("train_episodes", 0), nte = m.value("test_episodes", 0);
  std::string md;
  char b[1024];
  std::snprintf(b, sizeof b,
                "T-maze road-sign task, Setup (a), environment %s (stem %.0f d.u.): %d episodes of %.0f raw steps "
                "(%.1f samples at ÷%.0f), %d-fold CV by episode (%d train / %d test), %zu reservoirs.\n\n",
                m.value("environment", std::string("?")).c_str(), m.value("stem_length", 0.0),
                m.value("episodes", 0), m.value("raw_steps_per_episode", 0.0), m.value("samples_per_episode", 0.0),
                m.value("sample_period", 0.0), res["config"].contains("protocol") ? res["config"]["protocol"].value("folds", 3) : 3,
                ntr, nte, res["per_run"].size());
  md += b;
  md += "| | train NMSE | test NMSE | effective train (/" + std::to_string(ntr) + ") | effective test (/" +
        std::to_string(nte) + ") |\n|---|---|---|---|---|\n";
  md += "| ours | " + ms(m, "train_nmse") + " | " + ms(m, "test_nmse") + " | " + ms(m, "effective_train", 1) + " | " +
        ms(m, "effective_test", 1) + " |\n";
  if (p.contains("train_nmse"))
    md += "| paper (Table I) | " + ms(p, "train_nmse") + " | " + ms(p, "test_nmse") + " | " +
          num(p, "effective_train", 3) + " | " + num(p, "effective_test", 3) + " |\n";
  if (m.contains("inputs_only_baseline")) {
    const Json& bl = m["inputs_only_baseline"];
    md += "| memoryless baseline (inputs only, no reservoir) | " + num(bl, "train_nmse") + " | " + num(bl, "test_nmse") +
          " | " + num(bl, "effective_train", 3) + " | " + num(bl, "effective_test", 3) + " |\n";
  }
  const Json& ctl = m.contains("controls") ? m["controls"] : Json::object();
  for (const auto& [key, label] : {std::pair<const char*, const char*>{"sign_removed", "sign removed: sensed by no sensor"},
                                   {"causal_resampling", "causal resampling: no future samples"},
                                   {"causal_resampling_sign_removed", "causal resampling and the sign removed"}}) {
    if (!ctl.contains(key)) continue;
    const Json& c = ctl[key];
    const std::string n = std::to_string(c.value("runs", 0));
    md += std::string("| control, ") + label + " (first " + n + " reservoirs) | " + ms(c, "train_nmse") + " | " +
          ms(c, "test_nmse") + " | " + ms(c, "effective_train", 1) + " | " + ms(c, "effective_test", 1) + " |\n";
    const Json& bl = c["inputs_only_baseline"];
    md += std::string("| control, ") + label + ", inputs only | " + num(bl, "train_nmse") + " | " +
          num(bl, "test_nmse") + " | " + num(bl, "effective_train", 3) + " | " + num(bl, "effective_test", 3) + " |\n";
  }
  md += "| desired tracks (sanity) | | | " + num(m, "desired_effective_train", 3) + " | " +
        num(m, "desired_effective_test", 3) + " |\n\n";
  md += "Effective = the dead-reckoned predicted track ends in the correct arm (beyond the stem wall on the sign's "
        "side, within the arm's band ± " + num(res["config"].contains("protocol") ? res["config"]["protocol"] : Json::object(), "arm_tolerance", 3) +
        " d.u.); the last row counts the desired (recorded) actuator's own tracks. The memoryless baseline is a "
        "ridge readout of the current inputs only (no reservoir state): what can be done without remembering the "
        "sign. Ridge λ chosen by CV within the training episodes of each fold: " + ms(m, "lambda", 6) +
        " (mean ± std over reservoirs and folds).\n\n";
  if (ctl.contains("sign_removed") && ctl["sign_removed"].contains("memory")) {
    const Json& mt = ctl["sign_removed"]["memory"];
    const bool clear = mt.value("clearly_beats", false);
    std::snprintf(b, sizeof b,
                  "**Memory, against the sign-removed control.** The same reservoirs on the same maze with the sign "
                  "sensed by no sensor (neither the readout's inputs nor the controller's sensors see it; with the "
                  "sign, the controller's motion along the stem does not depend on it either: test "
                  "ControllerBehaviour.TMaze*StemIndependentOfSign) score %s effective test tracks, "
                  "against %s with the sign (first %d reservoirs, paired difference %s ± %s). Rule: %s. Verdict: "
                  "%s.\n\n",
                  fmt_mean_std(mt["sign_removed"], 3).c_str(), fmt_mean_std(mt["with_sign"], 3).c_str(),
                  mt.value("runs", 0), fmt_num(mt.value("difference", 0.0), 3).c_str(),
                  fmt_num(mt.value("difference_se", 0.0), 2).c_str(), mt.value("rule", std::string()).c_str(),
                  clear ? "the sign clearly beats its removal, the result needs memory of the sign"
                        : "the sign does not clearly beat its removal, so this maze's effective tracks are no evidence "
                          "of memory (the readout can follow the turn once the sensors show it)");
    md += b;
  }
  if (ctl.contains("causal_resampling")) {
    const Json& c = ctl["causal_resampling"];
    std::snprintf(b, sizeof b,
                  "**Causal resampling.** Matlab's filter is centred on each sample and reaches ~10 samples into the "
                  "future; with a causal moving average over the last period instead (no future sample), the "
                  "reservoir scores %s effective test tracks and test NMSE %s, and the inputs-only readout %s: the "
                  "non-causal filter is worth %s tracks to the reservoir here.\n\n",
                  fmt_mean_std(c["effective_test"], 3).c_str(), fmt_mean_std(c["test_nmse"], 3).c_str(),
                  num(c["inputs_only_baseline"], "effective_test", 3).c_str(),
                  fmt_num(m["effective_test"].value("mean", 0.0) - c["effective_test"].value("mean", 0.0), 2).c_str());
    md += b;
    if (ctl.contains("causal_resampling_sign_removed")) {
      const Json& mt = ctl["causal_resampling_sign_removed"]["memory"];
      std::snprintf(b, sizeof b,
                    "**Memory with both leaks removed** (causal resampling, with the sign against the sign removed, "
                    "same reservoirs): %s against %s effective test tracks, paired difference %s ± %s: %s.\n\n",
                    fmt_mean_std(mt["with_sign"], 3).c_str(), fmt_mean_std(mt["sign_removed"], 3).c_str(),
                    fmt_num(mt.value("difference", 0.0), 3).c_str(), fmt_num(mt.value("difference_se", 0.0), 2).c_str(),
                    mt.value("clearly_beats", false) ? "the sign clearly beats its removal"
                                                     : "the sign does not clearly beat its removal");
      md += b;
    }
  }
  if (m.contains("closed_loop")) {
    const Json& cl = m["closed_loop"];
    std::snprintf(b, sizeof b,
                  "**Closed loop (beyond the paper).** Each fold-0 reservoir drives the simulated robot itself for %d "
                  "episodes (step limit %lld raw steps, no reactive controller; every %.0f raw steps it reads the "
                  "averaged noisy sensors of the last period and its output is the turn of the next period): first "
                  "arm entered is the correct one in %s of the episodes, correct goal reached %s, any goal %s; mean "
                  "raw steps to the correct goal %s.\n\n",
                  cl.value("episodes_per_run", 0), static_cast<long long>(cl.value("step_limit", 0)),
                  m.value("sample_period", 0.0), fmt_mean_std(cl["correct_arm_rate"], 2).c_str(),
                  fmt_mean_std(cl["correct_rate"], 2).c_str(), fmt_mean_std(cl["any_goal_rate"], 2).c_str(),
                  cl["steps_to_correct_goal"].contains("mean") ? fmt_num(cl["steps_to_correct_goal"]["mean"].get<double>(), 4).c_str() : "–");
    md += b;
  }
  if (m.contains("sensitivity")) {
    const Json& sv = m["sensitivity"];
    const bool removed = !sv.empty() && sv[0].contains("sign_removed");
    md += "**Sensitivity to the inferred geometry** (first " + std::to_string(sv[0].value("runs", 0)) +
          " reservoirs, same protocol; one quantity varied at a time from this maze, the others at its values; "
          "docs/experiments-tmaze.md says how each was inferred).\n\n";
    for (const auto& [axis, title] : {std::pair<std::string, std::string>{"stem_length", "stem length (d.u.)"},
                                      {"sign_length", "sign length (d.u.)"},
                                      {"q", "resampling factor (raw steps per sample)"},
                                      {"environment", "environment"}}) {
      std::vector<const Json*> rows;
      for (const Json& e : sv)
        if (e.value("axis", std::string()) == axis) rows.push_back(&e);
      if (rows.empty()) continue;
      rows.push_back(&sv[0]);  // the maze itself, at its own value of the axis
      const std::string key = axis == "environment" ? "stem_length" : axis;
      std::stable_sort(rows.begin(), rows.end(), [&](const Json* a, const Json* b) {
        return (*a)[key].get<double>() < (*b)[key].get<double>();
      });
      md += "| " + title + " | samples / episode | test NMSE | effective test (/" + std::to_string(nte) + ")" +
            (removed ? " | sign removed | sign clearly beats it" : "") + " |\n|---|---|---|---|" +
            (removed ? "---|---|" : "") + "\n";
      for (const Json* e : rows)
        md += "| " + (axis == "environment" ? e->value("environment", std::string("?")) + " (" + num(*e, "stem_length", 4) + ")"
                                            : num(*e, key.c_str(), 4)) +
              (e == &sv[0] ? " (this maze)" : "") + " | " + num(*e, "samples_per_episode", 3) + " | " +
              ms(*e, "test_nmse") + " | " + ms(*e, "effective_test", 1) +
              (removed ? " | " + ms((*e)["sign_removed"], "effective_test", 1) + " | " +
                             ((*e)["memory"].value("clearly_beats", false) ? "yes" : "no")
                       : "") +
              " |\n";
      md += "\n";
    }
  }
  if (p.contains("test_nmse") && m.contains("test_nmse") && m["test_nmse"].contains("mean")) {
    const double ours = m["test_nmse"]["mean"].get<double>(), theirs = p["test_nmse"]["mean"].get<double>();
    std::snprintf(b, sizeof b,
                  "Our test NMSE is %.2f× the paper's (%s). Our mazes, controller and robot are inferred "
                  "(docs/experiments-tmaze.md), so the turning profiles and the actuator's variance (the NMSE's "
                  "denominator) differ from the paper's. ",
                  ours / theirs, ours < theirs ? "lower" : "higher");
    md += b;
    if (m.contains("closed_loop"))
      md += "In closed loop the open-loop imitation meets states it never saw (heading errors are not corrected "
            "between the ÷100 updates, the robot touches walls), so it does far worse than on recorded data, "
            "unlike the paper's expectation.";
    md += "\n";
  }
  return md;
}

namespace {

Series series(std::string label, std::vector<double> x, std::vector<double> y) {
  Series s;
  s.label = std::move(label);
  s.x = std::move(x);
  s.y = std::move(y);
  return s;
}

// walls as one series of segments separated by NaN
Series walls_series(const Json& walls) {
  Series s;
  s.label = "walls";
  s.color = "#555555";
  for (const Json& w : walls) {
    s.x.insert(s.x.end(), {w[0].get<double>(), w[2].get<double>(), NAN});
    s.y.insert(s.y.end(), {w[1].get<double>(), w[3].get<double>(), NAN});
  }
  return s;
}

// the sensitivity entries on the stem-length axis (the maze itself, bundled variants, stem lengths)
std::vector<Json> stem_entries(const Json& sv) {
  std::vector<Json> out;
  for (const Json& e : sv) {
    const std::string a = e.value("axis", std::string());
    if (a == "base" || a == "environment" || a == "stem_length") out.push_back(e);
  }
  std::stable_sort(out.begin(), out.end(), [](const Json& a, const Json& b) {
    return a["stem_length"].get<double>() < b["stem_length"].get<double>();
  });
  return out;
}

std::vector<double> nums(const Json& a) {
  std::vector<double> v;
  for (const Json& x : a) v.push_back(x.is_number() ? x.get<double>() : NAN);
  return v;
}

}  // namespace

std::map<std::string, std::string> figures(const Json& res) {
  std::map<std::string, std::string> out;
  const Json& arr = res["arrays"];
  const Json& m = res["metrics"];
  const std::string env = m.value("environment", std::string("?"));
  const char* palette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  if (arr.contains("walls") && arr.contains("tracks") && !arr["tracks"].empty()) {
    std::vector<Series> ss{walls_series(arr["walls"])};
    ss[0].label = "";
    int i = 0;
    for (const Json& t : arr["tracks"]) {
      const std::string tag = t["side"].get<std::string>() + " ep " + std::to_string(t["episode"].get<int>());
      Series dsr = series("desired, " + tag, nums(t["desired"]["x"]), nums(t["desired"]["y"]));
      dsr.color = palette[i % 6];
      dsr.markers = true;
      dsr.marker_radius = 2;
      Series ps = series("predicted, " + tag + (t["effective"].get<bool>() ? "" : " (not effective)"),
                nums(t["predicted"]["x"]), nums(t["predicted"]["y"]));
      ps.color = palette[i % 6];
      ps.line = false;
      ps.markers = true;
      ps.marker_radius = 4;
      ps.opacity = 0.6;
      ss.push_back(dsr);
      ss.push_back(ps);
      ++i;
    }
    PlotOptions po;
    po.title = env + ": dead-reckoned desired (line) and predicted (circles) tracks, test episodes";
    po.xlabel = "x (d.u.)";
    po.ylabel = "y (d.u.)";
    po.equal_aspect = true;
    out["tracks"] = svg_plot(ss, po);
  }
  if (arr.contains("closed_loop_paths") && !arr["closed_loop_paths"].empty()) {
    std::vector<Series> ss{walls_series(arr["walls"])};
    ss[0].label = "";
    int i = 0;
    for (const Json& t : arr["closed_loop_paths"]) {
      Series s = series(t["side"].get<std::string>() + " sign, first arm " + t["first_arm"].get<std::string>() + ", " +
                            t["outcome"].get<std::string>(),
                        nums(t["x"]), nums(t["y"]));
      s.color = palette[i++ % 6];
      ss.push_back(s);
    }
    PlotOptions po;
    po.title = env + ": closed loop, the reservoir drives the robot (reservoir 0)";
    po.xlabel = "x (d.u.)";
    po.ylabel = "y (d.u.)";
    po.equal_aspect = true;
    out["closed_loop"] = svg_plot(ss, po);
  }
  if (m.contains("test_nmse") && m["test_nmse"].contains("mean")) {
    std::vector<Series> ss;
    Series te = series("test NMSE (ours)", {}, {}), tr = series("train NMSE (ours)", {}, {});
    te.markers = tr.markers = true;
    if (m.contains("sensitivity")) {
      for (const Json& s : stem_entries(m["sensitivity"])) {
        te.x.push_back(s["stem_length"].get<double>());
        te.y.push_back(s["test_nmse"]["mean"].get<double>());
        te.err.push_back(s["test_nmse"]["std"].get<double>());
        tr.x.push_back(s["stem_length"].get<double>());
        tr.y.push_back(s["train_nmse"]["mean"].get<double>());
        tr.err.push_back(s["train_nmse"]["std"].get<double>());
      }
    } else {
      te.x = tr.x = {m["stem_length"].get<double>()};
      te.y = {m["test_nmse"]["mean"].get<double>()};
      te.err = {m["test_nmse"]["std"].get<double>()};
      tr.y = {m["train_nmse"]["mean"].get<double>()};
      tr.err = {m["train_nmse"]["std"].get<double>()};
    }
    ss.push_back(te);
    ss.push_back(tr);
    const Json& p = res["paper"];
    if (p.contains("test_nmse")) {
      Series pt = series("test NMSE (paper)", {m["stem_length"].get<double>()}, {p["test_nmse"]["mean"].get<double>()});
      pt.err = {p["test_nmse"]["std"].get<double>()};
      pt.line = false;
      pt.markers = true;
      pt.marker_radius = 5;
      Series pr = series("train NMSE (paper)", pt.x, {p["train_nmse"]["mean"].get<double>()});
      pr.err = {p["train_nmse"]["std"].get<double>()};
      pr.line = false;
      pr.markers = true;
      pr.marker_radius = 5;
      ss.push_back(pt);
      ss.push_back(pr);
    }
    PlotOptions po;
    po.title = env + ": NMSE vs stem length (mean ± std over reservoirs)";
    po.xlabel = "stem length (d.u.)";
    po.ylabel = "NMSE";
    out["nmse"] = svg_plot(ss, po);
  }
  if (m.contains("sensitivity") && stem_entries(m["sensitivity"]).size() > 1) {
    const std::vector<Json> st = stem_entries(m["sensitivity"]);
    Series with = series("with the sign (ours)", {}, {}), without = series("sign removed (control)", {}, {});
    with.markers = without.markers = true;
    without.color = "#7f7f7f";
    for (const Json& s : st) {
      with.x.push_back(s["stem_length"].get<double>());
      with.y.push_back(s["effective_test"]["mean"].get<double>());
      with.err.push_back(s["effective_test"]["std"].get<double>());
      if (!s.contains("sign_removed")) continue;
      without.x.push_back(s["stem_length"].get<double>());
      without.y.push_back(s["sign_removed"]["effective_test"]["mean"].get<double>());
      without.err.push_back(s["sign_removed"]["effective_test"]["std"].get<double>());
    }
    std::vector<Series> ss{with};
    if (!without.x.empty()) ss.push_back(without);
    const Json& p = res["paper"];
    if (p.contains("effective_test_by_stem")) {
      Series pt = series("paper, Table I (E1, E2, E3 at our inferred stems)", {}, {});
      for (const Json& xy : p["effective_test_by_stem"]) {
        pt.x.push_back(xy[0].get<double>());
        pt.y.push_back(xy[1].get<double>());
      }
      pt.line = false;
      pt.markers = true;
      pt.marker_radius = 6;
      pt.color = "#d62728";
      ss.push_back(pt);
    }
    PlotOptions po;
    po.title = env + ": effective test tracks (of " + std::to_string(m.value("test_episodes", 20)) +
               ") vs stem length, with the sign and without";
    po.xlabel = "stem length (d.u.)";
    po.ylabel = "effective test tracks";
    po.has_yrange = true;
    po.ymin = 0;
    po.ymax = m.value("test_episodes", 20);
    out["stem"] = svg_plot(ss, po);
  }
  return out;
}

}  // namespace rcnav::exp::tmaze
