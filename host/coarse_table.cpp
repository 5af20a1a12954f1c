// SPDX-License-Identifier: Apache-2.0
// The coarse table (RENDERING.md "Coarse table"): the block table's records for pools whose
// block table would not fit its share of the budget (a sparse forest's few value bricks, a large
// volume). A walk into an N-aligned block ends either in a brick of voxel cells (one block) or
// in a cell at least N wide; every cell at least N^2 wide covers whole N^2-aligned blocks, and
// every narrower one is a cell of the brick one level above the voxel bricks, whose span is one
// N^2-aligned block. So per N^2-aligned block one record says either "the walks all end in this
// cell" or "they reach this brick": the shader reads the brick's child table for the N-block's
// cell and has the block table's record, with no walk. Written by walking the resident trees
// from their roots, as block_table.cpp does. With a LOD cut (BrickPool::set_lod) a cell whose
// child the cut stops stands in for it: a wide cell's record says so (missing entry -2: stands
// in, nothing to ask for); a brick of the level above the voxel bricks whose children the cut
// stops gets a mask of them, a bit per cell in texels after the records, as the shader's walk
// would stop there.
#include <bit>

#include "block_grid.h"
#include "brick_pool.h"
#include "pool_walk.h"
#include "errors.h"
#include "trace.h"

namespace bt::vk {

namespace {
// One texel (RGBA32I), as bricktree.comp's variant 4 reads it.
// brick: (value slot >= 0, index slot or -1, 0, 1 + its cut mask's first texel after the records or 0);
// one cell: (-1 - value index, log2 size, missing entry, or -2 where it stands in for a child the cut stops, or -1, 0)
struct CoarseRecord {
  int32_t x, y, z, w;
};
static_assert(sizeof(CoarseRecord) == 16);

// A cut mask: a bit per cell of a brick, 128 to a texel.
size_t mask_texels(uint32_t cells) { return (cells + 127) / 128; }
}  // namespace

size_t BrickPool::coarse_table_entries() const {
  const uint64_t w = uint64_t(meta_.brick_size) * meta_.brick_size;
  return size_t(blocks_per_axis(meta_.dims[0], w) * blocks_per_axis(meta_.dims[1], w) * blocks_per_axis(meta_.dims[2], w));
}

// With a cut, room for a cut mask per record: at most one brick of the level above the voxel
// bricks per N^2 block.
bool BrickPool::coarse_table_fits(bool cut) const {
  const size_t entries = coarse_table_entries(), bytes = entries * sizeof(CoarseRecord) * (1 + (cut ? mask_texels(cells_) : 0));
  return meta_.depth >= 2 && bytes <= table_share() && bytes <= ctx_.max_texel_view_bytes(sizeof(CoarseRecord)) &&
         entries < (size_t(1) << 31);
}

void BrickPool::update_coarse_table() {
  if (coarse_table_generation_ == generation_ && coarse_table_cut_ == table_cut_key()) return;
  if (!coarse_table_fits(cut_active_)) throw Error("brick pool: the coarse table does not fit its share of the budget");
  const uint32_t n = meta_.brick_size, nlog = uint32_t(std::countr_zero(n)), clog = 2 * nlog;
  const uint64_t w = uint64_t(n) * n;
  const int64_t g[3] = {blocks_per_axis(meta_.dims[0], w), blocks_per_axis(meta_.dims[1], w), blocks_per_axis(meta_.dims[2], w)};
  const size_t entries = coarse_table_entries(), per_mask = mask_texels(cells_);
  const size_t bytes = entries * sizeof(CoarseRecord) * (1 + (cut_active_ ? per_mask : 0));
  if (coarse_table_.size() < bytes)
    coarse_table_ = Buffer(ctx_, std::max<size_t>(bytes, 16), Buffer::Memory::Mapped, Buffer::Usage::Texel);
  CoarseRecord* table = static_cast<CoarseRecord*>(coarse_table_.data());
  uint32_t* masks = reinterpret_cast<uint32_t*>(table + entries);
  size_t next_mask = 0;                           // in texels after the records
  const uint32_t above_voxels = meta_.depth - 2;  // the level whose cells are N voxels wide
  walk_resident([&](int32_t value_slot, int32_t index_slot, const int64_t org[3], uint32_t level) {
    if (level == above_voxels) {  // the walks reach this brick: its child table has the rest
      int32_t mask_at = 0;
      const int32_t* e = index_slot >= 0 && cut_active_ ? child_entries(index_slot) : nullptr;
      for (uint32_t c = 0; e && c < cells_; ++c)
        if (e[2 * c] >= 0 && lod_stops(e[2 * c])) {
          if (mask_at == 0) {
            mask_at = int32_t(1 + next_mask);
            std::fill(masks + 4 * next_mask, masks + 4 * (next_mask + per_mask), 0u);
            next_mask += per_mask;
          }
          masks[4 * size_t(mask_at - 1) + c / 32] |= 1u << (c % 32);
        }
      fill_box(table, g, clog, org, int64_t(w), CoarseRecord{value_slot, index_slot, 0, mask_at});
      return false;
    }
    const int64_t cs = meta_.tree_size >> (nlog * (level + 1));  // >= N^2
    const int32_t first = value_slot << (3 * nlog);
    const int32_t* e = index_slot >= 0 ? child_entries(index_slot) : nullptr;
    for (uint32_t c = 0; c < cells_; ++c) {
      if (e && e[2 * c] >= 0 && !lod_stops(e[2 * c])) continue;  // the walks go on into the child
      const int64_t at[3] = {org[0] + int64_t(c & (n - 1)) * cs, org[1] + int64_t((c >> nlog) & (n - 1)) * cs,
                             org[2] + int64_t(c >> (2 * nlog)) * cs};
      const int32_t miss = !e || e[2 * c] == BT_CHILD_COLLAPSED ? -1
                           : e[2 * c] == BT_CHILD_MISSING       ? (index_slot << (3 * nlog)) | int32_t(c)
                                                                : -2;  // resident, stopped by the cut
      fill_box(table, g, clog, at, cs, CoarseRecord{-1 - (first + int32_t(c)), int32_t(std::countr_zero(uint64_t(cs))), miss, 0});
    }
    return true;
  });
  coarse_table_generation_ = generation_;
  coarse_table_cut_ = table_cut_key();
  bt::trace("coarse table written");
}

}  // namespace bt::vk
