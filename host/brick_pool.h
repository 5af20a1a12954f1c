// SPDX-License-Identifier: Apache-2.0
#pragma once
// The brick pool: a fixed number of Valuebrick slots and Indexbrick slots, allocated once within
// a byte budget, and the slot-addressed tree the shader walks. A resident inner node's index slot
// holds, per cell, the child's value slot (resident), -2 (exists, not resident: the shader
// requests it) or -1 (collapsed). The shader therefore touches only pool memory, and opening a
// forest of any size costs its metadata and one root brick per tree.
#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "brick_reader.h"
#include "forest.h"
#include "gpu_layout.h"
#include "pool_prefault.h"
#include "scene.h"
#include "step_class.h"
#include "tf_culling.h"
#include "vk_buffer.h"
#include "vk_context.h"

namespace bt::vk {

inline constexpr int32_t kChildCollapsed = BT_CHILD_COLLAPSED;
inline constexpr int32_t kChildMissing = BT_CHILD_MISSING;

struct NodeKey {
  int tree = 0;
  uint32_t brick = 0;
  bool operator==(const NodeKey&) const = default;
  uint64_t packed() const { return (uint64_t(uint32_t(tree)) << 32) | brick; }
};

class BrickPool {
 public:
  // budget_bytes: all pool buffers together; 0 = room for the whole forest. segment_bytes: 0 =
  // the device's maxStorageBufferRange. Throws bt::Error when the budget cannot hold the roots.
  // staging: value segments in device-local memory the host never maps, filled by copies from a
  // mapped ring (for devices whose device-local memory is not host-visible; forced in tests).
  // texel_words: words of values per texel of the segments' views (1, 2 or 4; 0: the fewest the
  // values allow, BrickPool::texel_words); forced in tests.
  BrickPool(Context& ctx, const Forest& f, size_t budget_bytes, size_t segment_bytes, bool staging = false,
            size_t child_segment_bytes = 0, uint32_t texel_words = 0);
  // The budget when the user names none: a quarter of RAM, at most what the values that fit one
  // view of 8-byte texels (1 GiB on lavapipe) need with their share of the other tables: each
  // segment in use costs the shader one fetch more per value it reads on lavapipe, and 16-byte
  // texels cost more per fetch (RENDERING.md). At most the whole forest.
  static size_t default_budget(const Context& ctx, const Forest& f);

  uint32_t value_slots() const { return uint32_t(free_values_.slots); }
  uint32_t index_slots() const { return uint32_t(index_owner_.size()); }
  // The budget's bytes: the device tables and the host's records of a full pool.
  size_t bytes() const { return bytes_; }
  size_t value_brick_bytes() const { return vbytes_; }
  uint32_t cells() const { return cells_; }
  int segment_shift() const { return segment_shift_; }
  // Words of values per texel of the segments' views: 1 or 2 (one segment), or 4.
  uint32_t texel_words() const { return texel_words_; }
  const ForestMeta& meta() const { return meta_; }

  bool resident(NodeKey k) const;
  int32_t value_slot(NodeKey k) const;
  size_t num_resident() const { return slot_of_.size(); }
  // Whether a walk can meet a child that is not resident (some resident Indexbrick has a missing
  // child), and whether a walk can end in a cell larger than a voxel (that, or a tree with
  // collapsed cells inside the volume, or a stand-in). Neither: the frame needs no requests and
  // no runs, and the renderer specialises them away (lavapipe runs all code of the march loop
  // for every lane).
  bool can_miss() const { return missing_ > 0; }
  bool has_coarse_cells() const { return missing_ > 0 || coarse_trees_ > 0; }
  // Whether a resident brick has voxel-sized cells (one of the finest level): if none does, a
  // walk ends in a cell larger than a voxel wherever it ends.
  bool has_voxel_cells() const { return level_bricks_.back() > 0; }
  // The finest level with a resident brick: no walk ends in a cell narrower than that level's
  // (tree_size / N^(level + 1) voxels), so blocks of that width each lie in one final cell.
  int finest_level() const;
  // A tree whose every cell inside the volume, at every level above the voxels, has a child
  // brick: its levels' brick counts are the counts of those cells.
  static bool every_cell_refined(const TreeInfo& t, const ForestMeta& m);
  // Of the samples of rays through the volume, the share that runs could take, estimated by
  // volume: the voxels inside the volume of every coarse final cell (collapsed, or of a leaf
  // above the finest level) of a resident node, each cell weighted by the part of it a shaded run
  // covers, (s - 3) / s for a cell s voxels wide. A scan of the pool; where a walk can miss, the
  // missing bricks' cells are not counted (their nodes' origins may not be known).
  double run_fraction() const;
  // Changes with every commit, eviction and replaced root.
  uint64_t generation() const { return generation_; }
  // The block table (host/block_table.cpp, RENDERING.md "Block table"): per N-aligned block of
  // the volume, where every walk into it ends without LOD, so that the shader reads that instead
  // of walking; in a pool that can miss, also per block the child entry its walks find missing
  // (what they would ask for). Allowed an eighth of the budget on top of it (a 64th of float32
  // values at N 4; at least kBlockTableFloor, 16 MiB) and one texel view.
  size_t block_table_entries() const;
  bool block_table_fits() const;
  // The bytes the tables may take together (table_share); the floor 0 restores kBlockTableFloor.
  size_t table_share() const;
  void set_table_floor(size_t bytes) { table_floor_ = bytes; }
  // Rewrites the table if the pool changed since (between frames); throws where !fits.
  void update_block_table();
  // The table, or 16 bytes before the first update (every pipeline binds it).
  const Buffer& block_table() const { return block_table_; }
  // The same records four to a 16-byte texel: per block its own and those of the next blocks
  // on +x, +y and +x+y (the block itself beyond the grid's last), so that a sample's eight
  // records are two fetches, not eight (bricktree.comp table_blocks). Written with the table
  // where the four times larger copy fits the table's share as well (20 bytes a block, and the
  // skip byte); else the shader reads the table.
  bool block_quads_fit() const;
  const Buffer& block_quads() const { return block_quads_; }
  // Its companion for skipping in DVR and isosurfaces, after update_culling(): per block, 1 +
  // the level of the coarsest skippable brick on the path of the walks into it, or 0 (what
  // skip_box's walk finds without LOD: a skip box is that brick's box). Any pool state; within
  // skip_blocks_fit(): a byte a block, in the block table's bytes or beside the coarse table in
  // the same share. Where the block table is current, also one-block boxes for the other
  // blocks whose own values and far neighbours' pass the test, merged into boxes of N^3 blocks
  // and coarser where whole groups pass (skip_block_boxes; not from the coarse table); there,
  // with `exact_values` (a built forest: no stand-in trees) in a lossless forest without a cut,
  // BT_SKIP_APRON on the boxes whose corners may reach one voxel past their far faces
  // (skip_aprons.h).
  bool skip_blocks_fit() const;
  // The LOD cut (host/lod_cut.cpp, RENDERING.md "LOD cut"): where the walks of a frame with
  // these parameters stop for LOD, decided per resident brick. None: no walk stops (the frame
  // without LOD is the same image); Cut: every decision is sure, and the block table and skip
  // blocks are written with it until the next set_lod (the frame reads them without LOD);
  // Unsure: some brick's projection is too close to lod_pixels to tell (the frame walks with LOD).
  // nullptr: no LOD. Before the tables of every frame.
  enum class LodCut { None, Cut, Unsure };
  LodCut set_lod(const gpu::FrameParams* fp);
  // Whether the cut in force stops the walks before the brick in this value slot.
  bool lod_stops(int32_t value_slot) const;
  void update_skip_blocks(bool exact_values);
  const Buffer& skip_blocks() const { return skip_blocks_; }
  // log2 of the skip blocks' width in voxels, as last written: N where the block table is
  // current, else the finest resident bricks' width.
  uint32_t skip_shift() const { return skip_shift_; }
  // The coarse table (host/coarse_table.cpp, RENDERING.md "Coarse table"): the block table's
  // records two levels at a time, for pools whose block table does not fit its share. Per
  // N^2-aligned block (a brick one level above the voxel bricks), 16 bytes: that brick's value
  // and index slots where the walks reach it, else the one cell they all end in (value index,
  // log2 of its size, the child entry they find missing); the shader finds a block's record
  // from its brick's child table. Within the same share of the budget as the block table, a
  // 16th of its entries at N 4 (a 256th at N 8); needs depth >= 2. With a LOD cut it also holds
  // a mask of the cells the cut stops per brick it names (`cut`: room for those).
  size_t coarse_table_entries() const;
  bool coarse_table_fits(bool cut = false) const;
  void update_coarse_table();  // if the pool changed since; throws where !coarse_table_fits()
  const Buffer& coarse_table() const { return coarse_table_; }
  // Slots for a node about to be loaded: a value slot, and an index slot if `inner`. False when
  // none is free; evict first. The slot is not visible to the shader until commit().
  // reserve_index: an index slot alone, for a node reserved without one; false if none is free.
  bool reserve(bool inner, int32_t& value_slot, int32_t& index_slot);
  bool reserve_index(int32_t& index_slot);
  void release(int32_t value_slot, int32_t index_slot);  // a reservation that will not commit
  // Where a loader writes a reserved slot's values: the slot itself, or its staging ring slot.
  std::byte* value_ptr(int32_t value_slot);
  // Staging only: a reservation needs a free ring slot too; false when all are in flight.
  bool can_stage() const { return !staging_ || !free_ring_.empty(); }
  bool staging() const { return staging_; }
  // Writes a committed or reserved slot's values now (preloading, tests), staged if need be.
  void write_values(int32_t value_slot, const std::byte* values);
  // Staging: copies every committed ring slot into its pool slot and frees the ring slots;
  // called before each frame. No-op without staging.
  void flush_uploads();
  struct Link {
    NodeKey parent;
    int cell = 0;
  };
  // Publishes a loaded node (its values already in its slot) between frames, linking it below
  // its parent (given, or found among the resident nodes) and above its resident children.
  void commit(NodeKey k, const NodeData& d, int32_t value_slot, int32_t index_slot, const Link* parent = nullptr);
  // A live forest's tree built at last (Forest::live): its stand-in root, which has no resident
  // children, becomes the built root `d` with `values`, in the same value slot, between frames.
  void replace_root(const TreeInfo& built, const NodeData& d, const std::byte* values);
  // Unlinks and frees a node; its resident descendants stay in the pool, unreachable.
  void evict(NodeKey k);
  // Resident non-root nodes with no resident child and not used by the last `frame`, least
  // recently used first, at most `max`.
  std::vector<NodeKey> eviction_candidates(uint32_t frame, size_t max, bool inner_only) const;
  bool has_resident_children(NodeKey k) const;

  // The children the last frame asked for, sorted by (tree, brick), with their parent.
  struct Request {
    NodeKey key;
    NodeKey parent;
    int cell = 0;
  };
  std::vector<Request> requests() const;
  // Every child of a resident node of `tree` that is not resident itself.
  std::vector<Request> missing_children(int tree) const;
  void clear_requests();
  // Voxel origin and edge (voxels) of a requested node, and its level, from its parent.
  bool region(const Request& q, Dims& org, int64_t& span) const;
  int level(const Request& q) const;

  // The skip table for this scene's mode: bits (DVR: transparent under the TF; isosurface: on
  // one side of the iso-value), or for MIP each slot's bound (SkipTest::skip's hi + widen).
  void update_culling(const TransferFunction& tf, RenderMode mode = RenderMode::Dvr, float iso = 0);
  // The adaptive step's class of each value slot (step_class.h; bricktree.comp step_log), a
  // byte each: recomputed when the TF, the tolerance or the step change, and set for each brick
  // as it arrives. Only frames with the option read it.
  void update_steps(const TransferFunction& tf, float tolerance, float step);
  const Buffer& steps() const { return steps_; }
  uint8_t step_class_of(int32_t slot) const { return static_cast<const uint8_t*>(steps_.data())[slot]; }
  // The skip table's two bits of a value slot (DVR and isosurface; brick_pool.cpp set_cull_bit).
  bool skippable(int32_t slot) const;
  bool sealed(int32_t slot) const;
  // Frames are numbered from 1; the shader stamps every brick a walk enters with the number of
  // the frame, and a commit stamps the new brick with the current one.
  uint32_t frame() const { return frame_; }
  void set_frame(uint32_t f) { frame_ = f; }
  // Stamping costs the shader a store per walk, so frames stamp only once the streamer needs to
  // evict; evictions then go by the stamps of the last frame that stamped.
  bool marking() const { return marking_; }
  void set_marking(bool on) { marking_ = on; }
  uint32_t last_marked_frame() const { return last_marked_; }
  void note_marked(uint32_t f) { last_marked_ = f; }

  // Buffers the shader binds.
  const std::vector<Buffer>& segments() const { return segments_; }
  const Buffer& trees() const { return trees_; }
  // Sort-last rendering: the trees whose samples this process renders (tree records' z); empty:
  // all. Between frames.
  void set_owned(const std::vector<bool>& owned);
  bool owns_all() const {
    return std::all_of(owned_.begin(), owned_.end(), [](uint32_t o) { return o != 0; });
  }
  const std::vector<Buffer>& children() const { return children_; }
  int child_shift() const { return child_shift_; }
  const Buffer& cull() const { return cull_mode_ == RenderMode::Mip ? mip_bound_ : cull_; }
  const Buffer& used() const { return used_; }
  const Buffer& requests_buffer() const { return requests_; }

 private:
  // What the host keeps of a resident node, per value slot (40 bytes). Its child ids are in
  // its index slot's child table (link_children), not copied here.
  static constexpr uint64_t kNoKey = ~uint64_t(0);
  struct Slot {
    uint64_t key = kNoKey;  // packed NodeKey; kNoKey: slot not in use
    int32_t index_slot = -1;
    int32_t parent = -1;  // the parent's value slot, while the parent is resident and linked
    float range[2] = {0, 0};
    int32_t org[3] = {0, 0, 0};           // voxel origin; known once the parent is
    uint32_t cell : 12 = 0;               // in the parent (N^3 <= 4096)
    uint32_t level : 5 = 0;               // depth <= 24
    uint32_t resident_children : 13 = 0;  // up to N^3
  };
  static_assert(sizeof(Slot) == 40, "brick_pool.cpp's kHostBytesPerValueSlot counts a 40-byte Slot");
  void set_child_org(Slot& child, const Slot& parent, int cell) const;
  void link_children(NodeKey k, int32_t value_slot, const std::vector<int32_t>& children);
  void set_cull_bit(int32_t slot, const float range[2]);
  void skip_block_boxes(uint8_t* skip, const int64_t g[3]);  // block_table.cpp
  void seal_after_commit(int32_t slot);
  int32_t* child_entries(int32_t index_slot);
  const int32_t* child_entries(int32_t index_slot) const;
  int32_t child_id(int32_t index_slot, int cell) const;  // -1: collapsed

  Context& ctx_;
  ForestMeta meta_;
  std::vector<TreeInfo> trees_info_;
  bool staging_ = false;
  Buffer ring_;
  std::vector<int32_t> free_ring_;
  std::unordered_map<int32_t, int32_t> ring_of_;     // value slot -> ring slot, until flushed
  std::vector<std::pair<int32_t, int32_t>> copies_;  // (ring slot, value slot) committed
  uint32_t cells_ = 0;
  size_t vbytes_ = 0, bytes_ = 0, table_floor_ = 0;
  int segment_shift_ = 0;
  uint32_t texel_words_ = 4;
  size_t missing_ = 0;  // child entries of resident nodes that are missing
  void uncount_missing(int32_t index_slot);
  uint64_t generation_ = 0;
  size_t coarse_trees_ = 0;           // trees not every_cell_refined
  std::vector<size_t> level_bricks_;  // resident bricks per level (the last: voxel-sized cells)
  std::vector<Buffer> segments_;
  std::unique_ptr<PoolPrefault> prefault_;  // on segments_: declared after them, stopped first
  Buffer trees_, cull_, mip_bound_, used_, requests_;
  Buffer block_table_, block_quads_, skip_blocks_, coarse_table_;
  uint64_t coarse_table_generation_ = ~uint64_t(0), coarse_table_cut_ = 0;
  uint64_t block_table_generation_ = ~uint64_t(0), skip_blocks_generation_ = ~uint64_t(0);
  uint64_t cull_version_ = 0, skip_blocks_cull_version_ = ~uint64_t(0);  // update_culling's recomputations
  // The LOD cut (lod_cut.cpp): per value slot whether the walks stop before it; while active,
  // walk_resident and the tables follow it, and the tables are keyed by table_cut_key().
  std::vector<uint8_t> lod_stop_, lod_scratch_;
  bool cut_active_ = false;
  uint64_t cut_version_ = 0;
  uint64_t table_cut_key() const { return cut_active_ ? cut_version_ + 1 : 0; }
  uint64_t block_table_cut_ = 0, skip_blocks_cut_ = 0;
  bool skip_blocks_aprons_ = false;
  uint32_t skip_shift_ = 0;
  std::vector<float> own_range_;  // per value slot: a voxel brick's own min, max (skip_block_boxes)
  uint64_t own_range_generation_ = ~uint64_t(0), own_range_cut_ = 0;
  // Calls f(node's value slot, index slot, voxel origin, level) for every resident node reachable
  // from the roots, parents first; f returns whether to go on below the node.
  template <class F>
  void walk_resident(F&& f) const;
  std::vector<uint32_t> owned_;   // per tree, 1: its samples are this process's (set_owned)
  std::vector<Buffer> children_;  // the child table in segments of 2^child_shift_ entries
  int child_shift_ = 0;
  // Free slots: those released (reused first, last released first), then those never used in
  // ascending order. A large pool's slots are never all listed: its first frame should not
  // wait for (nor its memory hold) a list of millions of slots it may never fill.
  struct FreeSlots {
    size_t slots = 0, next = 0;  // next: the first slot never handed out
    std::vector<int32_t> released;
    bool empty() const { return released.empty() && next == slots; }
    int32_t take();
  };
  std::vector<int32_t> index_owner_;  // value slot of the node owning it; -1 free, -2 reserved
  FreeSlots free_values_, free_index_;
  std::vector<Slot> slots_;                        // up to the highest value slot handed out
  std::unordered_map<uint64_t, int32_t> slot_of_;  // packed key -> value slot, resident nodes
  std::optional<TransferFunction> cull_tf_;
  std::unique_ptr<TfCulling> cull_tf_test_;  // on cull_tf_
  Buffer steps_;
  std::optional<TransferFunction> steps_tf_;
  std::unique_ptr<TfOpacityBound> steps_bound_;  // on steps_tf_; null until update_steps
  float steps_tolerance_ = 0, steps_h_ = 0;
  void set_step_class(int32_t slot, const float range[2]);
  SkipTest cull_test_;
  RenderMode cull_mode_ = RenderMode::Dvr;
  float cull_iso_ = 0;
  bool cull_set_ = false;
  uint32_t frame_ = 1, last_marked_ = 0;
  bool marking_ = false;
};

}  // namespace bt::vk
