// The reservoir workload of any shape, stage by stage, with the process's memory beside the
// engine's estimate of it (issue 13, items 1 and 5). A plain timed driver, not Google Benchmark:
// every run is one shape given by flags (defaults: the paper's E4 workload of e4_workload_bench
// with a fixed λ — 30 reservoirs, N = 400 at 10 %, 17 inputs, 3 outputs fed back, 2400 training
// and 1200 free-run test steps). Synthetic data: bench::E4Sequence (e4_shape.h), one per sequence.
//
// Stages, each repeated --repetitions times (median, min and max wall time reported), in order:
//   build     the K reservoirs over the thread pool, as the experiments build them
//   whole     esn::train + esn::evaluate (the free-run test from x(train)), as users run them
//   harvest   the teacher-forced training runs of all K reservoirs in one run_batch call
//             (state noise on, feature rows emitted to a sink that only reads them)
//   gram      K Gram accumulations (one accumulator per worker, as the trainer has), each fed the
//             feature rows of reservoir 0 captured once outside the timed region: the same rows,
//             columns, blocks and folds as every reservoir's own (the cost does not depend on the
//             values)
//   solve     K fits from those statistics as the trainer does them: a RidgeSolver per reservoir
//             (fixed λ) or cross_validate over the grid (free-run validation: the candidates are
//             not run here, only solved; their free runs are in `whole`)
//   free_run  esn::evaluate of the whole call's readouts from its x(train)
// Around each repetition: the peak RSS (getrusage ru_maxrss; the kernel's high-water mark is reset
// through /proc/self/clear_refs before each repetition where the kernel allows it, otherwise it
// is the process's peak so far), the resident size before it (/proc/self/statm) and the minor and
// major page faults (ru_minflt, ru_majflt; median over repetitions). The predicted peak is the
// engine's estimate (rcnav/esn/estimate.h) composed as the experiments compose it for their
// limits (experiments/src/common.cc reservoir_cost: build, then train followed by the test run,
// the reservoirs held throughout); it counts the work's data only, so it is compared with the
// measured peak above the resident size before the first stage (the program and the sequences).
//
//   build/bench/workload_bench --n=2000 --nnz-per-row=40 --reservoirs=30 --repetitions=3
//   build/bench/workload_bench --help
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "e4_shape.h"
#include "rcnav/core/context.h"
#include "rcnav/core/cost.h"
#include "rcnav/core/error.h"
#include "rcnav/core/memory.h"
#include "rcnav/esn/cv.h"
#include "rcnav/esn/estimate.h"
#include "rcnav/esn/gram.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/ridge.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/trainer.h"

namespace rcnav::bench {
namespace {

// ---------------------------------------------------------------------------------------------
// flags

// A user error in the flags: the message names the flag.
struct FlagError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Config {
  int n = 400;                     // --n: reservoir units N
  double connectivity = 0.1;       // --connectivity: fraction of non-zero Wres entries
  int nnz_per_row = 0;             // --nnz-per-row: non-zeros per row instead (0: use the fraction)
  int inputs = 17;                 // --inputs
  int outputs = 3;                 // --outputs
  bool feedback = true;            // --feedback=on|off: Wfb, and y(t) among the features
  int reservoirs = 30;             // --reservoirs: K
  int sequences = 1;               // --sequences: B training sequences (each tested after its training)
  int train_steps = 2400;          // --train-steps per sequence
  int test_steps = 1200;           // --test-steps per sequence (free run from x(train))
  int washout = 100;               // --washout: leading steps of each training run not fitted
  esn::Precision precision = esn::Precision::kDouble;  // --precision=double|float
  int threads = 2;                 // --threads
  double lambda = 1e-4;            // --lambda: fixed λ (without --lambda-grid)
  std::vector<double> grid;        // --lambda-grid=lo:hi:count (log-spaced); empty: fixed λ
  int folds = 3;                   // --folds (with a grid): each sequence's training steps in folds runs
  esn::CvOptions::Validation validation = esn::CvOptions::Validation::kGram;  // --validation=gram|free_run
  int cv_steps = 0;                // --cv-steps: free steps per held-out run (free_run; 0: to its end)
  int repetitions = 3;             // --repetitions per stage
  bool whole_only = false;         // --whole-only: the build and the whole call, no separate stages
  std::uint64_t seed = 100;        // --seed: reservoir k gets seed + k
};

constexpr const char* kUsage = R"(usage: workload_bench [--flag=value ...]
  --n=400                 reservoir units N (1 ... 20000)
  --connectivity=0.1      fraction of non-zero Wres entries, (0, 1]
  --nnz-per-row=K         non-zeros per Wres row instead of --connectivity (1 ... N)
  --inputs=17             input dimension I (0 ... 1000)
  --outputs=3             output dimension M (1 ... 1000)
  --feedback=on           on|off: outputs fed back (Wfb) and y(t) in the readout's features
  --reservoirs=30         K reservoirs (1 ... 100000)
  --sequences=1           B training sequences, each followed by its free-run test (1 ... 10000)
  --train-steps=2400      teacher-forced training steps per sequence
  --test-steps=1200       free-run test steps per sequence
  --washout=100           leading steps of every training run that are not fitted
  --precision=double      double|float state precision
  --threads=2             worker threads (1 ... 1024)
  --lambda=1e-4           fixed ridge λ (>= 0), without --lambda-grid
  --lambda-grid=LO:HI:C   C λ values log-spaced over [LO, HI], chosen by --folds-fold CV
  --folds=3               CV folds (2 ... 1000): each sequence's training steps split in folds runs
  --validation=gram       gram|free_run: how a λ candidate is scored
  --cv-steps=0            free_run validation: free steps per held-out run (0: to its end)
  --repetitions=3         repetitions per stage (1 ... 1000); medians are reported
  --whole-only=off        on: only the build and the whole train + evaluate call (a whole-
                          process timing beside other programs, e.g. bench/peers_e4.sh)
  --seed=100              reservoir k has seed + k
)";

template <class T>
T parse_number(const std::string& flag, const std::string& v, T lo, T hi) {
  T x{};
  const char* end = v.data() + v.size();
  auto [p, ec] = std::from_chars(v.data(), end, x);
  if (ec != std::errc() || p != end || v.empty())
    throw FlagError(flag + ": expected a number, got '" + v + "'");
  if (!(x >= lo && x <= hi))
    throw FlagError(flag + ": " + v + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}

bool parse_on_off(const std::string& flag, const std::string& v) {
  if (v == "on" || v == "true" || v == "1") return true;
  if (v == "off" || v == "false" || v == "0") return false;
  throw FlagError(flag + ": expected on or off, got '" + v + "'");
}

std::vector<double> parse_grid(const std::string& flag, const std::string& v) {
  const std::size_t a = v.find(':'), b = a == std::string::npos ? a : v.find(':', a + 1);
  if (b == std::string::npos) throw FlagError(flag + ": expected LO:HI:COUNT, got '" + v + "'");
  const double lo = parse_number<double>(flag + " (LO)", v.substr(0, a), 1e-300, 1e300);
  const double hi = parse_number<double>(flag + " (HI)", v.substr(a + 1, b - a - 1), lo, 1e300);
  const int count = parse_number<int>(flag + " (COUNT)", v.substr(b + 1), 1, esn::CvOptions::kMaxLambdas);
  return esn::CvOptions::log_grid(lo, hi, count);
}

Config parse_flags(int argc, char** argv) {
  Config c;
  bool connectivity_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const std::size_t eq = arg.find('=');
    if (arg.rfind("--", 0) != 0 || eq == std::string::npos)
      throw FlagError(arg + ": expected --flag=value (see --help)");
    const std::string flag = arg.substr(0, eq), v = arg.substr(eq + 1);
    if (flag == "--n") c.n = parse_number(flag, v, 1, 20000);
    else if (flag == "--connectivity") {
      c.connectivity = parse_number(flag, v, 1e-12, 1.0);
      connectivity_given = true;
    }
    else if (flag == "--nnz-per-row") c.nnz_per_row = parse_number(flag, v, 1, 20000);
    else if (flag == "--inputs") c.inputs = parse_number(flag, v, 0, 1000);
    else if (flag == "--outputs") c.outputs = parse_number(flag, v, 1, 1000);
    else if (flag == "--feedback") c.feedback = parse_on_off(flag, v);
    else if (flag == "--reservoirs") c.reservoirs = parse_number(flag, v, 1, 100000);
    else if (flag == "--sequences") c.sequences = parse_number(flag, v, 1, 10000);
    else if (flag == "--train-steps") c.train_steps = parse_number(flag, v, 2, 100'000'000);
    else if (flag == "--test-steps") c.test_steps = parse_number(flag, v, 1, 100'000'000);
    else if (flag == "--washout") c.washout = parse_number(flag, v, 0, 100'000'000);
    else if (flag == "--precision") {
      if (v == "double") c.precision = esn::Precision::kDouble;
      else if (v == "float") c.precision = esn::Precision::kFloat;
      else throw FlagError(flag + ": expected double or float, got '" + v + "'");
    } else if (flag == "--threads") c.threads = parse_number(flag, v, 1, 1024);
    else if (flag == "--whole-only") c.whole_only = parse_on_off(flag, v);
    else if (flag == "--lambda") c.lambda = parse_number(flag, v, 0.0, 1e300);
    else if (flag == "--lambda-grid") c.grid = parse_grid(flag, v);
    else if (flag == "--folds") c.folds = parse_number(flag, v, 2, esn::CvOptions::kMaxFolds);
    else if (flag == "--validation") {
      if (v == "gram") c.validation = esn::CvOptions::Validation::kGram;
      else if (v == "free_run") c.validation = esn::CvOptions::Validation::kFreeRun;
      else throw FlagError(flag + ": expected gram or free_run, got '" + v + "'");
    } else if (flag == "--cv-steps") c.cv_steps = parse_number(flag, v, 0, esn::ReadoutOptions::kMaxFreeRunSteps);
    else if (flag == "--repetitions") c.repetitions = parse_number(flag, v, 1, 1000);
    else if (flag == "--seed") c.seed = parse_number<std::uint64_t>(flag, v, 0, ~std::uint64_t{0} / 2);
    else throw FlagError(flag + ": unknown flag (see --help)");
  }
  // combinations
  if (c.nnz_per_row > 0) {
    if (connectivity_given) throw FlagError("--nnz-per-row: give either --connectivity or --nnz-per-row, not both");
    if (c.nnz_per_row > c.n) throw FlagError("--nnz-per-row: must be <= --n (" + std::to_string(c.n) + ")");
    c.connectivity = static_cast<double>(c.nnz_per_row) / c.n;
  }
  if (c.connectivity * c.n < 0.5)
    throw FlagError("--connectivity: " + std::to_string(c.connectivity) + " x --n leaves no non-zero per row");
  const int segments = c.grid.empty() ? 1 : c.folds;
  if (c.train_steps / segments <= c.washout)
    throw FlagError("--washout: each training run (--train-steps / " + std::to_string(segments) +
                    (c.grid.empty() ? "" : " folds") + " = " + std::to_string(c.train_steps / segments) +
                    " steps) must be longer than the washout (" + std::to_string(c.washout) + ")");
  if (c.grid.empty() && c.validation == esn::CvOptions::Validation::kFreeRun)
    throw FlagError("--validation: free_run validation needs --lambda-grid");
  return c;
}

// ---------------------------------------------------------------------------------------------
// the workload's pieces, from the flags

esn::ReservoirParams params_of(const Config& c, int k) {
  esn::ReservoirParams p = e4_params(c.n, c.connectivity, c.seed + static_cast<std::uint64_t>(k));
  p.inputs = c.inputs;
  p.outputs = c.outputs;
  p.feedback = c.feedback;
  return p;
}

esn::TrainOptions train_options(const Config& c) {
  esn::TrainOptions o;
  o.precision = c.precision;
  o.features.output = c.feedback;  // z = [x; u; y; 1] as in the paper when y is fed back
  o.keep_final_states = true;
  o.ridge.lambda = c.lambda;
  o.cv.lambdas = c.grid;
  o.cv.folds = c.folds;
  o.cv.validation = c.validation;
  o.free_run_steps = c.cv_steps;
  return o;
}

// training runs: sequence b's steps [0, train) as one run, or split in `folds` runs (run f in fold f)
std::vector<esn::TrainingRun> training_runs(const Config& c, const std::vector<E4Sequence>& seqs) {
  const int segments = c.grid.empty() ? 1 : c.folds, len = c.train_steps / segments;
  std::vector<esn::TrainingRun> runs;
  for (int b = 0; b < c.sequences; ++b)
    for (int f = 0; f < segments; ++f) {
      const int end = f + 1 == segments ? c.train_steps : len * (f + 1);
      runs.push_back(esn::TrainingRun{seqs[b].view(), len * f, end, c.washout, f,
                                      static_cast<std::uint64_t>(b * segments + f + 1)});
    }
  return runs;
}

// the free-run test of sequence b from x(train), the final state of its last training run
std::vector<esn::EvalRun> test_runs(const Config& c, const std::vector<E4Sequence>& seqs,
                                    const std::vector<esn::TrainedReadout>& tr) {
  const int segments = c.grid.empty() ? 1 : c.folds;
  std::vector<esn::EvalRun> tests(c.sequences);
  for (int b = 0; b < c.sequences; ++b) {
    esn::EvalRun& e = tests[b];
    e.seq = seqs[b].view();
    e.t_begin = c.train_steps;
    e.t_end = c.train_steps + c.test_steps;
    e.mode = esn::RunMode::kFree;
    e.run_id = 1'000'000 + static_cast<std::uint64_t>(b);
    for (const esn::TrainedReadout& t : tr) e.x0.push_back(t.final_states[(b + 1) * segments - 1].data());
  }
  return tests;
}

double mean_nmse(const std::vector<esn::EvalResult>& ev) {
  double s = 0.0;
  for (const esn::EvalResult& e : ev) s += e.metrics.nmse_mean / static_cast<double>(ev.size());
  return s;
}

// ---------------------------------------------------------------------------------------------
// measuring

double rss_now_mib() {
  long pages = 0, resident = 0;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// resets the kernel's RSS high-water mark (what ru_maxrss reports for a running process)
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  f.flush();
  return static_cast<bool>(f);
}

struct Usage {
  double maxrss_mib;
  long minflt, majflt;
};
Usage usage_now() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return Usage{static_cast<double>(r.ru_maxrss) / 1024.0, r.ru_minflt, r.ru_majflt};
}

template <class T>
T median(std::vector<T> v) {
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : (v[h - 1] + v[h]) / 2;
}

struct StageResult {
  std::string name;
  std::vector<double> seconds;
  std::vector<long> minflt, majflt;
  double peak_mib = 0.0;       // largest ru_maxrss seen after a repetition
  double rss_before_mib = 0.0;  // resident size before the first repetition
  double predicted_mib = -1.0;  // the estimate's peak of the stage's data (< 0: none)
};

class Stages {
 public:
  Stages(int repetitions, bool peak_reset) : reps_(repetitions), peak_reset_(peak_reset) {}

  StageResult& run(const std::string& name, const std::function<void()>& fn) {
    StageResult& s = results_.emplace_back();
    s.name = name;
    s.rss_before_mib = rss_now_mib();
    for (int r = 0; r < reps_; ++r) {
      if (peak_reset_) reset_peak_rss();
      const Usage u0 = usage_now();
      const auto t0 = std::chrono::steady_clock::now();
      fn();
      const auto t1 = std::chrono::steady_clock::now();
      const Usage u1 = usage_now();
      s.seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
      s.minflt.push_back(u1.minflt - u0.minflt);
      s.majflt.push_back(u1.majflt - u0.majflt);
      // the kernel's per-thread RSS counters lag a little: never below the resident size now
      s.peak_mib = std::max({s.peak_mib, u1.maxrss_mib, rss_now_mib()});
    }
    std::fprintf(stderr, "  %-8s done (median %.3f s)\n", name.c_str(), median(s.seconds));
    return s;
  }
  const std::vector<StageResult>& results() const { return results_; }

 private:
  int reps_;
  bool peak_reset_;
  std::vector<StageResult> results_;
};

constexpr double kMiB = 1024.0 * 1024.0;

// feature rows of one reservoir's harvest, kept to replay into Gram accumulators
struct CapturedRows {
  struct Block {
    int group, rows;
    std::size_t offset;  // first row in the buffers
  };
  int cols = 0, outputs = 0;
  std::vector<double> x64;
  std::vector<float> x32;
  std::vector<double> y;
  std::vector<Block> blocks;
};

int run_benchmark(const Config& c) {
  configure_allocator();
  const bool peak_reset = reset_peak_rss();
  const int segments = c.grid.empty() ? 1 : c.folds;
  const bool use_cv = !c.grid.empty();

  // the sequences: training then test steps, one sample more for the last target
  std::vector<E4Sequence> seqs;
  for (int b = 0; b < c.sequences; ++b)
    seqs.emplace_back(c.train_steps + c.test_steps + 1, c.inputs, c.outputs, static_cast<std::uint64_t>(b));
  const esn::TrainOptions o = train_options(c);
  const esn::ReservoirParams p0 = params_of(c, 0);
  try {  // what the flags cannot check alone (the nnz cap, ...): still a flag error
    o.validate("train");
    p0.validate("reservoir");
  } catch (const Error& e) {
    throw FlagError(std::string(e.what()) + " (the engine's check of the flags' values)");
  }
  const std::vector<esn::TrainingRun> runs = training_runs(c, seqs);
  const int features = o.features.count(c.n, c.inputs, c.outputs);
  const int bias_col = o.ridge.penalise_bias ? -1 : esn::bias_column(o.features, c.n, c.inputs, c.outputs);

  // the estimate, composed as experiments/src/common.cc reservoir_cost does for the limits
  double train_rows = 0.0;
  for (const esn::TrainingRun& r : runs) train_rows += r.t_end - r.t_begin;
  esn::RunShape shape = esn::RunShape::of(p0, c.reservoirs, c.threads, train_rows, static_cast<int>(runs.size()));
  const Cost build_cost = esn::estimate_build(shape);
  Cost train_cost = esn::estimate_train(shape, o);
  const Cost train_only = train_cost;
  shape.rows = static_cast<double>(c.sequences) * c.test_steps;
  const Cost test_cost = esn::estimate_run(shape, o.features, o.precision);
  train_cost.then(test_cost);
  Cost whole_cost = build_cost;
  whole_cost += train_cost;

  ExecutionContext ctx(c.threads);
  const double base_mib = rss_now_mib();
  Stages stages(c.repetitions, peak_reset);

  // build: as experiments/src/common.cc build_reservoirs does
  std::vector<esn::Reservoir> res;
  stages.run("build", [&] {
    res.assign(static_cast<std::size_t>(c.reservoirs), esn::Reservoir{});
    ctx.parallel_for(res.size(), [&](std::size_t k) { res[k] = esn::build_reservoir(params_of(c, static_cast<int>(k))); });
  }).predicted_mib = build_cost.peak_bytes / kMiB;
  std::vector<const esn::Reservoir*> rp;
  for (const esn::Reservoir& r : res) rp.push_back(&r);

  // whole: train + evaluate, as users run it
  std::vector<esn::TrainedReadout> tr;
  double whole_nmse = 0.0;
  StageResult& whole = stages.run("whole", [&] {
    tr = esn::train(ctx, rp, runs, o);
    whole_nmse = mean_nmse(esn::evaluate(ctx, rp, [&] {
      std::vector<const esn::Readout*> rd;
      for (const esn::TrainedReadout& t : tr) rd.push_back(&t.readout);
      return rd;
    }(), test_runs(c, seqs, tr), c.precision));
  });
  whole.predicted_mib = whole_cost.peak_bytes / kMiB;
  const double whole_peak_mib = whole.peak_mib;

  // ------------------------------------------------------------------------------------------
  // report (also after the whole call alone, with --whole-only)
  double free_nmse = 0.0;
  std::vector<double> sink_sum(res.size(), 0.0), solved(res.size(), 0.0);  // keep the stages' results alive
  auto report = [&] {
    const char* prec = c.precision == esn::Precision::kFloat ? "float" : "double";
    std::printf("# workload_bench\n");
    std::printf("# shape: N=%d connectivity=%.6g (%.1f non-zeros per row) inputs=%d outputs=%d feedback=%s "
                "features=%d reservoirs=%d sequences=%d train_steps=%d test_steps=%d washout=%d precision=%s "
                "threads=%d\n",
                c.n, c.connectivity, static_cast<double>(res[0].w_res.nonZeros()) / c.n, c.inputs, c.outputs,
                c.feedback ? "on" : "off", features, c.reservoirs, c.sequences, c.train_steps, c.test_steps,
                c.washout, prec, c.threads);
    if (use_cv)
      std::printf("# validation: %zu lambdas in [%g, %g], %d folds, %s%s\n", c.grid.size(), c.grid.front(),
                  c.grid.back(), c.folds, c.validation == esn::CvOptions::Validation::kGram ? "gram" : "free_run",
                  c.validation == esn::CvOptions::Validation::kFreeRun
                      ? (" (" + std::to_string(c.cv_steps) + " steps per held-out run, 0 = to its end)").c_str()
                      : "");
    else
      std::printf("# validation: none, fixed lambda %g\n", c.lambda);
    std::printf("# allocator: %s, openblas: %s (%s), cpus online: %ld\n", allocator_mode(),
                openblas_core_name().c_str(), openblas_config().c_str(), sysconf(_SC_NPROCESSORS_ONLN));
    std::printf("# repetitions: %d per stage; peak RSS: ru_maxrss %s\n", c.repetitions,
                peak_reset ? "with the high-water mark reset before each repetition (/proc/self/clear_refs)"
                           : "of the process so far (the high-water mark could not be reset)");
    std::printf("# resident before the first stage (program + sequences): %.1f MiB\n", base_mib);
    std::printf("# predicted peak (rcnav/esn/estimate.h, the limits' composition): build %.1f MiB, train %.1f MiB, "
                "test %.1f MiB; whole (reservoirs held + train then test) %.1f MiB; work %s\n",
                build_cost.peak_bytes / kMiB, train_only.peak_bytes / kMiB, test_cost.peak_bytes / kMiB,
                whole_cost.peak_bytes / kMiB, format_flops(whole_cost.work - build_cost.work).c_str());
    std::printf("# measured whole peak above the resident size before the first stage: %.1f MiB (predicted %.1f MiB, "
                "ratio %.2f)\n",
                whole_peak_mib - base_mib, whole_cost.peak_bytes / kMiB,
                (whole_peak_mib - base_mib) / (whole_cost.peak_bytes / kMiB));
    std::printf("# test NMSE (mean over reservoirs and outputs): whole %.6g, free_run stage %.6g\n", whole_nmse,
                free_nmse);
    std::printf("# stage: median/min/max wall seconds; peak RSS; resident before; page faults per repetition "
                "(minor: median and first repetition, major: median); predicted peak of the stage's data\n");
    std::printf("%-9s %9s %9s %9s %12s %12s %12s %12s %10s %14s\n", "stage", "median_s", "min_s", "max_s", "peak_MiB",
                "before_MiB", "minor_flt", "minor_first", "major_flt", "predicted_MiB");
    for (const StageResult& s : stages.results()) {
      char pred[32] = "-";
      if (s.predicted_mib >= 0) std::snprintf(pred, sizeof pred, "%.1f", s.predicted_mib);
      std::printf("%-9s %9.4f %9.4f %9.4f %12.1f %12.1f %12ld %12ld %10ld %14s\n", s.name.c_str(), median(s.seconds),
                  *std::min_element(s.seconds.begin(), s.seconds.end()),
                  *std::max_element(s.seconds.begin(), s.seconds.end()), s.peak_mib, s.rss_before_mib,
                  median(s.minflt), s.minflt.front(), median(s.majflt), pred);
    }
    double sink = 0.0;
    for (double v : sink_sum) sink += v;
    for (double v : solved) sink += v;
    std::printf("# sink %.3g\n", sink);  // keeps the harvest and solve results alive
  };
  if (c.whole_only) {
    report();
    return 0;
  }

  // harvest: every training run teacher-forced, state noise on, rows read by the sink
  esn::RunOptions ro;
  ro.precision = o.precision;
  ro.features = o.features;
  ro.block_rows = o.block_rows;
  ro.sink = [&sink_sum](const esn::FeatureBlock& b) {  // never concurrent for one reservoir
    sink_sum[b.reservoir] += b.precision == esn::Precision::kFloat ? b.features_f32[0] : b.features_f64[0];
  };
  std::vector<std::vector<double>> final_states(res.size(), std::vector<double>(static_cast<std::size_t>(c.n) * runs.size()));
  auto specs_of = [&](std::size_t k) {
    std::vector<esn::RunSpec> specs;
    for (std::size_t r = 0; r < runs.size(); ++r) {
      esn::RunSpec s;
      s.seq = runs[r].seq;
      s.run_id = runs[r].run_id;
      s.t_begin = runs[r].t_begin;
      s.t_end = runs[r].t_end;
      s.washout = runs[r].washout;
      s.mode = esn::RunMode::kTeacherForced;
      s.noise = esn::training_noise(res[k].params, s.mode);
      s.final_state = final_states[k].data() + r * static_cast<std::size_t>(c.n);
      specs.push_back(s);
    }
    return specs;
  };
  stages.run("harvest", [&] {
    std::vector<esn::ReservoirRuns> batch(res.size());
    for (std::size_t k = 0; k < res.size(); ++k) batch[k] = esn::ReservoirRuns{&res[k], specs_of(k)};
    esn::run_batch(batch, ro, ctx);
  });

  // reservoir 0's feature rows, captured outside the timed stages
  CapturedRows cap;
  cap.cols = features;
  cap.outputs = c.outputs;
  {
    esn::RunOptions co = ro;
    co.sink = [&](const esn::FeatureBlock& b) {
      const std::size_t off = cap.y.size() / c.outputs;
      cap.blocks.push_back({runs[b.run].fold, b.rows, off});
      for (int i = 0; i < b.rows; ++i) {
        if (b.precision == esn::Precision::kFloat)
          cap.x32.insert(cap.x32.end(), b.features_f32 + i * b.stride, b.features_f32 + i * b.stride + b.cols);
        else
          cap.x64.insert(cap.x64.end(), b.features_f64 + i * b.stride, b.features_f64 + i * b.stride + b.cols);
      }
      cap.y.insert(cap.y.end(), b.targets, b.targets + static_cast<std::size_t>(b.rows) * c.outputs);
    };
    esn::run_reservoir(res[0], specs_of(0), co, ctx);
  }

  // gram: one accumulator per worker, reset between reservoirs (as train() keeps them)
  std::vector<std::unique_ptr<esn::GramAccumulator>> workspace;
  stages.run("gram", [&] {
    workspace.clear();
    workspace.resize(static_cast<std::size_t>(ctx.threads()));
    ctx.parallel_for(res.size(), [&](std::size_t, int worker) {
      std::unique_ptr<esn::GramAccumulator>& acc = workspace[worker];
      if (!acc) acc = std::make_unique<esn::GramAccumulator>(features, c.outputs, segments);
      else acc->reset();
      for (const CapturedRows::Block& b : cap.blocks) {
        const double* y = cap.y.data() + b.offset * c.outputs;
        if (c.precision == esn::Precision::kFloat)
          acc->add(cap.x32.data() + b.offset * features, features, y, c.outputs, b.rows, b.group);
        else
          acc->add(cap.x64.data() + b.offset * features, features, y, c.outputs, b.rows, b.group);
      }
      acc->finish();
    });
  });

  // solve: the trainer's fit per reservoir, from a worker's statistics
  const esn::GramAccumulator* any_acc = nullptr;
  for (const auto& a : workspace) if (a) any_acc = a.get();
  esn::CandidateValidator validator;  // free-run validation: candidates solved, not run (see top)
  if (use_cv && c.validation == esn::CvOptions::Validation::kFreeRun)
    validator = [m = c.outputs](const std::vector<esn::CvCandidate>& cand, Eigen::MatrixXd& mse,
                                Eigen::MatrixXd& nmse) {
      mse = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(cand.size()), m);
      nmse = mse;
    };
  std::vector<esn::ReadoutWorkspace> readout_ws(static_cast<std::size_t>(ctx.threads()));  // as train() keeps them
  stages.run("solve", [&] {
    ctx.parallel_for(res.size(), [&](std::size_t k, int worker) {
      const esn::GramAccumulator& acc = workspace[worker] ? *workspace[worker] : *any_acc;
      esn::ReadoutWorkspace& ws = readout_ws[worker];
      esn::RidgeResult rr;
      if (!use_cv) {
        rr = ws.solver(features, c.outputs, o.ridge.backend)
                 .solve(acc.group(0), o.ridge.lambda, bias_col, o.ridge.jitter, "ridge");
      } else {
        rr = esn::cross_validate(acc, o.cv, o.ridge, bias_col, validator, nullptr, "cv", &ws).readout;
      }
      solved[k] = rr.w_out(0, 0);
    });
  });

  // free run: the whole call's readouts from its x(train)
  std::vector<const esn::Readout*> rd;
  for (const esn::TrainedReadout& t : tr) rd.push_back(&t.readout);
  const std::vector<esn::EvalRun> tests = test_runs(c, seqs, tr);
  stages.run("free_run", [&] { free_nmse = mean_nmse(esn::evaluate(ctx, rp, rd, tests, c.precision)); })
      .predicted_mib = test_cost.peak_bytes / kMiB;
  report();

  return 0;
}

}  // namespace
}  // namespace rcnav::bench

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::fputs(rcnav::bench::kUsage, stdout);
      return 0;
    }
  try {
    return rcnav::bench::run_benchmark(rcnav::bench::parse_flags(argc, argv));
  } catch (const rcnav::bench::FlagError& e) {
    std::fprintf(stderr, "workload_bench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "workload_bench: %s\n", e.what());
    return 1;
  } catch (...) {
    std::fprintf(stderr, "workload_bench: unknown error\n");
    return 1;
  }
}
