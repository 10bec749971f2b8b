// rcnav/server/cli/launched_farm.h — the farm of an MPI run (rcnav/core/farm.h) when the program
// was started by an MPI launcher (mpirun, srun): `mpirun -np P rcnav sweep|reproduce ...`.
#pragma once

#include "rcnav/core/farm.h"

namespace rcnav::cli {

// Whether an MPI launcher started this process with more than one rank (Open MPI's
// OMPI_COMM_WORLD_SIZE, PMIx/PMI, Slurm's SLURM_NTASKS with SLURM_PROCID).
bool launched_by_mpi();

// The MPI farm (MPI initialised on the first call, finalised at exit) when launched_by_mpi(),
// nullptr otherwise. Error("mpirun", ...) when launched with several ranks by a build without
// MPI (RCNAV_MPI=OFF), which would otherwise run P copies of the whole job.
Farm* launched_farm();

// The farm launched_farm() made, or nullptr: main() ends every rank through it after an error
// on any one (so that no rank waits forever on a rank that stopped).
Farm* active_farm();

}  // namespace rcnav::cli
