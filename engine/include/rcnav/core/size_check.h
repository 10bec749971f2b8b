// rcnav/core/size_check.h — the one check of a size field (a count, a length, a number of steps)
// against its fixed hard cap.
//
// Every reader of a config that can come from a request (ReservoirParams, ReadoutOptions, the
// preprocessing and experiment blocks) bounds each of its size fields before anything is
// allocated or computed from it. A value below the field's minimum is a plain invalid argument
// (HTTP 400); a value above its cap is a resource limit, Error(ErrorCode::kLimit) (HTTP 422), so
// that "too large" answers the same way whether the engine's hard cap or a server's configured
// limit refused it. Servers apply their own, usually tighter, limits on top.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

#include "rcnav/core/error.h"

namespace rcnav {

// v in [lo, hi]: Error(field, "must be in [lo, hi], got v") below lo (or non-finite), the same
// message as Error(kLimit) above hi.
inline void check_size(const std::string& field, double v, double lo, double hi) {
  if (v >= lo && v <= hi) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, "must be in [%.15g, %.15g], got %.15g", lo, hi, v);
  throw Error(std::isfinite(v) && v > hi ? ErrorCode::kLimit : ErrorCode::kInvalidArgument, field, buf);
}

// v <= hi (no lower bound of its own): Error(kLimit, field, "must be at most hi, got v")
inline void check_cap(const std::string& field, double v, double hi) {
  if (!(v > hi)) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, "must be at most %.15g, got %.15g", hi, v);
  throw Error(ErrorCode::kLimit, field, buf);
}

}  // namespace rcnav
