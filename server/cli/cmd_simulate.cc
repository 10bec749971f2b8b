// `rcnav simulate`: run robots in an environment and write their datasets (and an SVG).
#include <cstdio>
#include <string>

#include "command.h"
#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/data/dataset_io.h"
#include "rcnav/sim/simulation.h"
#include "rcnav/sim/svg.h"

namespace {

const char* kUsage =
    "usage: rcnav simulate --env NAME|PATH --out PATH [--seed S] [--episodes E | --steps N]\n"
    "                      [--robots K] [--threads T] [--format csv|npy|npz] [--svg PATH]\n\n"
    "  --env NAME|PATH  a bundled environment or a .json file; bundled:\n"
    "                   {environments}\n"
    "  --out PATH       dataset file (csv, npz) or directory (npy); with K > 1 robots, robot i\n"
    "                   goes to PATH with '_r<i>' before the extension\n"
    "  --seed S         simulation seed (default 1)\n"
    "  --episodes E     T-maze episodes per robot (default 60 for T-mazes)\n"
    "  --steps N        raw steps per robot (required for non-T-maze environments)\n"
    "  --robots K       robots in the batch, ids 0..K-1 (default 1)\n"
    "  --threads T      threads (0 = all cores; default 0)\n"
    "  --format F       csv | npy | npz (default: from the extension of --out, else npz)\n"
    "  --svg PATH       also draw the environment and the trajectories";

std::string with_suffix(const std::string& path, int i, int k) {
  if (k == 1) return path;
  std::string suffix = "_r" + std::to_string(i);
  auto slash = path.find_last_of('/');
  auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + suffix;
  return path.substr(0, dot) + suffix + path.substr(dot);
}

int run_simulate(rcnav::cli::Args& args) {
  using namespace rcnav::sim;
  using namespace rcnav::data;
  std::string env_name = args.str("env");
  std::string out = args.str("out");
  long long seed = args.integer("seed", 1);
  bool has_episodes = args.has("episodes"), has_steps = args.has("steps");
  long long episodes = args.integer("episodes", 0);
  long long steps = args.integer("steps", 0);
  long long robots = args.integer("robots", 1);
  long long threads = args.integer("threads", 0);
  std::string format = args.str("format", "");
  std::string svg = args.str("svg", "");
  args.finish();
  if (env_name.empty()) throw rcnav::Error("--env", "is required");
  if (out.empty()) throw rcnav::Error("--out", "is required");
  rcnav::cli::check_output_file(svg, "--svg");
  if (seed < 0) throw rcnav::Error("--seed", "must be >= 0");
  if (has_episodes && has_steps) throw rcnav::Error("--steps", "give either --episodes or --steps, not both");
  if (robots < 1 || robots > 100000) throw rcnav::Error("--robots", "must be in [1, 100000]");
  if (threads < 0) throw rcnav::Error("--threads", "must be >= 0");
  if (format.empty()) {
    auto ends = [&](const char* e) {
      std::string s(e);
      return out.size() >= s.size() && out.compare(out.size() - s.size(), s.size(), s) == 0;
    };
    format = ends(".csv") ? "csv" : ends(".npz") ? "npz" : ends(".npy") || ends("/") ? "npy" : "npz";
  }
  DatasetFormat fmt = parse_dataset_format(format, "--format");
  // a file per robot (csv, npz) is written where --out says: its folder must take it (a npy
  // dataset is a folder of its own, made when it is written)
  if (fmt != DatasetFormat::kNpy) rcnav::cli::check_output_file(out, "--out");

  Environment env = load_environment(env_name);
  SimulateOptions o;
  o.seed = static_cast<std::uint64_t>(seed);
  o.robots = static_cast<int>(robots);
  if (has_steps) {
    if (steps < 1) throw rcnav::Error("--steps", "must be at least 1");
    o.steps = steps;
  } else if (env.protocol.kind == ProtocolKind::kTMaze) {
    o.episodes = has_episodes ? static_cast<int>(episodes) : 60;
    if (o.episodes < 1) throw rcnav::Error("--episodes", "must be at least 1");
  } else {
    throw rcnav::Error(has_episodes ? "--episodes" : "--steps",
                       "environment '" + env.name + "' (protocol " + protocol_name(env.protocol.kind) +
                           ") has no episodes; give --steps N");
  }
  rcnav::ExecutionContext ctx(static_cast<int>(threads));
  std::vector<Dataset> data = simulate(env, o, ctx);
  std::vector<const Dataset*> ptrs;
  for (int i = 0; i < o.robots; ++i) {
    std::string path = with_suffix(out, i, o.robots);
    write_dataset(data[i], path, fmt);
    int eps = data[i].episode.empty() ? 0 : data[i].episode.back() + (o.episodes > 0 ? 1 : 0);
    std::printf("robot %d: %zu steps, %d episodes -> %s (%s)\n", i, data[i].steps(), eps, path.c_str(),
                dataset_format_name(fmt));
    ptrs.push_back(&data[i]);
  }
  if (!svg.empty()) {
    SvgOptions so;
    write_text_file(svg, render_svg(env, ptrs, so));
    std::printf("svg -> %s\n", svg.c_str());
  }
  return 0;
}

}  // namespace

RCNAV_COMMAND(simulate, "run robots in an environment and write their datasets", kUsage, run_simulate);
