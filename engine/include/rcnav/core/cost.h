// rcnav/core/cost.h — what a piece of work will cost, estimated from its typed config before it
// starts, so that limits are checked before any work is done.
//
// Every experiment kind and job kind computes one Cost from its typed config:
//   reservoir_unit_steps  Σ over every reservoir run of units × steps (harvest, CV candidates,
//                         free runs, free-run training rounds, evaluation);
//   robot_steps           simulator robot-steps (all robots, all environments);
//   ridge_solves          F × F Cholesky solves (every λ of every fold, refits, rounds);
//   work                  estimated floating-point operations of all of the above (the one number
//                         compared with a work limit);
//   peak_bytes            estimated peak resident memory of the work's own data (states, Gram
//                         matrices, datasets, predictions), not counting the program itself.
// Each addition names the config field responsible for it (e.g. "simulation.steps",
// "readout.cv.lambda_count", "reservoir.size"), so a limit error can name the field that
// dominates. Costs of stages that run one after another add their work; their memory is the
// larger of the two (max_bytes), memory held at the same time adds (add_bytes).
#pragma once

#include <map>
#include <string>

#include "rcnav/core/json_read.h"

namespace rcnav {

struct Cost {
  double reservoir_unit_steps = 0.0;
  double robot_steps = 0.0;
  double ridge_solves = 0.0;
  double work = 0.0;        // estimated floating-point operations
  double peak_bytes = 0.0;  // estimated peak memory of the data, bytes
  std::map<std::string, double> work_by_field;   // field -> its share of `work`
  std::map<std::string, double> bytes_by_field;  // field -> its share of `peak_bytes`

  // counts: the quantity and the flops it costs, charged to `field`
  void add_reservoir(const std::string& field, double unit_steps, double flops);
  void add_robot(const std::string& field, double steps, double flops);
  void add_ridge(const std::string& field, double solves, double flops);
  void add_work(const std::string& field, double flops);
  // memory held at the same time as everything added so far
  void add_bytes(const std::string& field, double bytes);
  // a stage that runs after the others: work adds, memory is the larger of the two
  void then(const Cost& stage);
  // a stage that runs alongside (its memory is held at the same time): everything adds
  Cost& operator+=(const Cost& other);
  // every count multiplied by k (k identical repetitions held at the same time)
  Cost scaled(double k) const;

  // the field with the largest share of work / of memory ("" when nothing was added)
  std::string dominant_work_field() const;
  std::string dominant_memory_field() const;

  // {"reservoir_unit_steps", "robot_steps", "ridge_solves", "work_flops", "peak_bytes",
  //  "dominant_work_field", "dominant_memory_field"}
  Json to_json() const;
};

// "1.2 GB", "35 MB", "800 kB" (decimal units) and "3.4e12 flop" style text for people
std::string format_bytes(double bytes);
std::string format_flops(double flops);

}  // namespace rcnav
