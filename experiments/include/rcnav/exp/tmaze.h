// rcnav/exp/tmaze.h — the T-maze road-sign task, Setup (a) (kind "tmaze"): the stages of the kind.
//
// The kind (presets experiments/tmaze_e{1,2,3}.json) records episodes, trains reservoirs to
// output the actuator from 17 distance + 17 colour sensors, judges the predictions by the
// effective-trajectory metric, and lets the trained readouts drive the robot in closed loop.
// One file per stage, run in this order by the kind's run (experiments/src/tmaze.cc, which also
// owns the config, the report and the figures):
//   tmaze_data.cc         prepare_episodes: one recorded stream -> noise, resampling -> episodes
//   tmaze_cv.cc           cross_validate: outer k-fold CV by episode, NMSE and effective tracks
//   tmaze_closed_loop.cc  run_closed_loop: the fold-0 readouts drive simulated robots
//   tmaze_metric.cc       the metric itself (rcnav/exp/tmaze_metric.h)
// Episode inputs are rows x 34 (distance 0..16, colour 0..16), targets rows x 1, row-major.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "rcnav/core/json_read.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/tmaze_metric.h"
#include "rcnav/data/preprocess.h"

namespace rcnav::exp::tmaze {

// ---- data (tmaze_data.cc) ------------------------------------------------------------------------

struct Episode {
  int id = 0;
  int side = 0;                 // 0 = left sign, 1 = right sign
  sim::Pose start;              // raw pose at the first sample's centre
  std::int64_t raw_steps = 0;   // raw steps of the episode
  int rows = 0;                 // samples
  std::vector<double> u, y;     // rows x 34, rows x 1
  esn::SequenceView view() const { return {u.data(), y.data(), rows}; }
};

struct Data {
  sim::Environment env;
  MazeFrame frame;
  double stem_length = 0;       // stem_length(env, frame)
  double period = 1;            // raw steps per sample
  std::vector<Episode> episodes;
  std::map<int, int> index;     // episode id -> position in episodes
  double mean_raw_steps = 0, mean_rows = 0;
};

// One robot records simulation.episodes episodes of env as one stream (seeds from `seed`); the stream
// is preprocessed as a whole (exp::preprocess) and cut into episodes by its episode channel
// (slivers of < 3 samples at a boundary dropped). Error("simulation.episodes") when fewer than
// min_episodes remain, Error("preprocessing") when an episode is split.
Data prepare_episodes(sim::Environment env, const SimulationConfig& simulation, const PreprocessConfig& pp,
                      std::uint64_t seed, int min_episodes, ExecutionContext& ctx);

// ---- variants of a T-maze (tmaze_data.cc): the controls and the inferred-geometry sweep ------------
// Each returns a copy of env (a two-sided T-maze, maze_frame) with one thing changed; the name
// gains a suffix ("e3 sign removed", "e3 stem 1800").

// origin to the stem's bottom wall plus origin to the arms' floor (Data::stem_length)
double stem_length(const sim::Environment& env, const MazeFrame& f);
// length of side 0's sign along the start heading
double sign_length(const sim::Environment& env);
// the sign objects of both sides made invisible to every sensor (the controller never sees them)
sim::Environment without_sign(const sim::Environment& env);
// the stem made `stem_length` long (as Data::stem_length measures it): everything at or beyond the
// arms' floor moves along the start heading; Error(field) unless the new stem keeps the sign and
// 150 d.u. past it
sim::Environment with_stem_length(const sim::Environment& env, double stem_length, const std::string& field);
// both signs `length` long along the start heading, from where they start; Error(field) unless
// 0 < length and the sign ends 150 d.u. before the arms' floor
sim::Environment with_sign_length(const sim::Environment& env, double length, const std::string& field);

// ---- cross-validated training and evaluation (tmaze_cv.cc) ---------------------------------------

struct CvSetup {
  int folds = 3;             // outer CV folds by episode
  bool shuffle = false;      // shuffle the episodes before cutting the folds
  std::uint64_t seed = 1;    // master seed (the fold shuffle's seed derives from it)
  esn::TrainOptions readout;
  ArmOptions arm;            // "ends in the arm" tolerance
  int tracks = 4;            // test tracks (reservoir 0, fold 0) kept for the figure
  bool baseline = false;     // also fit a memoryless readout (inputs and bias only)
};

struct Outcome {
  // per reservoir, means over the outer folds
  std::vector<double> train_nmse, test_nmse, eff_train, eff_test;
  std::vector<std::vector<double>> lambda;  // [reservoir][fold]
  double desired_eff_train = 0, desired_eff_test = 0;  // mean over folds
  // memoryless baseline (inputs-only readout), means over folds
  double base_train_nmse = 0, base_test_nmse = 0, base_eff_train = 0, base_eff_test = 0;
  int train_episodes = 0, test_episodes = 0;            // of fold 0
  std::vector<esn::Readout> readouts0;                  // fold 0, per reservoir
  Json tracks = Json::array();                          // reservoir 0, fold 0, test episodes
};

// Trains and evaluates every reservoir on every outer fold (one batched train and evaluate call
// per fold); progress is reported within [f0, f1]; keep_tracks keeps the figure's tracks.
Outcome cross_validate(const Data& d, const CvSetup& c, const std::vector<const esn::Reservoir*>& res,
                       const RunContext& rc, double f0, double f1, bool keep_tracks);

// ---- closed loop (tmaze_closed_loop.cc) ----------------------------------------------------------

struct ClosedLoopSetup {
  int episodes = 10;            // robots (episodes) per reservoir; sides alternate, left first
  std::int64_t step_limit = 0;  // raw steps before an episode times out
  int paths = 4;                // paths of reservoir 0 kept for the figure
  int path_every = 10;          // raw steps between kept path points
  std::optional<data::SensorNoiseOptions> noise;  // the recording's preprocessing noise (none: nullopt)
  std::uint64_t seed = 1;       // seed of the closed-loop robots (start poses, noise)
  esn::Precision precision = esn::Precision::kDouble;
};

struct ClosedLoop {
  std::vector<int> correct, wrong, timeout;  // per reservoir: goal reached (correct / wrong), none in time
  std::vector<int> correct_arm;               // per reservoir: the first arm entered is the correct one
  std::vector<double> steps_to_correct;      // raw steps of every correct episode (all reservoirs)
  std::int64_t step_limit = 0;
  Json paths = Json::array();
};

// Reservoir k (with readouts[k]) drives s.episodes robots of its own in d.env; see the comment
// at the top of tmaze_closed_loop.cc. Progress is reported within [f0, f1].
ClosedLoop run_closed_loop(const Data& d, const ClosedLoopSetup& s, const std::vector<const esn::Reservoir*>& res,
                           const std::vector<esn::Readout>& readouts, const RunContext& rc, double f0, double f1);

}  // namespace rcnav::exp::tmaze
