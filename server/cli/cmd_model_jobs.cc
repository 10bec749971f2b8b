// `rcnav train`, `rcnav evaluate`, `rcnav dream`: the service's train / evaluate / dream jobs
// run in this process against a data directory (rcnav/server/local_jobs.h), on a dataset id or
// a file of the user's own (imported first, as `rcnav dataset import` does).
#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <string>

#include "command.h"
#include "progress.h"
#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "launched_farm.h"
#include "rcnav/server/local_jobs.h"
#include "rcnav/core/file_io.h"

namespace {

using rcnav::Error;
using rcnav::Json;

const char* kCommon =
    "  --data-dir DIR    the store (default rcnav-data, as `rcnav serve`; not while a server runs on it)\n"
    "  --threads N       threads (0 = all cores, the default; results do not depend on it)\n"
    "  --quiet           no progress line\n";

// a JSON flag (an object), or absent
void json_flag(rcnav::cli::Args& args, const char* flag, const char* field, Json& body) {
  if (!args.has(flag)) return;
  const std::string text = args.str(flag);
  Json j = rcnav::parse_json(text, std::string("--") + flag);
  if (!j.is_object()) throw Error(std::string("--") + flag, "expected a JSON object, e.g. '{\"size\": 200}'");
  body[field] = j;
}

void int_flag(rcnav::cli::Args& args, const char* flag, const char* field, Json& body) {
  if (args.has(flag)) body[field] = args.integer(flag, 0);
}

void names_flag(rcnav::cli::Args& args, const char* flag, Json& body) {
  if (args.has(flag)) body[flag] = rcnav::server::split_names(args.str(flag));
}

// a job of `kind` with the rows flags every kind takes
rcnav::server::LocalJob new_job(rcnav::cli::Args& args, const char* kind) {
  rcnav::server::LocalJob job;
  job.body = {{"kind", kind}};
  int_flag(args, "begin", "begin", job.body);
  int_flag(args, "end", "end", job.body);
  return job;
}

struct Run {
  std::string dir;
  int threads = 0;
  bool quiet = false;
};

Run common(rcnav::cli::Args& args) {
  Run r;
  r.dir = args.str("data-dir", "rcnav-data");
  r.threads = static_cast<int>(args.integer("threads", 0));
  r.quiet = args.flag("quiet");
  if (r.threads < 0) throw Error("--threads", "must be >= 0");
  return r;
}

rcnav::server::LocalJobResult execute(const Run& r, rcnav::server::LocalJob job) {
  rcnav::ExecutionContext ctx(r.threads);
  rcnav::cli::ProgressLine progress(!r.quiet);
  auto out = rcnav::server::run_local_job(r.dir, std::move(job), ctx,
                                          [&](std::string_view stage, double f) { progress.update(stage, f); });
  progress.finish();
  if (out.imported) std::printf("dataset %s imported\n", out.dataset.c_str());
  std::printf("%s\n", rcnav::dump_json(out.metrics).c_str());
  return out;
}

void write_result(const std::string& path, const Json& result) {
  if (path.empty()) return;
  rcnav::write_file(path, rcnav::dump_json(result) + "\n", path);
  std::printf("result: %s\n", path.c_str());
}

// ---- train

const std::string kTrainUsage = std::string(
    "usage: rcnav train DATA [--inputs A,B | --no-inputs] [--outputs Y] [--reservoir JSON] [--readout JSON]\n"
    "                   [--washout N] [--begin R] [--end R] [--out MODEL_DIR] [--data-dir DIR]\n\n"
    "Trains a reservoir's readout on DATA as a train job does (docs/server.md, \"train\"): DATA is a\n"
    "dataset id of DIR, or a file (CSV with a header, .npy, .npz) imported first. Prints the job's\n"
    "metrics (the model's id, λ, training NMSE); the model is stored in DIR (GET /v1/models lists it).\n\n"
    "  --inputs LIST     input columns (a table) or channels (a robot dataset); default: the table's\n"
    "                    inputs given at import, or distance,colour\n"
    "  --no-inputs       no inputs at all: a generator driven by its fed-back outputs (with feedback)\n"
    "  --outputs LIST    output columns or channels (default: the table's outputs, or x_norm,y_norm)\n"
    "  --reservoir JSON  reservoir parameters, e.g. '{\"size\": 200, \"spectral_radius\": 0.9, \"feedback\": true}'\n"
    "  --readout JSON    readout options, e.g. '{\"cv\": null, \"ridge\": {\"lambda\": 1e-6}}' (default: λ by CV)\n"
    "  --washout N       leading rows whose states are not fitted (default 100)\n"
    "  --begin R, --end R  the rows used (default all)\n"
    "  --out MODEL_DIR   also copy the model directory there (rcnav/esn/model_io.h format)\n"
    "  --import-inputs LIST, --import-outputs LIST, --columns LIST  roles / names of an imported file\n") + kCommon;

int run_train(rcnav::cli::Args& args) {
  Run r = common(args);
  rcnav::server::LocalJob job = new_job(args, "train");
  names_flag(args, "inputs", job.body);
  if (args.flag("no-inputs")) {
    if (job.body.contains("inputs")) throw Error("--no-inputs", "give either --inputs or --no-inputs");
    job.body["inputs"] = Json::array();
  }
  names_flag(args, "outputs", job.body);
  json_flag(args, "reservoir", "reservoir", job.body);
  json_flag(args, "readout", "readout", job.body);
  int_flag(args, "washout", "washout", job.body);
  const std::string out = args.str("out", "");
  job.import.inputs = rcnav::server::split_names(args.str("import-inputs", ""));
  job.import.outputs = rcnav::server::split_names(args.str("import-outputs", ""));
  job.import.columns = rcnav::server::split_names(args.str("columns", ""));
  args.finish();
  if (args.positional().size() != 1) throw Error("DATA", "give one dataset id or file");
  job.data = args.positional()[0];
  auto res = execute(r, std::move(job));
  if (!out.empty()) {
    const std::string model = res.metrics.at("model").get<std::string>();
    std::error_code ec;
    std::filesystem::copy(rcnav::server::local_model_path(r.dir, model), out,
                          std::filesystem::copy_options::recursive | std::filesystem::copy_options::overwrite_existing, ec);
    if (ec) throw Error(rcnav::ErrorCode::kIo, "--out", "cannot copy the model to " + out + ": " + ec.message());
    std::printf("model: %s\n", out.c_str());
  }
  return 0;
}

// ---- evaluate and dream

const std::string kEvaluateUsage = std::string(
    "usage: rcnav evaluate MODEL DATA [--mode teacher_forced|free] [--warmup N] [--begin R] [--end R]\n"
    "                      [--broken-sensors 3,4] [--state-noise] [--full-arrays] [--out RESULT.json] [--data-dir DIR]\n\n"
    "Runs a stored model (its id) on DATA (a dataset id, or a file imported first) as an evaluate job\n"
    "does: prints the metrics (NMSE per output, diverged_at in free run), and with --out writes the\n"
    "result document (predicted and desired series, thinned to 4000 points; --full-arrays also stores every\n"
    "row as a table dataset, named in the result's full_arrays).\n\n") + kCommon;

// what evaluate and dream share: the noise and arrays flags, MODEL DATA, the run, --out
int run_stored_model(rcnav::cli::Args& args, const Run& r, rcnav::server::LocalJob job) {
  if (args.flag("state-noise")) job.body["state_noise"] = true;
  if (args.flag("full-arrays")) job.body["arrays"] = "full";
  const std::string out = args.str("out", "");
  args.finish();
  rcnav::cli::check_output_file(out, "--out");
  if (args.positional().size() != 2) throw Error("MODEL", "give a model id and a dataset id or file");
  job.body["model"] = args.positional()[0];
  job.data = args.positional()[1];
  write_result(out, execute(r, std::move(job)).result);
  return 0;
}

int run_evaluate(rcnav::cli::Args& args) {
  Run r = common(args);
  rcnav::server::LocalJob job = new_job(args, "evaluate");
  if (args.has("mode")) job.body["mode"] = args.str("mode");
  int_flag(args, "warmup", "warmup", job.body);
  if (args.has("broken-sensors")) {
    Json b = Json::array();
    for (const auto& s : rcnav::server::split_names(args.str("broken-sensors"))) {
      int v = -1;
      auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (ec != std::errc() || p != s.data() + s.size())
        throw Error("--broken-sensors", "expected sensor numbers 0..16, got '" + s + "'");
      b.push_back(v);
    }
    job.body["broken_sensors"] = b;
  }
  return run_stored_model(args, r, std::move(job));
}

const std::string kDreamUsage = std::string(
    "usage: rcnav dream MODEL DATA [--prefix N] [--steps N] [--state-noise] [--full-arrays] [--out RESULT.json]\n"
    "                   [--data-dir DIR]\n\n"
    "Runs a stored model teacher-forced through the first --prefix rows of DATA, then free for --steps\n"
    "(the model must feed its outputs back); prints the metrics against the real rows (diverged_at:\n"
    "the first row far outside their range), and with --out writes the generated and real series.\n\n") +
    kCommon;

int run_dream(rcnav::cli::Args& args) {
  Run r = common(args);
  rcnav::server::LocalJob job;
  job.body = {{"kind", "dream"}};  // a dream has no row range: its prefix and steps
  int_flag(args, "prefix", "prefix", job.body);
  int_flag(args, "steps", "steps", job.body);
  return run_stored_model(args, r, std::move(job));
}

}  // namespace

RCNAV_COMMAND(train, "train a readout on a dataset (an id or your own file) and store the model", kTrainUsage,
              run_train);
RCNAV_COMMAND(evaluate, "run a stored model on a dataset, one step ahead or free", kEvaluateUsage, run_evaluate);
RCNAV_COMMAND(dream, "let a stored model with feedback generate from a dataset's prefix", kDreamUsage, run_dream);

namespace {

const std::string kSweepUsage = std::string(
    "usage: rcnav sweep CONFIG.json [--data DATA] [--out DIR | --out RESULT.json] [--top N] [--data-dir DIR]\n"
    "       rcnav sweep --resume DIR [CONFIG.json] [--data-dir DIR]\n"
    "       mpirun -np P rcnav sweep CONFIG.json --out DIR ...     (over MPI ranks: docs/scaling.md)\n\n"
    "Runs a sweep job (docs/server.md, \"sweep\") from its request in CONFIG.json, e.g.\n"
    "  {\"kind\": \"sweep\", \"dataset\": \"ds_...\", \"inputs\": [], \"outputs\": [\"x\"],\n"
    "   \"reservoir\": {\"size\": 200, \"feedback\": true}, \"end\": 4000,\n"
    "   \"scores\": [\"free_run_nmse\", \"one_step_nmse\"], \"horizon\": 500,\n"
    "   \"grid\": {\"spectral_radius\": [0.8, 1.0, 1.2], \"leak_rate\": {\"from\": 0.2, \"to\": 1, \"num\": 5}},\n"
    "   \"seeds\": 3}\n"
    "(\"search\": \"random\", \"samples\": N draws N points from the lists and ranges instead.)\n"
    "--data gives the dataset instead (an id, or a file imported first). Prints the leaderboard's\n"
    "best rows (each score, mean ± std over the seeds; the first ranks) and the best point's\n"
    "stored model.\n\n"
    "  --top N           rows of the leaderboard printed (default 10)\n"
    "  --out RESULT.json also write the whole result document (as GET /v1/jobs/{id}/result)\n"
    "  --out DIR         (a path not ending in .json) write the folder of a sweep run:\n"
    "                      config.json   the request as run (the dataset by id)\n"
    "                      journal.jsonl the finished batches, appended as they finish\n"
    "                      result.json   the result document without the two numbers of this run\n"
    "                                    alone (the stored model's id, each point's wall_seconds):\n"
    "                                    the same bytes for any number of ranks and threads\n"
    "                      model/        the best point's model (rcnav/esn/model_io.h)\n"
    "                      run.json      the model's id in the store, the ranks, and each batch's\n"
    "                                    rank and seconds\n"
    "  --resume DIR      go on with an interrupted `--out DIR` run: its finished batches are taken\n"
    "                    from DIR/journal.jsonl, the rest computed; the same final bytes\n"
    "  --limits FILE     the limits to check the request against, a JSON object of the service's\n"
    "                    limit names (what `rcnav serve --sweep-launcher` passes; default: its defaults)\n") + kCommon;

// "...json": the result document alone; anything else: the folder of a sweep run
bool is_json_path(const std::string& p) { return p.size() >= 5 && p.compare(p.size() - 5, 5, ".json") == 0; }

void write_text_file(const std::filesystem::path& path, const std::string& text) {
  rcnav::write_file(path.string(), text, "--out");
}

// The sweep's result without what only this run has (the stored model's id, wall seconds):
// result.json of a `--out DIR` run; the rest is returned for run.json.
Json split_run_facts(Json& result) {
  Json facts = Json::object();
  Json& best = result["metrics"]["best"];
  if (best.is_object() && best.contains("model")) {
    facts["model"] = best["model"];
    best.erase("model");
  }
  Json seconds = Json::object();
  for (Json& e : result["leaderboard"]) {
    seconds[std::to_string(e["point"].get<long long>())] = e["cost"]["wall_seconds"];
    e["cost"].erase("wall_seconds");
  }
  facts["point_wall_seconds"] = seconds;
  return facts;
}

int run_sweep(rcnav::cli::Args& args) {
  namespace fs = std::filesystem;
  Run r = common(args);
  rcnav::server::LocalJob job;
  job.data = args.str("data", "");
  const std::string resume = args.str("resume", "");
  const std::string out = args.str("out", resume);
  const long long top = args.integer("top", 10);
  const std::string limits_file = args.str("limits", "");
  args.finish();
  if (!resume.empty() && out != resume) throw Error("--out", "a resumed run writes to its own folder (--resume DIR)");
  rcnav::Farm* farm = rcnav::cli::launched_farm();
  rcnav::ExecutionContext ctx(r.threads);
  if (farm && !farm->coordinator()) {  // another rank: its share of the batches, nothing printed
    rcnav::server::serve_local_job(*farm, ctx);
    return 0;
  }
  rcnav::server::Limits limits;
  if (!limits_file.empty()) {
    limits = rcnav::server::limits_from_json(rcnav::parse_json(rcnav::read_file(limits_file, "--limits"), "--limits"));
  }
  const bool folder = !out.empty() && !is_json_path(out);
  if (!resume.empty()) {
    if (args.positional().size() > 1) throw Error("CONFIG", "give at most one JSON file with the sweep request");
    if (!job.data.empty()) throw Error("--data", "a resumed run takes its dataset from DIR/config.json");
  } else if (args.positional().size() != 1) {
    throw Error("CONFIG", "give one JSON file with the sweep request");
  }
  const std::string config = args.positional().empty() ? (fs::path(resume) / "config.json").string() : args.positional()[0];
  job.body = rcnav::parse_json(rcnav::read_file(config, "CONFIG"), "CONFIG");
  if (!job.body.is_object()) throw Error("CONFIG", "expected a JSON object (a sweep request)");
  if (!job.body.contains("kind")) job.body["kind"] = "sweep";
  if (job.body["kind"] != "sweep") throw Error("CONFIG.kind", "must be \"sweep\"");
  if (farm && !folder) throw Error("--out", "an MPI run writes a folder: give --out DIR");
  if (!folder) rcnav::cli::check_output_file(out, "--out");
  if (folder) {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw Error(rcnav::ErrorCode::kIo, "--out", "cannot create " + out + ": " + ec.message());
    job.journal = (fs::path(out) / "journal.jsonl").string();
    job.resume = !resume.empty();
    if (!job.resume)  // an older run's results must not survive beside a new journal
      for (const char* old : {"result.json", "run.json", "model"}) fs::remove_all(fs::path(out) / old, ec);
  }
  job.farm = farm;
  const auto t0 = std::chrono::steady_clock::now();
  rcnav::cli::ProgressLine progress(!r.quiet);
  auto res = rcnav::server::run_local_job(r.dir, std::move(job), ctx, [&](std::string_view stage, double x) {
    progress.update(stage, x);
  }, limits, folder && resume.empty() ? std::function<void(const Json&)>([&](const Json& body) {
    write_text_file(fs::path(out) / "config.json", rcnav::dump_json(body) + "\n");
  }) : nullptr);
  progress.finish();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (res.imported) std::printf("dataset %s imported\n", res.dataset.c_str());
  // one column per score (mean ± std over the seeds), then the point's parameters
  const Json& scores = res.metrics.at("scores");
  std::printf("rank");
  for (const Json& sc : scores) std::printf("  %-26s", (sc.get<std::string>() + " (mean ± std)").c_str());
  std::printf("  parameters\n");
  auto cell = [](const Json& m) {
    char b[64];
    if (m["mean"].is_null()) return std::string("not finite");
    std::snprintf(b, sizeof b, "%11.4g ± %-11.3g", m["mean"].get<double>(), m["std"].is_null() ? 0.0 : m["std"].get<double>());
    return std::string(b);
  };
  long long shown = 0;
  for (const Json& e : res.result.at("leaderboard")) {
    if (shown++ >= top) break;
    std::printf("%4lld", e["rank"].get<long long>());
    for (const Json& sc : scores) std::printf("  %-26s", cell(e["metrics"][sc.get<std::string>()]).c_str());
    std::printf("  %s\n", rcnav::dump_json(e["params"]).c_str());
  }
  const Json& best = res.metrics.at("best");
  if (!best.is_null()) std::printf("best model: %s\n", best["model"].get<std::string>().c_str());
  if (!folder) {
    write_result(out, res.result);
    return 0;
  }
  Json result = res.result;
  Json facts = split_run_facts(result);
  write_text_file(fs::path(out) / "result.json", rcnav::dump_json(result) + "\n");
  std::error_code ec;
  fs::remove_all(fs::path(out) / "model", ec);
  if (facts.contains("model")) {
    fs::copy(rcnav::server::local_model_path(r.dir, facts["model"].get<std::string>()), fs::path(out) / "model",
             fs::copy_options::recursive, ec);
    if (ec) throw Error(rcnav::ErrorCode::kIo, "--out", "cannot copy the best model into " + out + ": " + ec.message());
  }
  Json units = Json::array();
  for (const rcnav::UnitRecord& u : res.units) units.push_back({{"unit", u.unit}, {"rank", u.rank}, {"seconds", u.seconds}, {"message_bytes", u.bytes}});
  facts["ranks"] = farm ? farm->ranks() : 1;
  facts["threads_per_rank"] = ctx.threads();
  facts["wall_seconds"] = wall;
  facts["units"] = units;  // in the order they finished; rank -1: taken from the journal
  write_text_file(fs::path(out) / "run.json", rcnav::dump_json(facts) + "\n");
  std::printf("sweep run: %s (result.json, model/, run.json)\n", out.c_str());
  return 0;
}

}  // namespace

RCNAV_COMMAND(sweep, "run a sweep over reservoir parameters x seeds: a leaderboard and the best model", kSweepUsage,
              run_sweep);
