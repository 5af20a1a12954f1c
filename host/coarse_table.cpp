// SPDX-License-Identifier: Apache-2.0
// The coarse table (RENDERING.md "Coarse table"): the block table's records for pools whose
// block table would not fit its share of the budget (a sparse forest's few value bricks, a large
// volume). A walk into an N-aligned block ends either in a brick of voxel cells (one block) or
// in a cell at least N wide; every cell at least N^2 wide covers whole N^2-aligned blocks, and
// every narrower one is a cell of the brick one level above the voxel bricks, whose span is one
// N^2-aligned block. So per N^2-aligned block one record says either "the walks all end in this
// cell" or "they reach this brick": the shader reads the brick's child table for the N-block's
// cell and has the block table's record, with no walk. Written by walking the resident trees
// from their roots, as block_table.cpp does.
#include <bit>

#include "block_grid.h"
#include "brick_pool.h"
#include "pool_walk.h"
#include "errors.h"
#include "trace.h"

namespace bt::vk {

namespace {
// One texel (RGBA32I), as bricktree.comp's variant 4 reads it.
struct CoarseRecord {
  int32_t x, y, z,
      w;  // brick: (value slot >= 0, index slot or -1, 0, 0); one cell: (-1 - value index, log2 size, missing entry or -1, 0)
};
static_assert(sizeof(CoarseRecord) == 16);
}  // namespace

size_t BrickPool::coarse_table_entries() const {
  const uint64_t w = uint64_t(meta_.brick_size) * meta_.brick_size;
  return size_t(blocks_per_axis(meta_.dims[0], w) * blocks_per_axis(meta_.dims[1], w) * blocks_per_axis(meta_.dims[2], w));
}

bool BrickPool::coarse_table_fits() const {
  const size_t entries = coarse_table_entries(), bytes = entries * sizeof(CoarseRecord);
  return meta_.depth >= 2 && bytes <= std::max(bytes_ / kBlockTableShare, kBlockTableFloor) &&
         bytes <= ctx_.max_texel_view_bytes(sizeof(CoarseRecord)) && entries < (size_t(1) << 31);
}

void BrickPool::update_coarse_table() {
  // Its records defer to the child table below them, which knows no cut (set_lod).
  if (cut_active_) throw Error("brick pool: the coarse table has no LOD cut");
  if (coarse_table_generation_ == generation_) return;
  if (!coarse_table_fits()) throw Error("brick pool: the coarse table does not fit its share of the budget");
  const uint32_t n = meta_.brick_size, nlog = uint32_t(std::countr_zero(n)), clog = 2 * nlog;
  const uint64_t w = uint64_t(n) * n;
  const int64_t g[3] = {blocks_per_axis(meta_.dims[0], w), blocks_per_axis(meta_.dims[1], w), blocks_per_axis(meta_.dims[2], w)};
  const size_t bytes = coarse_table_entries() * sizeof(CoarseRecord);
  if (coarse_table_.size() < bytes)
    coarse_table_ = Buffer(ctx_, std::max<size_t>(bytes, 16), Buffer::Memory::Mapped, Buffer::Usage::Texel);
  CoarseRecord* table = static_cast<CoarseRecord*>(coarse_table_.data());
  const uint32_t above_voxels = meta_.depth - 2;  // the level whose cells are N voxels wide
  walk_resident([&](int32_t value_slot, int32_t index_slot, const int64_t org[3], uint32_t level) {
    if (level == above_voxels) {  // the walks reach this brick: its child table has the rest
      fill_box(table, g, clog, org, int64_t(w), CoarseRecord{value_slot, index_slot, 0, 0});
      return false;
    }
    const int64_t cs = meta_.tree_size >> (nlog * (level + 1));  // >= N^2
    const int32_t first = value_slot << (3 * nlog);
    const int32_t* e = index_slot >= 0 ? child_entries(index_slot) : nullptr;
    for (uint32_t c = 0; c < cells_; ++c) {
      if (e && e[2 * c] >= 0) continue;
      const int64_t at[3] = {org[0] + int64_t(c & (n - 1)) * cs, org[1] + int64_t((c >> nlog) & (n - 1)) * cs,
                             org[2] + int64_t(c >> (2 * nlog)) * cs};
      const int32_t miss = e && e[2 * c] == BT_CHILD_MISSING ? (index_slot << (3 * nlog)) | int32_t(c) : -1;
      fill_box(table, g, clog, at, cs, CoarseRecord{-1 - (first + int32_t(c)), int32_t(std::countr_zero(uint64_t(cs))), miss, 0});
    }
    return true;
  });
  coarse_table_generation_ = generation_;
  bt::trace("coarse table written");
}

}  // namespace bt::vk
