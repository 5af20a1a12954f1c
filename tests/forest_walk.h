// SPDX-License-Identifier: Apache-2.0
#pragma once
// Test-side walk of a tree's bricks with the voxel region each covers, written independently of
// the builder so that the checks below do not inherit its bugs.
#include <functional>

#include "forest.h"

namespace bt::test {

struct BrickVisit {
  uint32_t brick = 0;
  uint32_t level = 0;
  Dims origin{};          // tree-local voxel of the brick's first cell
  int64_t cell_size = 1;  // voxels per cell axis at this level
};

inline void walk_bricks(const TreeData& t, const std::function<void(const BrickVisit&)>& f) {
  int64_t cs = 1;
  for (uint32_t l = 1; l < t.depth; ++l) cs *= t.n;
  std::function<void(const BrickVisit&)> rec = [&](const BrickVisit& v) {
    f(v);
    const int32_t ib = t.index_brick_of[v.brick];
    if (ib < 0) return;
    const uint32_t n = t.n;
    for (uint32_t cz = 0; cz < n; ++cz)
      for (uint32_t cy = 0; cy < n; ++cy)
        for (uint32_t cx = 0; cx < n; ++cx) {
          const int32_t ch = t.index_bricks[size_t(ib) * n * n * n + (cz * n + cy) * n + cx];
          if (ch < 0) continue;
          BrickVisit c;
          c.brick = uint32_t(ch);
          c.level = v.level + 1;
          c.origin = {v.origin[0] + cx * v.cell_size, v.origin[1] + cy * v.cell_size, v.origin[2] + cz * v.cell_size};
          c.cell_size = v.cell_size / n;
          rec(c);
        }
  };
  rec({0, 0, {0, 0, 0}, cs});
}

}  // namespace bt::test
