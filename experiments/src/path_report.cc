// path_report.cc — the path kind's section of the reproduction report and its figures (the
// dreamed next to the recorded path, the dream's map, the position error over the dream), read
// from its result document (path.cc writes it and registers these).
#include <cmath>

#include "rcnav/exp/kind_reports.h"
#include "rcnav/exp/map_quality.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"

namespace rcnav::exp {

namespace {
std::string fmt_s(const Json& s, int digits = 3) { return fmt_mean_std(s, digits); }
}  // namespace

std::string report_path(const Json& r) {
  const Json& m = r["metrics"];
  std::string md;
  const int n = m["steps_close"].value("n", 0);
  const bool both = m.contains("one_step");  // documents from before both modes: the dream only
  const Json none = Json::object();
  const Json& os = both ? m["one_step"] : none;
  auto one = [&](std::initializer_list<const char*> path, int digits = 3) {
    const Json* j = &os;
    for (const char* k : path) {
      if (!j->is_object() || !j->contains(k)) return std::string("–");
      j = &(*j)[k];
    }
    return fmt_s(*j, digits);
  };
  const std::string test_steps = std::to_string(m["test_steps"].get<int>());
  md += "Dream (free run of all 20 outputs from the training state, " + std::to_string(n) +
        " reservoirs), beside the one-step (teacher-forced) prediction of the same readouts over the same " +
        test_steps + " recorded test rows:\n\n";
  md += "| measure | one step (teacher-forced, the reference) | dream (free run) |\n|---|---|---|\n";
  md += "| steps until the position error first exceeds " + fmt_num(m["pose_threshold"].get<double>(), 3) +
        " d.u. (of " + test_steps + ") | " + one({"steps_close"}, 1) + " | " + fmt_s(m["steps_close"], 1) + " |\n";
  md += "| mean position error over the " + test_steps + " recorded steps (d.u.) | " + one({"mean_pose_error"}, 1) +
        " | " + fmt_s(m["mean_pose_error"], 1) + " |\n";
  for (const auto& [w, e] : m["dream_nmse"].items())
    md += "| NMSE, first " + w + " steps: all / sensors / pose | " + one({"nmse", w.c_str(), "all"}) + " / " +
          one({"nmse", w.c_str(), "sensors"}) + " / " + one({"nmse", w.c_str(), "pose"}) + " | " + fmt_s(e["all"]) +
          " / " + fmt_s(e["sensors"]) + " / " + fmt_s(e["pose"]) + " |\n";
  md += "| target visits in " + std::to_string(m["dream_steps"].get<int>()) + " dream steps | – | " +
        fmt_s(m["visits"], 1) + " |\n";
  md += "| distinct targets visited | – | " + fmt_s(m["distinct_targets"], 2) + " |\n";
  md += "| share of dreams with a periodic visit sequence | – | " +
        fmt_num(m["periodic_share"].is_number() ? m["periodic_share"].get<double>() : 0.0, 3) + " |\n";
  md += "| dream map: mean / p90 distance to walls (d.u.) | – | " + fmt_s(m["dream_map"]["mean"], 1) + " / " +
        fmt_s(m["dream_map"]["p90"], 1) + " |\n";
  md += "| dream map: share within tolerance / coverage | – | " + fmt_s(m["dream_map"]["within"]) + " / " +
        fmt_s(m["dream_map"]["coverage"]) + " |\n";
  md += "\n";
  const Json& rm = m["real_map"];
  auto num = [](const Json& v) { return v.is_number() ? fmt_num(v.get<double>(), 3) : std::string("–"); };
  md += "| the real map and the mixed runs (part of the outputs forced) | ours (mean ± std) |\n|---|---|\n";
  md += "| real map (recorded test readings): mean / p90 / within / coverage | " + num(rm["mean"]) + " / " +
        num(rm["p90"]) + " / " + num(rm["within"]) + " / " + num(rm["coverage"]) + " |\n";
  md += "| force the pose → sensor NMSE | " + fmt_s(m["force_pose_sensor_nmse"]) + " |\n";
  md += "| force the sensors → pose NMSE / mean position error (d.u.) | " + fmt_s(m["force_sensors_pose_nmse"]) +
        " / " + fmt_s(m["force_sensors_mean_pose_error"], 1) + " |\n\n";
  if (both)
    md += "How the runs start (all alike): from the training state x(" + std::to_string(r.value("config", Json::object()).value("split", Json::object()).value("train", 0)) +
          ") (the end of a noise-free teacher-forced run over the last training segment), no warm-up, the first "
          "step feeding back the recorded outputs of that row. The one step then keeps feeding back the recorded sensors and pose of "
          "each row (what the readout predicts with its outputs fed back correctly); the dream feeds back all of its "
          "own outputs; the two forced variants (a mixed run each) feed back the recorded pose or the recorded "
          "sensors and their own other outputs. A cyclic path exists only in the dream.\n\n";
  std::string seq;
  for (const auto& v : m["real_visits"]) seq += std::to_string(v.get<int>());
  md += "Recorded path after training: target visit sequence `" + (seq.empty() ? std::string("-") : seq) +
        "` (targets numbered by object index), period " + std::to_string(m["real_period"].get<int>()) + ".\n\n";
  const Json& p = r["paper"];
  if (p.is_object() && p.contains("finding")) md += "Paper: " + p["finding"].get<std::string>() + "\n\n";
  if (p.is_object() && p.contains("comment")) md += p["comment"].get<std::string>() + "\n\n";
  return md;
}

std::map<std::string, std::string> figures_path(const Json& r) {
  std::map<std::string, std::string> f;
  const Json& a = r["arrays"];
  if (!a.contains("geometry")) return f;
  const Series walls = map_walls_series(a["geometry"]);
  Series real;
  real.label = "recorded path";
  real.color = "#7f8c8d";
  xy_from_json(a["real_path"], &real.x, &real.y);
  Series dream;
  dream.label = "dreamed path (run " + std::to_string(a.value("figure_run", 0)) + ")";
  dream.color = "#c0392b";
  xy_from_json(a["dream_path"], &dream.x, &dream.y);
  Series tg;
  tg.label = "targets";
  tg.color = "#27ae60";
  tg.line = false;
  tg.markers = true;
  tg.marker_radius = 6;
  xy_from_json(a["targets"], &tg.x, &tg.y);
  const std::string name = r["name"].get<std::string>();
  f["path"] = svg_plot({walls, real, dream, tg}, map_plot_options(name + ": recorded vs dreamed path"));
  Series dgrey = dream;
  dgrey.color = "#bbbbbb";
  f["dream_map"] =
      svg_plot({walls, dgrey, map_points_series(a["dream_map"], "dreamed sensor readings", "#111111")},
               map_plot_options(name + ": map generated by the dream (predicted sensors at the predicted pose)"));
  // position error over the dream
  Series e1, e2, th;
  e1.label = "run " + std::to_string(a.value("figure_run", 0));
  e2.label = "mean over runs";
  th.label = "threshold";
  th.color = "#999999";
  for (std::size_t s = 0; s < a["pose_error"].size(); ++s) {
    e1.x.push_back(static_cast<double>(s + 1));
    e1.y.push_back(a["pose_error"][s].is_number() ? a["pose_error"][s].get<double>() : NAN);
    e2.x.push_back(static_cast<double>(s + 1));
    e2.y.push_back(a["mean_pose_error"][s].is_number() ? a["mean_pose_error"][s].get<double>() : NAN);
  }
  double thr = r["metrics"].value("pose_threshold", 100.0);
  th.x = {1.0, static_cast<double>(e1.x.size())};
  th.y = {thr, thr};
  PlotOptions eo;
  eo.title = r["name"].get<std::string>() + ": position error of the dream";
  eo.xlabel = "dream step (samples)";
  eo.ylabel = "position error (d.u.)";
  f["pose_error"] = svg_plot({e1, e2, th}, eo);
  return f;
}

}  // namespace rcnav::exp
