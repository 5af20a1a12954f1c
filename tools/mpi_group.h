// SPDX-License-Identifier: Apache-2.0
#pragma once
// `mpirun -n K bt-build ...`: the ranks of MPI_COMM_WORLD as one build group
// (core/build_group.h). MPI is initialised only when a launcher started this process (its
// environment says so), so the same binary run alone behaves exactly as one built without MPI.
#include <memory>

#include "build_group.h"

namespace bt::tool {

// What bt-render needs beyond the builder's collectives: gathering partial images, and ending
// the whole job when one rank fails (the others may wait in a collective it will never reach).
class MpiGroup : public BuildGroup {
 public:
  // Rank 0 receives every rank's `count` floats in rank order into `all` (size() * count); the
  // others pass nullptr.
  virtual void gather(const float* mine, size_t count, float* all) = 0;
  [[noreturn]] virtual void abort(int code) = 0;
};

// The world's ranks, or nullptr when no MPI launcher started this process (or the build has no
// MPI: BT_HAVE_MPI). MPI is finalised when the returned object is destroyed.
std::unique_ptr<MpiGroup> mpi_world(int* argc, char*** argv);

// True when this binary was built with MPI.
bool have_mpi();

}  // namespace bt::tool
