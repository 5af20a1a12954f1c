// SPDX-License-Identifier: Apache-2.0
#include "mpi_group.h"

#include <algorithm>
#include <cstdlib>

#include "errors.h"

#ifdef BT_HAVE_MPI
#include <mpi.h>
#endif

namespace bt::tool {

#ifdef BT_HAVE_MPI
namespace {

// Any launcher that sets up a world: OpenMPI's mpirun, PMI (MPICH, Slurm's srun), PMIx.
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw Error(std::string("MPI: ") + what + " failed");
}

class MpiWorld : public MpiGroup {
 public:
  MpiWorld(int* argc, char*** argv) {
    int provided = 0;
    // Collectives come from the main thread only; the builder's threads never call MPI.
    check(MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~MpiWorld() override { MPI_Finalize(); }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  std::string broadcast(const std::string& from_rank0) override {
    unsigned long long n = from_rank0.size();
    check(MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD), "MPI_Bcast");
    std::string s = rank_ == 0 ? from_rank0 : std::string(size_t(n), '\0');
    check(MPI_Bcast(s.data(), int(n), MPI_CHAR, 0, MPI_COMM_WORLD), "MPI_Bcast");
    return s;
  }
  void sum(uint64_t* values, size_t count) override {
    check(MPI_Allreduce(MPI_IN_PLACE, values, int(count), MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce");
  }
  void gather(const float* mine, size_t count, float* all) override {
    // In pieces of at most 2^30 floats: MPI counts are ints.
    constexpr size_t kPiece = size_t(1) << 30;
    for (size_t at = 0; at < count; at += kPiece) {
      const int n = int(std::min(kPiece, count - at));
      if (count <= kPiece) {
        check(MPI_Gather(mine, n, MPI_FLOAT, all, n, MPI_FLOAT, 0, MPI_COMM_WORLD), "MPI_Gather");
      } else {
        for (int r = 0; r < size_; ++r) {  // large images: one rank's piece at a time
          if (rank_ == 0 && r == 0) std::copy(mine + at, mine + at + n, all + at);
          else if (rank_ == 0)
            check(MPI_Recv(all + size_t(r) * count + at, n, MPI_FLOAT, r, 7, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
          else if (rank_ == r) check(MPI_Send(mine + at, n, MPI_FLOAT, 0, 7, MPI_COMM_WORLD), "MPI_Send");
        }
      }
    }
  }
  [[noreturn]] void abort(int code) override {
    MPI_Abort(MPI_COMM_WORLD, code);
    std::_Exit(code);
  }
  bool any(bool mine) override {
    int v = mine ? 1 : 0;
    check(MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_LOR, MPI_COMM_WORLD), "MPI_Allreduce");
    return v != 0;
  }

 private:
  int rank_ = 0, size_ = 1;
};

}  // namespace

std::unique_ptr<MpiGroup> mpi_world(int* argc, char*** argv) {
  if (!launched_by_mpi()) return nullptr;
  return std::make_unique<MpiWorld>(argc, argv);
}
bool have_mpi() { return true; }
#else
std::unique_ptr<MpiGroup> mpi_world(int*, char***) { return nullptr; }
bool have_mpi() { return false; }
#endif

}  // namespace bt::tool
