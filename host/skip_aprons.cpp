// SPDX-License-Identifier: Apache-2.0
// A skip box's corners reach one voxel past its far faces where the values there are the
// voxels' own and no walk there asks for a brick (RENDERING.md "Block table"). A complete
// lossless pool has that everywhere (BT_FLAG_APRON_SKIP); a stream's pool almost everywhere
// once the view's bricks are in, but without the apron its frames took twice as long as the
// preloaded ones (sparse 256^3, converged, 1024x768: 370 ms against 190 ms), for the samples
// across every box's far faces. The samples the apron adds have corners only in the blocks
// within one block of the far faces: where none of those blocks finds a child missing, each
// reads what the complete pool reads (voxels or collapsed cells, lossless: the voxels'
// values, inside the box's stored range with its apron), and asks for nothing, so skipping
// them changes neither the image nor the requests.
#include "skip_aprons.h"

#include <algorithm>

#include "gpu_layout.h"

namespace bt::vk {

namespace {
// Whether some block of box [lo, hi) (in blocks) within one block of its far faces, inside or
// just outside, has a missing child.
bool shell_misses(const int64_t g[3], const int32_t* miss, const int64_t lo[3], const int64_t hi[3]) {
  const int64_t end[3] = {std::min(hi[0] + 1, g[0]), std::min(hi[1] + 1, g[1]), std::min(hi[2] + 1, g[2])};
  for (int64_t z = lo[2]; z < end[2]; ++z)
    for (int64_t y = lo[1]; y < end[1]; ++y) {
      // Away from the far faces in z and y only the last layers in x are in the shell.
      const bool face = z >= hi[2] - 1 || y >= hi[1] - 1;
      const int32_t* row = miss + (z * g[1] + y) * g[0];
      for (int64_t x = face ? lo[0] : std::max(lo[0], hi[0] - 1); x < end[0]; ++x)
        if (row[x] >= 0) return true;
    }
  return false;
}
}  // namespace

void mark_apron_boxes(uint8_t* skip, const int64_t g[3], const int32_t* miss, uint32_t nlog, uint32_t depth) {
  for (int64_t z = 0; z < g[2]; ++z)
    for (int64_t y = 0; y < g[1]; ++y)
      for (int64_t x = 0; x < g[0]; ++x) {
        const uint8_t e = skip[(z * g[1] + y) * g[0] + x];
        if (e == 0 || e >= BT_SKIP_APRON) continue;
        // A box of level e - 1 is N^(depth - e) blocks wide; every block in it has its byte.
        const uint32_t wlog = nlog * (depth - e);
        const int64_t at[3] = {x, y, z};
        int64_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
          lo[a] = at[a] >> wlog << wlog;
          hi[a] = std::min(g[a], lo[a] + (int64_t(1) << wlog));
        }
        if (lo[0] != x || lo[1] != y || lo[2] != z) continue;  // at the box's first block only
        if (shell_misses(g, miss, lo, hi)) continue;
        for (int64_t k = lo[2]; k < hi[2]; ++k)
          for (int64_t j = lo[1]; j < hi[1]; ++j)
            for (int64_t i = lo[0]; i < hi[0]; ++i) {
              uint8_t& b = skip[(k * g[1] + j) * g[0] + i];
              if (b == e) b |= BT_SKIP_APRON;
            }
      }
}

}  // namespace bt::vk
