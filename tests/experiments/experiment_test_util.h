// Helpers shared by the experiment-kind tests.
#pragma once

#include <string>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/exp/experiment.h"

namespace rcnav::exp::test_util {

// Runs an experiment config on a fresh context of `threads` threads.
inline Json run(const Json& c, int threads) {
  ExecutionContext ctx(threads);
  RunContext rc;
  rc.ctx = &ctx;
  return run_experiment(c, rc);
}

// The field named by validate_experiment's error, or "(no error)".
inline std::string error_field(const Json& c) {
  try {
    validate_experiment(c);
  } catch (const Error& e) {
    return e.field();
  }
  return "(no error)";
}

}  // namespace rcnav::exp::test_util
