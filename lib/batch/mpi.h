#pragma once
// `mpirun -np N retex batch ...` / `srun retex batch ...`: rank 0 hands out jobs one at a time
// as ranks ask (so a fast GPU rank takes more than a PoCL CPU rank) and collects outcomes;
// ranks 1..N-1 run them in-process, keeping their OpenCL context. Built only when CMake finds
// MPI (RETEX_HAVE_MPI).
#include <string>
#include <vector>

#include "batch/run.h"

namespace retex::batch {

// Whether this binary was built with MPI.
bool mpiBuilt();
// Whether the environment says this process is one rank of several (mpirun, srun with PMI).
bool launchedUnderMpi();

// One MPI run. Every rank calls it; rank 0 gets the run's stats (and `*root` = true), the
// others their own. Rank r > 0 gives its jobs `devices[local_rank % size]` when `devices` is
// not empty (--device-map), else settings.device / RETEX_DEVICE. Needs >= 2 ranks.
RunStats runMpi(const std::vector<Job>& jobs, const RunSettings& settings, const std::vector<std::string>& devices,
                const InProcessRunner& run, bool* root);

}  // namespace retex::batch
