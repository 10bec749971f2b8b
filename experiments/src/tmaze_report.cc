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
  md += "| desired tracks (sanity) | | | " + num(m, "desired_effective_train", 3) + " | " +
        num(m, "desired_effective_test", 3) + " |\n\n";
  md += "Effective = the dead-reckoned predicted track ends in the correct arm (beyond the stem wall on the sign's "
        "side, within the arm's band ± " + num(res["config"].contains("protocol") ? res["config"]["protocol"] : Json::object(), "arm_tolerance", 3) +
        " d.u.); the last row counts the desired (recorded) actuator's own tracks. The memoryless baseline is a "
        "ridge readout of the current inputs only (no reservoir state): what can be done without remembering the "
        "sign. Ridge λ chosen by CV within the training episodes of each fold: " + ms(m, "lambda", 6) +
        " (mean ± std over reservoirs and folds).\n\n";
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
    md += "**Sensitivity to the inferred stem length** (first " +
          std::to_string(m["sensitivity"][0].value("runs", 0)) + " reservoirs, same protocol):\n\n";
    md += "| environment | stem (d.u.) | raw steps / episode | train NMSE | test NMSE | effective test (/" +
          std::to_string(nte) + ") |\n|---|---|---|---|---|---|\n";
    for (const Json& s : m["sensitivity"])
      md += "| " + s.value("environment", std::string("?")) + " | " + num(s, "stem_length", 4) + " | " +
            num(s, "raw_steps_per_episode", 4) + " | " + ms(s, "train_nmse") + " | " + ms(s, "test_nmse") + " | " +
            ms(s, "effective_test", 1) + " |\n";
    md += "\n";
  }
  if (p.contains("test_nmse") && m.contains("test_nmse") && m["test_nmse"].contains("mean")) {
    const double ours = m["test_nmse"]["mean"].get<double>(), theirs = p["test_nmse"]["mean"].get<double>();
    std::snprintf(b, sizeof b,
                  "Our test NMSE is %.2f× the paper's (%s). Our mazes, controller and robot are inferred "
                  "(docs/experiments-tmaze.md), so the turning profiles and the actuator's variance (the NMSE's "
                  "denominator) differ from the paper's. The reactive controller is attracted by the cross of the "
                  "correct arm from the start, so the recorded robot drifts a few d.u. towards that side along the "
                  "stem: a cue that needs no memory of the sign; the memoryless baseline measures how far it gets. ",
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
      for (const Json& s : m["sensitivity"]) {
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
  return out;
}

}  // namespace rcnav::exp::tmaze
