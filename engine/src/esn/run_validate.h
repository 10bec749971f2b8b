// engine/src/esn/run_validate.h — validation of a batch of run requests (internal to the runner):
// everything run_batch checks before any run starts, each failure an Error naming the field
// ("runs[k][b].field", "options.field"). The runner and the kernels assume valid requests.
#pragma once

#include <vector>

#include "rcnav/esn/run.h"

namespace rcnav::esn {

// RunSpec::t_end with -1 resolved to the whole sequence
inline int resolved_end(const RunSpec& r) { return r.t_end == -1 ? r.seq.length - 1 : r.t_end; }

void validate_batch(const std::vector<ReservoirRuns>& batch, const RunOptions& opt);

}  // namespace rcnav::esn
