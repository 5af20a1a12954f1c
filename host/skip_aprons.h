// SPDX-License-Identifier: Apache-2.0
#pragma once
// Which skip boxes may also skip the corners one voxel past their far faces in a pool that can
// miss bricks (BT_SKIP_APRON, RENDERING.md "Block table").
#include <cstdint>

namespace bt::vk {

// skip: the skip blocks' bytes (1 + the box's level, update_skip_blocks) over the block grid g;
// miss: per block the child entry its walks find missing, or -1 (update_block_table). Sets
// BT_SKIP_APRON on every block of each box none of whose shell blocks - those within one block
// of its far faces, inside or outside it - has a missing child. `depth`: the forest's levels,
// so that a byte of `depth` names a one-block box.
void mark_apron_boxes(uint8_t* skip, const int64_t g[3], const int32_t* miss, uint32_t nlog, uint32_t depth);

}  // namespace bt::vk
