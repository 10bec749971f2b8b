#include "rcnav/exp/report.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>

#include <sys/resource.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"

namespace rcnav::exp {

namespace fs = std::filesystem;

std::string fmt_num(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

std::string fmt_mean_std(const Json& s, int digits) {
  if (!s.is_object() || !s.contains("mean")) return "–";
  char b[96];
  std::snprintf(b, sizeof b, "%.*f ± %.*f", digits, s["mean"].get<double>(), digits, s["std"].get<double>());
  return b;
}

// user + system CPU time of the whole process so far
static double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

static void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(ErrorCode::kIo, p.string(), "cannot open file for writing");
  out << text;
  if (!out) throw Error(ErrorCode::kIo, p.string(), "write failed");
}

namespace {

// ---- the paper's qualitative findings, checked against the results ----------------------------

const Json* result_named(const std::vector<Json>& results, const std::string& name) {
  for (const Json& r : results)
    if (r.value("name", "") == name) return &r;
  return nullptr;
}

// j[path...] as a number: a summary's mean, or the number itself; NaN when absent
double number_at(const Json* j, std::initializer_list<const char*> path) {
  for (const char* k : path) {
    if (j == nullptr || !j->is_object() || !j->contains(k)) return std::nan("");
    j = &(*j)[k];
  }
  if (j->is_object() && j->contains("mean")) return (*j)["mean"].get<double>();
  return j->is_number() ? j->get<double>() : std::nan("");
}

// r.metrics[path...] and r.config.paper[path...] (r may be null)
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

struct Finding {
  std::string finding, paper, ours, verdict, why;
};

// Each check runs only when the presets it needs are among the results. The verdict is computed
// from the numbers; the "why" text is our reading of the diagnosis in docs/ (it names the doc).
std::vector<Finding> paper_findings(const std::vector<Json>& results) {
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
  {
    const Json *l4 = result_named(results, "localisation_e4"), *l5 = result_named(results, "localisation_e5"),
               *l4a = result_named(results, "localisation_e4_arms"),
               *l4c = result_named(results, "localisation_e4_cycle");
    const double a = metric(l4, {"nmse"}), b = metric(l5, {"nmse"}), arms = metric(l4a, {"nmse"}),
                 cycle = metric(l4c, {"nmse"}),
                 frt = metric(result_named(results, "localisation_e4_free_run_training"), {"nmse"});
    const double pa = paper_number(l4, {"nmse"}), pb = paper_number(l5, {"nmse"});
    if (all_finite({a, b})) {
      Finding f;
      f.finding = "E4 localisation error (free run) far below E5's";
      f.paper = "E4 " + fmt_num(pa, 3) + " vs E5 " + fmt_num(pb, 3) + " (" + fmt_num(pb / pa, 3) + "x lower)";
      f.ours = "E4 " + fmt_num(a, 3) + " vs E5 " + fmt_num(b, 3) +
               (std::isfinite(arms) ? "; E4 with the two arm targets only: " + fmt_num(arms, 3) : "") +
               (std::isfinite(cycle) ? "; E4 with a periodic target order (diagnostic): " + fmt_num(cycle, 3) : "");
      f.verdict = a * 3.0 <= b ? "holds" : (a < b ? "holds, much weaker" : "does not hold");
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
    const double a = metric(c4, {"nmse"}), b = metric(c5, {"nmse"});
    const double ta = metric(result_named(results, "localisation_e4"), {"nmse"}),
                 tb = metric(result_named(results, "localisation_e5"), {"nmse"});
    if (all_finite({a, b})) {
      Finding f;
      f.finding = "Beyond the paper: E4 localisation far below E5's with free-run training";
      f.paper = "– (teacher forcing only)";
      f.ours = "E4 " + fmt_num(a, 3) + " vs E5 " + fmt_num(b, 3) + " (" + fmt_num(b / a, 3) + "x lower)" +
               (all_finite({ta, tb}) ? "; teacher-forced: E4 " + fmt_num(ta, 3) + ", E5 " + fmt_num(tb, 3) : "");
      f.verdict = a * 3.0 <= b ? "holds" : (a < b ? "holds, much weaker" : "does not hold");
      f.why = "Not the paper's method: after the teacher-forced fit, 10 rounds run the readout free from teacher-forced "
              "states along the training data and add those states, with the desired targets, to the regression, so "
              "the readout learns to correct the errors of its own free run (docs/experiments-localisation.md, "
              "part 5). It lowers E4's free-run error" + (std::isfinite(ta) ? " " + fmt_num(ta / a, 2) + "x" : "") +
              " and gives the paper's ordering, but E4 stays " + fmt_num(a / paper_number(c4, {"nmse"}), 2) +
              "x the paper's error.";
      out.push_back(f);
    }
  }
  {
    const Json* fs5 = result_named(results, "faulty_sensors_e5");
    if (fs5 != nullptr && (*fs5)["metrics"].contains("curve") && (*fs5)["metrics"]["curve"].size() >= 2) {
      const Json& c = (*fs5)["metrics"]["curve"];
      const double s2a = c.front()["setup2"]["mean"].get<double>(), s2b = c.back()["setup2"]["mean"].get<double>();
      const double s4a = c.front()["setup4"]["mean"].get<double>(), s4b = c.back()["setup4"]["mean"].get<double>();
      const int kmax = c.back()["k"].get<int>();
      Finding f;
      f.finding = "Fig. 7: Setup 4 stays nearly flat as sensors break, Setup 2 degrades";
      f.paper = "curves only (Setup 2 degrades gracefully, Setup 4 copes very well)";
      f.ours = "k = 0 → " + std::to_string(kmax) + ": Setup 2 " + fmt_num(s2a, 3) + " → " + fmt_num(s2b, 3) +
               ", Setup 4 " + fmt_num(s4a, 3) + " → " + fmt_num(s4b, 3);
      f.verdict = (s4b - s4a) * 10.0 < (s2b - s2a) ? "holds" : "does not hold";
      out.push_back(f);
    }
  }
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
  {
    const Json* pe = result_named(results, "path_e4");
    const double share = metric(pe, {"periodic_share"}), visits = metric(pe, {"visits"}),
                 close = metric(pe, {"steps_close"});
    if (all_finite({share, visits})) {
      Finding f;
      f.finding = "The dream follows a cyclic path through the targets";
      f.paper = "cyclic predicted path, long corridor rebuilt well (Fig. 12)";
      f.ours = "share of periodic dreams " + fmt_num(share, 3) + ", target visits per dream " + fmt_num(visits, 3) +
               ", dream within 100 d.u. of the real path for " + fmt_num(close, 3) + " samples";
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
               (std::isfinite(distinct) ? ", distinct targets " + fmt_num(distinct, 3) : "");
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

}  // namespace

std::string findings_markdown(const std::vector<Json>& results) {
  const std::vector<Finding> fs = paper_findings(results);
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


std::string report_markdown(const std::vector<Json>& results, double total_seconds, int threads,
                            double cpu_seconds) {
  std::string md;
  md += "# rcnav reproduction report\n\n";
  md += "Antonelo, Schrauwen, Van Campenhout, \"Generative modeling of autonomous robots and their environments "
        "using Reservoir Computing\", Neural Processing Letters 2008 — every experiment rerun on rcnav's own "
        "simulator, side by side with the published figures.\n\n";
  md += "Generated by `rcnav reproduce` (rcnav " RCNAV_VERSION "), " + std::to_string(threads) +
        " threads (the experiments run side by side, one per thread; each experiment's time below is on one "
        "core), OpenBLAS kernel " + openblas_core_name() + ". **Whole reproduction: " + fmt_num(total_seconds, 3) +
        " s** wall" + (cpu_seconds >= 0 ? " (" + fmt_num(cpu_seconds, 3) + " s of CPU)" : std::string()) + ".\n\n";
  md += "| experiment | kind | runs | time (s) |\n|---|---|---|---|\n";
  for (const auto& r : results)
    md += "| " + r["name"].get<std::string>() + " | " + r["kind"].get<std::string>() + " | " +
          std::to_string(r["config"].value("runs", 1)) + " | " + fmt_num(r["timings"]["total_s"].get<double>(), 3) +
          " |\n";
  md += "\n";
  md += findings_markdown(results);
  for (const auto& r : results) {
    const ExperimentKind& k = find_kind(r["kind"].get<std::string>());
    md += "## " + r["name"].get<std::string>() + "\n\n";
    if (r["config"].contains("description")) md += r["config"]["description"].get<std::string>() + "\n\n";
    if (k.report_markdown) md += k.report_markdown(r) + "\n";
    if (k.figures) {
      for (const auto& [stem, svg] : k.figures(r)) {
        std::string f = "figures/" + r["name"].get<std::string>() + "_" + stem + ".svg";
        md += "![" + stem + "](" + f + ")\n\n";
      }
    }
  }
  return md;
}

std::vector<Json> reproduce(const ReproduceOptions& o, const RunContext& rc) {
  const PresetPlan plan = o.names.empty() ? preset_plan(o.experiments_dir) : PresetPlan{o.names, {}};
  const std::vector<std::string>& names = plan.order;
  fs::create_directories(fs::path(o.out_dir) / "results");
  fs::create_directories(fs::path(o.out_dir) / "figures");
  // parse every experiment first, so a bad file fails before anything runs
  std::vector<Experiment> configs;
  for (const auto& name : names) {
    Json cfg = read_experiment(name, o.experiments_dir);
    if (o.max_runs > 0 && cfg.value("runs", 1) > o.max_runs) cfg["runs"] = o.max_runs;
    configs.push_back(Experiment::parse(cfg));
  }
  if (o.on_parsed) o.on_parsed(configs);
  ExecutionContext* ctx = rc.ctx;
  std::unique_ptr<ExecutionContext> own;
  if (ctx == nullptr) {
    own = std::make_unique<ExecutionContext>(0);
    ctx = own.get();
  }
  // Experiments are independent and their numbers do not depend on the thread count, so they run
  // side by side, one per core: inside a work item every parallel_for of the experiment runs
  // serially on that core (the context's nesting rule). Progress = share of experiments done.
  // execution order: reproduce.json's start_first (the long ones) first, then the rest in order
  std::vector<std::size_t> exec;
  for (const std::string& f : plan.start_first)
    exec.push_back(static_cast<std::size_t>(std::find(names.begin(), names.end(), f) - names.begin()));
  for (std::size_t i = 0; i < names.size(); ++i)
    if (std::find(exec.begin(), exec.end(), i) == exec.end()) exec.push_back(i);
  std::vector<Json> results(names.size());
  std::mutex progress_mu;
  std::size_t done = 0;
  auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = cpu_seconds();
  ctx->parallel_for(names.size(), [&](std::size_t e) {
    const std::size_t i = exec[e];
    rc.check_cancel();
    RunContext sub = rc;
    sub.ctx = ctx;
    const std::string& name = names[i];
    sub.progress = [&](std::string_view stage, double) {
      std::lock_guard<std::mutex> lk(progress_mu);
      rc.report(name + ": " + std::string(stage), static_cast<double>(done) / names.size());
    };
    Json res = run_experiment(configs[i], sub);
    write_text(fs::path(o.out_dir) / "results" / (name + ".json"), res.dump(1));
    const ExperimentKind& k = find_kind(res["kind"].get<std::string>());
    if (k.figures)
      for (const auto& [stem, svg] : k.figures(res))
        write_text(fs::path(o.out_dir) / "figures" / (name + "_" + stem + ".svg"), svg);
    results[i] = std::move(res);
    std::lock_guard<std::mutex> lk(progress_mu);
    ++done;
    rc.report(name + ": done", static_cast<double>(done) / names.size());
  });
  double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_text(fs::path(o.out_dir) / "REPORT.md", report_markdown(results, total, ctx->threads(), cpu_seconds() - cpu0));
  return results;
}

}  // namespace rcnav::exp
