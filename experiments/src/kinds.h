// The built-in experiment kinds, one function each (defined in the kind's file); experiment.cc
// lists them once in its table.
#pragma once

#include "rcnav/exp/experiment.h"

namespace rcnav::exp {
namespace tmaze {
ExperimentKind kind();  // tmaze.cc
}
namespace loc {
ExperimentKind localisation_kind();    // localisation.cc
ExperimentKind faulty_sensors_kind();  // faulty_sensors.cc
}  // namespace loc
ExperimentKind map_kind();   // map.cc
ExperimentKind path_kind();  // path.cc
}  // namespace rcnav::exp
