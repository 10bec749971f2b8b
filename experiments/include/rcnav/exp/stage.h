// rcnav/exp/stage.h — one stage of an experiment kind's run. A kind's run function reads as its
// stages, each written
//
//   const auto trained = run_stage(rc, out, "train", 0.2, "train_s", [&] { return train(...); });
//
// which reports the stage (its name and the fraction of the run done when it starts, through
// RunContext::report), times it into out.timings[timing] (seconds) and, once it is done, checks the
// cancel flag (Error kCancelled).
#pragma once

#include <chrono>

#include "rcnav/exp/experiment.h"

namespace rcnav::exp {

template <class Stage>
auto run_stage(const RunContext& rc, KindOutput& out, const char* name, double fraction, const char* timing,
               Stage&& stage) {
  rc.report(name, fraction);
  const auto t0 = std::chrono::steady_clock::now();
  auto result = stage();
  out.timings[timing] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rc.check_cancel();
  return result;
}

}  // namespace rcnav::exp
