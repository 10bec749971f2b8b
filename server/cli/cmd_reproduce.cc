// `rcnav reproduce`: run every preset and write the reproduction report.
#include <chrono>
#include <cstdio>

#include <filesystem>

#include "command.h"
#include "launched_farm.h"
#include "progress.h"
#include "rcnav/core/error.h"
#include "rcnav/exp/report.h"

namespace {

const char* kUsage =
    "usage: rcnav reproduce [--out DIR] [--only a,b,...] [--threads N] [--max-runs N] [--quiet]\n"
    "       rcnav reproduce --resume DIR [--only a,b,...] [--max-runs N]\n"
    "       mpirun -np P rcnav reproduce --out DIR ...     (over MPI ranks: docs/scaling.md)\n\n"
    "Runs every experiment preset (listed in experiments/reproduce.json; side by side, one per thread,\n"
    "or one at a time per MPI rank — the numbers do not depend on it) and writes DIR/REPORT.md\n"
    "with each table next to the paper's published numbers, DIR/figures/*.svg and DIR/results/*.json\n"
    "(the same bytes for any threads and ranks), this run's times in DIR/TIMINGS.md and\n"
    "DIR/timings.json, and DIR/journal.jsonl, the experiments finished so far.\n"
    "Before they start, it prints one line per experiment: its estimated work and peak memory.\n\n"
    "  --out DIR      output folder (default: reproduction)\n"
    "  --resume DIR   go on with an interrupted run into DIR: the experiments of its journal are\n"
    "                 taken, the rest run (give the --only and --max-runs it was started with)\n"
    "  --only LIST    comma-separated preset names instead of all\n"
    "  --threads N    threads (0 = all cores, the default; results do not depend on it)\n"
    "  --max-runs N   cap the number of reservoirs of every experiment (a quick, smaller report)\n"
    "  --quiet        no estimate lines and no progress display\n";

int reproduce_cmd(rcnav::cli::Args& args) {
  using namespace rcnav;
  exp::ReproduceOptions o;
  const std::string resume = args.str("resume", "");
  o.out_dir = args.str("out", resume.empty() ? "reproduction" : resume);
  if (!resume.empty() && o.out_dir != resume) throw Error("--out", "a resumed run writes to its own folder (--resume DIR)");
  o.resume = !resume.empty();
  o.journal = (std::filesystem::path(o.out_dir) / "journal.jsonl").string();
  o.farm = cli::launched_farm();
  std::string only = args.str("only", "");
  int threads = static_cast<int>(args.integer("threads", 0));
  o.max_runs = static_cast<int>(args.integer("max-runs", 0));
  bool quiet = args.flag("quiet");
  args.finish();
  if (!args.positional().empty()) throw Error(args.positional()[0], "unexpected argument");
  if (threads < 0) throw Error("--threads", "must be >= 0");
  if (o.max_runs < 0) throw Error("--max-runs", "must be >= 0");
  for (std::size_t p = 0; !only.empty() && p <= only.size();) {
    auto q = only.find(',', p);
    if (q == std::string::npos) q = only.size();
    if (q > p) o.names.push_back(only.substr(p, q - p));
    p = q + 1;
  }
  const bool rank0 = !o.farm || o.farm->coordinator();
  if (!rank0) quiet = true;
  if (!quiet)
    o.on_parsed = [](const std::vector<exp::Experiment>& es) {
      for (const exp::Experiment& e : es) std::printf("%-28s %s\n", e.name.c_str(), exp::estimate_line(e).c_str());
      std::fflush(stdout);
    };
  ExecutionContext ctx(threads);
  cli::ProgressLine progress(!quiet);
  exp::RunContext rc;
  rc.ctx = &ctx;
  rc.progress = [&](std::string_view stage, double f) { progress.update(stage, f); };
  auto t0 = std::chrono::steady_clock::now();
  auto results = exp::reproduce(o, rc);
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish();
  if (!rank0) return 0;
  double total = 0;
  std::printf("%-28s %-16s %10s\n", "experiment", "kind", "time (s)");
  for (const auto& r : results) {
    double t = r["timings"].value("total_s", 0.0);
    total += t;
    std::printf("%-28s %-16s %10.3f\n", r["name"].get<std::string>().c_str(), r["kind"].get<std::string>().c_str(), t);
  }
  std::printf("%-28s %-16s %10.3f\n%-28s %-16s %10.3f\n\nreport: %s/REPORT.md\n", "sum (one core each)", "", total,
              "wall (side by side)", "", wall, o.out_dir.c_str());
  return 0;
}

}  // namespace

RCNAV_COMMAND(reproduce, "run every experiment preset and write REPORT.md with figures", kUsage, reproduce_cmd);
