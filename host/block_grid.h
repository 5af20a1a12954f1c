// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the block table (block_table.cpp) and the coarse table (coarse_table.cpp) share: the
// budget share they may take, and filling the records of a box of blocks.
#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace bt::vk {

// At most this share of the pool's budget, on top of it, or 16 MiB whatever the pool: at N 4 a
// block is 64 voxels, so the block table is a 64th of float32 values and a 16th of uint8 ones
// (and its skip companion a byte per block). The floor is for small pools of heavily collapsed
// forests, whose frames need the block table's skip boxes most: a sparse 256^3 float32 forest
// of 3.6 MB needs 2.5 MB of tables, and its frames took 2.3x as long with the coarse table
// (session 28). A constant, so it does not grow with the volume.
constexpr size_t kBlockTableShare = 8;
constexpr size_t kBlockTableFloor = size_t(16) << 20;

inline int64_t blocks_per_axis(uint64_t voxels, uint64_t width) { return int64_t((voxels + width - 1) / width); }

// The blocks of the box [org, org + span) inside the volume's block grid g get value e.
template <class T>
void fill_box(T* table, const int64_t g[3], uint32_t nlog, const int64_t org[3], int64_t span, T e) {
  int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = org[a] >> nlog;
    hi[a] = std::min(g[a], (org[a] + span) >> nlog);
    if (lo[a] >= hi[a]) return;
  }
  for (int64_t z = lo[2]; z < hi[2]; ++z)
    for (int64_t y = lo[1]; y < hi[1]; ++y)
      std::fill(table + (z * g[1] + y) * g[0] + lo[0], table + (z * g[1] + y) * g[0] + hi[0], e);
}

}  // namespace bt::vk
