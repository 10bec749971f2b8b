// `rcnav run <experiment.json | preset>`: run one experiment, print its table, save the result.
#include <cstdio>

#include "command.h"
#include "progress.h"
#include "rcnav/core/error.h"
#include "rcnav/core/file_io.h"
#include "rcnav/exp/experiment.h"

namespace {

const char* kUsage =
    "usage: rcnav run <experiment.json | preset name> [--out result.json] [--threads N] [--runs N] [--quiet]\n\n"
    "Runs one experiment (a JSON file, or a preset from the experiments folder, e.g. tmaze_e1), shows\n"
    "progress on stderr, prints its table next to the paper's numbers and writes the full result\n"
    "document (metrics, per-run values, arrays for plots). Before it starts, it prints the estimated\n"
    "work and peak memory, with the config field responsible for the most of each.\n\n"
    "  --out PATH    where to write the result JSON (default: <name>.result.json)\n"
    "  --threads N   threads (0 = all cores, the default; results do not depend on it)\n"
    "  --runs N      override the experiment's number of reservoirs\n"
    "  --quiet       no estimate line and no progress display\n";

int run_cmd(rcnav::cli::Args& args) {
  using namespace rcnav;
  std::string out = args.str("out", "");
  int threads = static_cast<int>(args.integer("threads", 0));
  long long runs = args.integer("runs", 0);
  bool quiet = args.flag("quiet");
  args.finish();
  if (args.positional().size() != 1) throw Error("experiment", "give exactly one experiment file or preset name");
  Json cfg = exp::read_experiment(args.positional()[0]);
  if (runs > 0) cfg["runs"] = runs;
  if (threads < 0) throw Error("--threads", "must be >= 0");
  const exp::Experiment e = exp::Experiment::parse(cfg);
  if (out.empty()) out = e.name + ".result.json";
  cli::check_output_file(out, "--out");
  if (!quiet) std::printf("%s\n", exp::estimate_line(e).c_str());
  ExecutionContext ctx(threads);
  cli::ProgressLine progress(!quiet);
  exp::RunContext rc;
  rc.ctx = &ctx;
  rc.progress = [&](std::string_view stage, double f) { progress.update(stage, f); };
  Json res = exp::run_experiment(e, rc);
  progress.finish();
  const auto& kind = exp::find_kind(res["kind"].get<std::string>());
  std::printf("%s (%s), %d runs, %.3f s on %d threads\n\n", res["name"].get<std::string>().c_str(),
              kind.name.c_str(), e.runs, res["timings"]["total_s"].get<double>(), ctx.threads());
  if (kind.report_markdown) std::printf("%s\n", kind.report_markdown(res).c_str());
  write_file(out, res.dump(1) + "\n", "--out");
  std::printf("result: %s\n", out.c_str());
  return 0;
}

}  // namespace

RCNAV_COMMAND(run, "run one experiment (a JSON file or a preset) and print its table", kUsage, run_cmd);
