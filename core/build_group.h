// SPDX-License-Identifier: Apache-2.0
#pragma once
// The processes that build one forest together (the ranks of `mpirun -n K bt-build`,
// tools/mpi_group.h): each builds the rows of trees assigned to it into one temporary folder on
// a shared filesystem, and rank 0 writes the forest metadata and publishes the folder once
// every rank has finished without error. The builder knows only this interface, so core/ needs
// no MPI. Every rank calls the collectives below in the same order.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace bt {

class BuildGroup {
 public:
  virtual ~BuildGroup() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  virtual std::string broadcast(const std::string& from_rank0) = 0;  // rank 0's string, on every rank
  virtual void sum(uint64_t* values, size_t count) = 0;              // element-wise sum over ranks, on every rank
  virtual bool any(bool mine) = 0;                                   // true on every rank if any rank passed true
};

// The share of one build a rank takes: rows of trees (one slab of the input each) go to ranks
// by longest-processing-time first on their estimated cost, the same on every rank. cost[i]:
// row i's estimate; returns each row's rank.
std::vector<int> assign_rows(const std::vector<uint64_t>& cost, int ranks);

}  // namespace bt
