#pragma once
// `mpirun -n K bt-build ...`: the ranks of MPI_COMM_WORLD as one build group
// (core/build_group.h). MPI is initialised only when a launcher started this process (its
// environment says so), so the same binary run alone behaves exactly as one built without MPI.
#include <memory>

#include "build_group.h"

namespace bt::tool {

// The world's ranks, or nullptr when no MPI launcher started this process (or the build has no
// MPI: BT_HAVE_MPI). MPI is finalised when the returned object is destroyed.
std::unique_ptr<BuildGroup> mpi_world(int* argc, char*** argv);

// True when this binary was built with MPI.
bool have_mpi();

}  // namespace bt::tool
