// SPDX-License-Identifier: Apache-2.0
// The block table and its skip companion (RENDERING.md "Block table"): BrickPool's per-block
// records of where the walks end, for the shader's BT_VARIANT_BLOCKS 3. Written by walking the
// resident tree from each root, as the shader's walk_to() would without LOD: a brick without an
// Indexbrick ends every walk into it (its cells are voxels at the finest level, one cell each
// otherwise), a cell with a collapsed or missing child ends the walks into that cell.
#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <vector>

#include "block_grid.h"
#include "brick_pool.h"
#include "pool_walk.h"
#include "skip_aprons.h"
#include "errors.h"
#include "trace.h"

namespace bt::vk {

namespace {
// After the records, the log2 of each block's final cell (0 for a brick of voxel cells): a run
// (RENDERING.md "Runs") takes the cell of corner 0's block, aligned to its size, as a walk does;
// in bit 7 whether that cell stands in for a child (RENDERING.md "Level step").
// A byte per block, four to a 32-bit word, in texels of `texel_bytes` after the records. After
// those, per block the child-table entry of the child its walks find missing, or -1: what a
// walk would ask for (RENDERING.md "Block table"), an int32 per block.
size_t cell_texels(size_t entries, size_t texel_bytes) { return (entries + texel_bytes - 1) / texel_bytes; }
size_t miss_texels(size_t entries, size_t texel_bytes) { return (entries * sizeof(int32_t) + texel_bytes - 1) / texel_bytes; }
size_t table_bytes(size_t entries, size_t texel_bytes) {
  return (entries + cell_texels(entries, texel_bytes) + miss_texels(entries, texel_bytes)) * texel_bytes;
}

// Aligned groups of blocks, N^3 at first and N^3 times as many at each coarsen(), each with the
// union of its blocks' value ranges and whether every block in it had one (skip_block_boxes).
class SkipGroups {
 public:
  SkipGroups(const int64_t blocks[3], uint32_t nlog) : nlog_(nlog), shift_(nlog) {
    for (int a = 0; a < 3; ++a) blocks_[a] = blocks[a];
    resize();
  }
  void widen(int64_t x, int64_t y, int64_t z, float lo, float hi) {
    const size_t i = at(x >> shift_, y >> shift_, z >> shift_);
    lo_[i] = std::min(lo_[i], lo);
    hi_[i] = std::max(hi_[i], hi);
  }
  void fail(int64_t x, int64_t y, int64_t z) { ok_[at(x >> shift_, y >> shift_, z >> shift_)] = 0; }
  size_t passing() const { return size_t(std::count(ok_.begin(), ok_.end(), uint8_t(1))); }
  // box(lo, hi) in blocks, for each group whose blocks all had ranges and whose union passes
  // test(lo, hi); the others fail.
  template <class Test, class Box>
  void each_passing(Test test, Box box) {
    for (int64_t z = 0; z < g_[2]; ++z)
      for (int64_t y = 0; y < g_[1]; ++y)
        for (int64_t x = 0; x < g_[0]; ++x) {
          const size_t i = at(x, y, z);
          if (!ok_[i] || !test(lo_[i], hi_[i])) {
            ok_[i] = 0;
            continue;
          }
          const int64_t c[3] = {x, y, z};
          int64_t lo[3], hi[3];
          for (int a = 0; a < 3; ++a) {
            lo[a] = c[a] << shift_;
            hi[a] = std::min(blocks_[a], (c[a] + 1) << shift_);
          }
          box(lo, hi);
        }
  }
  // Groups N times as wide.
  void coarsen() {
    const int64_t old[3] = {g_[0], g_[1], g_[2]};
    std::vector<float> lo = std::move(lo_), hi = std::move(hi_);
    std::vector<uint8_t> ok = std::move(ok_);
    shift_ += nlog_;
    resize();
    for (int64_t z = 0; z < old[2]; ++z)
      for (int64_t y = 0; y < old[1]; ++y)
        for (int64_t x = 0; x < old[0]; ++x) {
          const size_t from = size_t((z * old[1] + y) * old[0] + x), to = at(x >> nlog_, y >> nlog_, z >> nlog_);
          lo_[to] = std::min(lo_[to], lo[from]);
          hi_[to] = std::max(hi_[to], hi[from]);
          ok_[to] &= ok[from];
        }
  }

 private:
  void resize() {
    for (int a = 0; a < 3; ++a) g_[a] = (blocks_[a] + (int64_t(1) << shift_) - 1) >> shift_;
    const size_t n = size_t(g_[0] * g_[1] * g_[2]);
    lo_.assign(n, std::numeric_limits<float>::infinity());
    hi_.assign(n, -std::numeric_limits<float>::infinity());
    ok_.assign(n, 1);
  }
  size_t at(int64_t x, int64_t y, int64_t z) const { return size_t((z * g_[1] + y) * g_[0] + x); }
  uint32_t nlog_, shift_;  // shift_: log2 of a group's width in blocks
  int64_t blocks_[3], g_[3];
  std::vector<float> lo_, hi_;
  std::vector<uint8_t> ok_;
};

}  // namespace

size_t BrickPool::block_table_entries() const {
  const uint32_t n = meta_.brick_size;
  return size_t(blocks_per_axis(meta_.dims[0], n) * blocks_per_axis(meta_.dims[1], n) * blocks_per_axis(meta_.dims[2], n));
}

size_t BrickPool::table_share() const {
  return std::max(bytes_ / kBlockTableShare, table_floor_ ? table_floor_ : kBlockTableFloor);
}

bool BrickPool::block_table_fits() const {
  const size_t entries = block_table_entries(), bytes = table_bytes(entries, sizeof(int32_t)) + entries;  // + the skip blocks
  return bytes <= table_share() && table_bytes(entries, sizeof(int32_t)) <= ctx_.max_texel_view_bytes(sizeof(int32_t)) &&
         entries < (size_t(1) << 30);
}

bool BrickPool::skip_blocks_fit() const {
  if (block_table_fits()) return true;
  const size_t skip = (block_table_entries() + 15) / 16 * 16,
               bytes = skip + (coarse_table_fits() ? coarse_table_entries() * 16 : 0);
  return bytes <= table_share() && skip <= ctx_.max_texel_view_bytes(sizeof(uint32_t)) &&
         block_table_entries() < (size_t(1) << 31);
}

bool BrickPool::block_quads_fit() const {
  const size_t entries = block_table_entries();
  const size_t quads = table_bytes(entries, 4 * sizeof(int32_t));
  return block_table_fits() && table_bytes(entries, sizeof(int32_t)) + quads + entries <= table_share() &&
         quads <= ctx_.max_texel_view_bytes(4 * sizeof(int32_t));
}

void BrickPool::update_block_table() {
  if (block_table_generation_ == generation_ && block_table_cut_ == table_cut_key()) return;
  if (!block_table_fits()) throw Error("brick pool: the block table does not fit its share of the budget");
  const uint32_t n = meta_.brick_size, nlog = uint32_t(std::countr_zero(n));
  const int64_t g[3] = {blocks_per_axis(meta_.dims[0], n), blocks_per_axis(meta_.dims[1], n), blocks_per_axis(meta_.dims[2], n)};
  const size_t entries = block_table_entries();
  if (block_table_.size() < table_bytes(entries, sizeof(int32_t)))
    block_table_ =
        Buffer(ctx_, std::max<size_t>(table_bytes(entries, sizeof(int32_t)), 16), Buffer::Memory::Mapped, Buffer::Usage::Texel);
  int32_t* table = static_cast<int32_t*>(block_table_.data());
  uint8_t* cell_log = reinterpret_cast<uint8_t*>(table + entries);  // the words after the records
  int32_t* miss = table + entries + cell_texels(entries, sizeof(int32_t));
  walk_resident([&](int32_t value_slot, int32_t index_slot, const int64_t org[3], uint32_t level) {
    const int64_t cs = meta_.tree_size >> (nlog * (level + 1));
    if (index_slot < 0 && cs == 1) {  // voxel cells: the brick is one block
      fill_box(table, g, nlog, org, n, value_slot);
      fill_box(cell_log, g, nlog, org, n, uint8_t(0));
      fill_box(miss, g, nlog, org, n, int32_t(-1));
      return false;
    }
    // Cells that end the walks: all of a coarse leaf's, an inner brick's without a resident child.
    const int32_t first = value_slot << (3 * nlog);  // the slot's first value
    const int32_t* e = index_slot >= 0 ? child_entries(index_slot) : nullptr;
    for (uint32_t c = 0; c < cells_; ++c) {
      if (e && e[2 * c] >= 0 && !lod_stops(e[2 * c])) continue;  // a resident child below the cut ends nothing here
      const int64_t at[3] = {org[0] + int64_t(c & (n - 1)) * cs, org[1] + int64_t((c >> nlog) & (n - 1)) * cs,
                             org[2] + int64_t(c >> (2 * nlog)) * cs};
      fill_box(table, g, nlog, at, cs, -1 - (first + int32_t(c)));
      // Bit 7: the cell stands in for a child (missing, or below the cut): the level step's test.
      const bool stand = e && e[2 * c] != BT_CHILD_COLLAPSED;
      fill_box(cell_log, g, nlog, at, cs, uint8_t(std::countr_zero(uint64_t(cs)) | (stand ? 0x80 : 0)));
      // The entry descend() finds missing: the index slot's cell, as the walk computes it.
      fill_box(miss, g, nlog, at, cs, e && e[2 * c] == BT_CHILD_MISSING ? (index_slot << (3 * nlog)) | int32_t(c) : int32_t(-1));
    }
    return true;
  });
  if (block_quads_fit()) {
    if (block_quads_.size() < table_bytes(entries, 4 * sizeof(int32_t)))
      block_quads_ = Buffer(ctx_, std::max<size_t>(table_bytes(entries, 4 * sizeof(int32_t)), 16), Buffer::Memory::Mapped,
                            Buffer::Usage::Texel);
    int32_t* quads = static_cast<int32_t*>(block_quads_.data());
    std::memcpy(quads + 4 * entries, cell_log, entries);  // after the quads, in texels of 16 bytes
    std::memcpy(quads + 4 * (entries + cell_texels(entries, 16)), miss, entries * sizeof(int32_t));
    for (int64_t z = 0; z < g[2]; ++z)
      for (int64_t y = 0; y < g[1]; ++y) {
        const int32_t* row = table + (z * g[1] + y) * g[0];
        const int32_t* up = table + (z * g[1] + std::min(y + 1, g[1] - 1)) * g[0];  // +y, clamped as the shader's b1
        int32_t* q = quads + 4 * (z * g[1] + y) * g[0];
        for (int64_t x = 0; x < g[0]; ++x) {
          const int64_t x1 = std::min(x + 1, g[0] - 1);
          q[4 * x] = row[x];
          q[4 * x + 1] = row[x1];
          q[4 * x + 2] = up[x];
          q[4 * x + 3] = up[x1];
        }
      }
  }
  block_table_generation_ = generation_;
  block_table_cut_ = table_cut_key();
  bt::trace("block table written");
}

void BrickPool::update_skip_blocks(bool exact_values) {
  // Aprons only where the table is current and a block's missing child says where values are
  // not the voxels' own; never with a cut (its cells are means).
  const bool aprons = exact_values && meta_.threshold == 0 && !cut_active_;
  // A block of the block table wide where the one-block and merged boxes are added (from the
  // current table); else as wide as the finest resident bricks, of which every skip box (a
  // brick's) is a union. A roots-only pool of a 2048^3 forest at N 4 so needs 512 bytes, not
  // 128 MiB, which each pool generation cleared (139 ms) and the first frame's samples read
  // with a cache miss each (10% of its frame in perf).
  const bool boxes = block_table_generation_ == generation_ && block_table_cut_ == table_cut_key() && !staging_;
  const uint32_t shift = boxes ? uint32_t(std::countr_zero(meta_.brick_size))
                               : uint32_t(std::countr_zero(uint64_t(meta_.tree_size))) -
                                     uint32_t(std::countr_zero(meta_.brick_size)) * uint32_t(finest_level());
  if (skip_blocks_generation_ == generation_ && skip_blocks_cull_version_ == cull_version_ &&
      skip_blocks_cut_ == table_cut_key() && skip_blocks_aprons_ == aprons && skip_shift_ == shift)
    return;
  if (!cull_set_ || cull_mode_ == RenderMode::Mip) throw Error("brick pool: skip blocks need DVR or isosurface culling bits");
  const uint32_t nlog = uint32_t(std::countr_zero(meta_.brick_size));
  const int64_t w = int64_t(1) << shift;
  const int64_t g[3] = {blocks_per_axis(meta_.dims[0], w), blocks_per_axis(meta_.dims[1], w), blocks_per_axis(meta_.dims[2], w)};
  const size_t bytes = size_t(g[0] * g[1] * g[2] + 15) / 16 * 16;
  if (skip_blocks_.size() < bytes) skip_blocks_ = Buffer(ctx_, bytes, Buffer::Memory::Mapped, Buffer::Usage::Texel);
  uint8_t* table = static_cast<uint8_t*>(skip_blocks_.data());
  std::fill(table, table + bytes, uint8_t(0));
  walk_resident([&](int32_t value_slot, int32_t, const int64_t org[3], uint32_t level) {
    if (!skippable(value_slot)) return !sealed(value_slot);  // sealed: nothing skippable below
    fill_box(table, g, shift, org, meta_.tree_size >> (nlog * level), uint8_t(level + 1));
    return false;  // the coarsest skippable brick is the skip box
  });
  if (boxes) {
    skip_block_boxes(table, g);
    if (aprons) {
      const size_t blocks = block_table_entries();
      const int32_t* miss = static_cast<const int32_t*>(block_table_.data()) + blocks + cell_texels(blocks, sizeof(int32_t));
      mark_apron_boxes(table, g, miss, nlog, meta_.depth);
    }
  }
  skip_blocks_aprons_ = aprons;
  skip_shift_ = shift;
  skip_blocks_generation_ = generation_;
  skip_blocks_cut_ = table_cut_key();
  skip_blocks_cull_version_ = cull_version_;
  bt::trace("skip blocks written");
}

// Skip boxes one block wide, for blocks that no brick's box skips: a box takes the corners up to
// one voxel past its far faces (skip_box, BT_FLAG_APRON_SKIP), so its values are those of the
// block and of the first layers of the seven blocks beyond its far faces, edges and corner.
// Bounded by the blocks' own values: a cell's value where the walks end in one (collapsed, or of
// a coarse leaf), a voxel brick's own range (its N^3 values, no apron), which for the block
// itself may be narrowed by its stored range (apron both sides). In the water scene a quarter of
// the cells lie in blocks of one cell, whose bricks' ranges span much more and rarely pass: the
// bricktree skipped 19% of the cells where the dense shader's 8^3 macrocells skip 29%; with these
// boxes about 35%. Read from the block table, so only where it is current, and from host-visible
// values (not staging). Where the pool can miss, only blocks whose walks find no child missing:
// the box then holds only the corners inside the block (no BT_FLAG_APRON_SKIP), whose walks ask
// for nothing, so no request is lost by skipping them. (The frames' requests rarely show it:
// the samples across the block's faces, not skipped, ask for the same child.)
void BrickPool::skip_block_boxes(uint8_t* skip, const int64_t g[3]) {
  const int32_t* table = static_cast<const int32_t*>(block_table_.data());
  const uint8_t one_block = uint8_t(meta_.depth);  // 1 + the finest level, whose bricks are one block
  const size_t dsize = dtype_size(meta_.dtype), seg = size_t(4) << segment_shift_, blocks = block_table_entries();
  const int32_t* miss = table + blocks + cell_texels(blocks, sizeof(int32_t));  // update_block_table's layout
  auto value_at = [&](size_t index) {
    const size_t at = index * dsize;
    const std::byte* p = static_cast<const std::byte*>(segments_.at(at / seg).data()) + at % seg;
    return dispatch_storable(meta_.dtype, [&](auto t) {
      decltype(t) v;
      std::memcpy(&v, p, sizeof v);
      return float(v);
    });
  };
  // The voxel bricks' own ranges, per value slot, once per pool generation (a new TF only
  // retests them): a scan of their values.
  if (own_range_generation_ != generation_ || own_range_cut_ != table_cut_key()) {  // the slots the table holds
    own_range_.resize(2 * slots_.size());
    dispatch_storable(meta_.dtype, [&](auto zero) {
      using T = decltype(zero);
      for (size_t b = 0; b < blocks; ++b) {
        if (table[b] < 0) continue;
        const size_t slot = size_t(table[b]), at = slot * vbytes_;  // a brick never straddles segments
        const std::byte* p = static_cast<const std::byte*>(segments_.at(at / seg).data()) + at % seg;
        T lo = std::numeric_limits<T>::max(), hi = std::numeric_limits<T>::lowest();
        for (uint32_t i = 0; i < cells_; ++i) {
          T v;
          std::memcpy(&v, p + size_t(i) * sizeof(T), sizeof v);
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        own_range_[2 * slot] = float(lo);
        own_range_[2 * slot + 1] = float(hi);
      }
    });
    own_range_generation_ = generation_;
    own_range_cut_ = table_cut_key();
  }
  auto widen_by = [&](int64_t b, float& lo, float& hi) {
    const int32_t e = table[b];
    if (e >= 0) {
      lo = std::min(lo, own_range_[2 * size_t(e)]);
      hi = std::max(hi, own_range_[2 * size_t(e) + 1]);
    } else {
      const float v = value_at(size_t(-1 - int64_t(e)));  // value index -1 - e (update_block_table)
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  };
  const uint32_t nlog = uint32_t(std::countr_zero(meta_.brick_size));
  SkipGroups groups(g, nlog);
  for (int64_t z = 0; z < g[2]; ++z)
    for (int64_t y = 0; y < g[1]; ++y)
      for (int64_t x = 0; x < g[0]; ++x) {
        const int64_t b = (z * g[1] + y) * g[0] + x;
        if (miss[b] >= 0) {  // its walks ask for a brick: no box of its own, nor a larger one
          groups.fail(x, y, z);
          continue;
        }
        if (skip[b] != 0) {
          // In a skippable brick's box: for the merge, the stored range of the brick its walks
          // end in bounds its values and the voxel past its far faces (a cell's value is a mean
          // of values in it), at the cost of a read instead of eight.
          const int32_t e = table[b];
          const Slot& r = slots_[size_t(e >= 0 ? e : (-1 - e) >> (3 * nlog))];
          groups.widen(x, y, z, r.range[0], r.range[1]);
          continue;
        }
        float lo = std::numeric_limits<float>::infinity(), hi = -lo;
        for (int i = 0; i < 8; ++i) {
          const int64_t nx = x + (i & 1), ny = y + ((i >> 1) & 1), nz = z + (i >> 2);
          if (nx < g[0] && ny < g[1] && nz < g[2]) widen_by((nz * g[1] + ny) * g[0] + nx, lo, hi);
        }
        if (table[b] >= 0) {  // both bounds hold: the narrower of each side
          lo = std::max(lo, slots_[size_t(table[b])].range[0]);
          hi = std::min(hi, slots_[size_t(table[b])].range[1]);
        }
        if (cull_test_.skip(lo, hi)) skip[b] = one_block;
        groups.widen(x, y, z, lo, hi);
      }
  // Boxes of N^3 blocks, then of N^3 of those, up to a tree, where no block inside asks for a
  // brick and the union of the blocks' ranges passes: it bounds every value a walk fetches in
  // the box, and with BT_FLAG_APRON_SKIP one voxel beyond its far faces, so every sample the
  // box skips. (The blocks' own tests would not do: a range narrowed by its brick's stored range
  // need not hold a lossy neighbour's value across the face, which a sample inside the larger
  // box interpolates.) Where many blocks pass, as in a sparse volume's empty space, a ray skips
  // it in a few long jumps instead of one a block: the sparse 256^3 frame 2.3x faster.
  for (uint32_t level = one_block - 1; level >= 1 && groups.passing() > 0; --level) {
    groups.each_passing([&](float lo, float hi) { return cull_test_.skip(lo, hi); },
                        [&](const int64_t lo[3], const int64_t hi[3]) {
                          for (int64_t z = lo[2]; z < hi[2]; ++z)
                            for (int64_t y = lo[1]; y < hi[1]; ++y)
                              for (int64_t x = lo[0]; x < hi[0]; ++x) {
                                uint8_t& e = skip[(z * g[1] + y) * g[0] + x];
                                e = std::min(e, uint8_t(level));
                              }
                        });
    groups.coarsen();
  }
}

}  // namespace bt::vk
