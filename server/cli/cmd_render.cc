// `rcnav render`: draw an environment (optionally with a recorded trajectory) as SVG.
#include <cstdio>
#include <string>

#include "command.h"
#include "rcnav/core/error.h"
#include "rcnav/data/dataset_io.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/svg.h"

namespace {

const char* kUsage =
    "usage: rcnav render --env NAME|PATH --out FILE.svg [--dataset PATH] [--hits] [--scale S]\n\n"
    "  --env NAME|PATH  a bundled environment or a .json file; bundled:\n"
    "                   {environments}\n"
    "  --out FILE       SVG file to write\n"
    "  --dataset PATH   draw the trajectory of a dataset (.npz file or npy directory)\n"
    "  --hits           also draw the distance-sensor hit points of the dataset\n"
    "  --scale S        pixels per distance unit (default 0.5)";

int run_render(rcnav::cli::Args& args) {
  using namespace rcnav::sim;
  using namespace rcnav::data;
  std::string env_name = args.str("env");
  std::string out = args.str("out");
  std::string dataset = args.str("dataset", "");
  bool hits = args.flag("hits");
  double scale = args.number("scale", 0.5);
  args.finish();
  if (env_name.empty()) throw rcnav::Error("--env", "is required");
  if (out.empty()) throw rcnav::Error("--out", "is required");
  if (!(scale > 0.0 && scale <= 100.0)) throw rcnav::Error("--scale", "must be in (0, 100]");
  if (hits && dataset.empty()) throw rcnav::Error("--hits", "needs --dataset");
  Environment env = load_environment(env_name);
  SvgOptions so;
  so.scale = scale;
  so.hits = hits;
  std::vector<const Dataset*> ptrs;
  Dataset ds;
  if (!dataset.empty()) {
    ds = read_dataset(dataset);
    ptrs.push_back(&ds);
  }
  write_text_file(out, render_svg(env, ptrs, so));
  std::printf("%s -> %s\n", env.name.c_str(), out.c_str());
  return 0;
}

}  // namespace

RCNAV_COMMAND(render, "draw an environment (and a recorded trajectory) as SVG", kUsage, run_render);
