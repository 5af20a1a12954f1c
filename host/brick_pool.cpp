// SPDX-License-Identifier: Apache-2.0
#include "brick_pool.h"

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstring>

#include "errors.h"
#include "gpu_layout.h"
#include "tf_culling.h"

namespace bt::vk {

namespace {
constexpr int32_t kFreeSlot = -1, kReservedSlot = -2;  // index_owner_ entries

constexpr size_t round16(size_t b) { return (b + 15) / 16 * 16; }

// fill < 0: left as allocated, and the pages untouched until written: a table whose entries are
// written before any frame can read them (a slot's are when it commits).
Buffer make_buffer(const Context& ctx, size_t bytes, int fill, Buffer::Usage usage = Buffer::Usage::Storage) {
  Buffer b(ctx, std::max<size_t>(bytes, 16), Buffer::Memory::Mapped, usage);
  if (fill >= 0) std::memset(b.data(), fill, b.size());
  return b;
}

// What the host keeps per value slot in use: its Slot record, its entry in the key -> slot map
// (a libstdc++ node of 32 bytes and about a bucket pointer) and, with a block table, its own
// range (two floats). Counted in the budget, so that a full pool stays within it: at N = 4 and
// uint8 the bookkeeping is larger than the values.
constexpr double kHostBytesPerValueSlot = 40.0 + 48.0 + 8.0;
constexpr double kHostBytesPerIndexSlot = 4.0;  // its owner

// Value memory faulted in beyond the slots handed out (PoolPrefault): as much as one frame may
// schedule by default at N = 4 (262144 bricks of at most 256 bytes, Streamer::schedule), and only
// a small part of a large pool.
constexpr size_t kPrefaultAhead = size_t(64) << 20;

// Bytes per value slot and per index slot across all the pool's tables and the host's records,
// and the index slots a value slot gets: inner nodes are a small share of a forest but a large
// one of a coarse, partly loaded view, so four times the forest's own share, at most one per
// value slot.
size_t host_bytes(size_t value_slots, size_t index_slots) {
  return size_t(double(value_slots) * kHostBytesPerValueSlot + double(index_slots) * kHostBytesPerIndexSlot);
}

struct SlotCosts {
  double per_value, per_index, index_share;
  explicit SlotCosts(const ForestMeta& m) {
    const double cells = double(m.brick_size) * m.brick_size * m.brick_size;
    per_value = cells * double(dtype_size(m.dtype)) + 9.0 + 2.0 / 8.0 + kHostBytesPerValueSlot;
    per_index = cells * (8.0 + 1.0 / 8.0) + kHostBytesPerIndexSlot;
    index_share = std::min(1.0, 4.0 * double(m.num_index_bricks) / double(std::max<size_t>(m.num_value_bricks, 1)));
  }
};
}  // namespace

size_t BrickPool::default_budget(const Context& ctx, const Forest& f) {
  const ForestMeta& m = f.meta();
  const double ram = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGESIZE)) / 4.0;
  const SlotCosts c(m);
  const double vbytes = double(m.brick_size) * m.brick_size * m.brick_size * double(dtype_size(m.dtype));
  // One view of 8-byte texels: the shader then reads two words per value fetch, not four (5-6%
  // faster frames on lavapipe, RENDERING.md), at half the values of a 16-byte view.
  const double view_slots = std::floor(double(ctx.max_texel_view_bytes(8)) / vbytes);
  const double fixed = 16.0 * double(m.num_trees());
  double budget = std::min(ram, fixed + view_slots * (c.per_value + c.index_share * c.per_index));
  // A budget that holds the whole forest takes all of it (the constructor), values beyond the
  // view included: stay just below.
  const double whole = fixed + c.per_value * double(m.num_value_bricks) + c.per_index * double(m.num_index_bricks);
  if (double(m.num_value_bricks) > view_slots) budget = std::min(budget, whole - 1.0);
  return size_t(budget);
}

int BrickPool::finest_level() const {
  for (size_t l = level_bricks_.size(); l-- > 1;)
    if (level_bricks_[l] > 0) return int(l);
  return 0;
}

BrickPool::BrickPool(Context& ctx, const Forest& f, size_t budget, size_t segment_bytes, bool staging, size_t child_segment_bytes,
                     uint32_t texel_words)
    : ctx_(ctx), meta_(f.meta()), staging_(staging), level_bricks_(std::max<size_t>(meta_.depth, 1), 0) {
  for (int t = 0; t < f.num_trees(); ++t) {
    trees_info_.push_back(f.tree(t));
    coarse_trees_ += every_cell_refined(trees_info_.back(), meta_) ? 0 : 1;
  }
  const uint32_t n = meta_.brick_size;
  cells_ = n * n * n;
  vbytes_ = size_t(cells_) * dtype_size(meta_.dtype);
  const size_t ntrees = size_t(meta_.num_trees());
  const size_t all_v = meta_.num_value_bricks, all_i = meta_.num_index_bricks;
  const SlotCosts costs(meta_);
  const double per_v = costs.per_value, per_i = costs.per_index, r = costs.index_share;
  const double fixed = 16.0 * double(ntrees);
  size_t sv = all_v, si = all_i;
  if (budget > 0 && double(budget) < fixed + per_v * double(all_v) + per_i * double(all_i)) {
    sv = size_t(std::max(0.0, (double(budget) - fixed) / (per_v + r * per_i)));
    si = std::min(all_i, size_t(double(sv) * r + 0.999));
    const size_t inner_roots = meta_.depth > 1 ? ntrees : 0;
    si = std::max(si, std::min(all_i, inner_roots));
    if (sv < ntrees || double(budget) < fixed + per_v * double(ntrees) + per_i * double(inner_roots))
      throw Error("brick pool: a budget of " + std::to_string(budget) + " bytes cannot hold the " + std::to_string(ntrees) +
                  " root bricks of " + f.dir() + " (they need " +
                  std::to_string(size_t(fixed + per_v * double(ntrees) + per_i * double(inner_roots)) + 1) + " bytes)");
  }
  // Buffer sizes round up (bit arrays to words, 16-byte minimums): trim to the budget exactly.
  // The staging ring: enough bricks for a few frames of loads, counted in the budget.
  const auto ring_slots = [&](size_t v) { return staging ? std::min<size_t>(v, std::max<size_t>(64, (8u << 20) / vbytes_)) : 0; };
  const auto exact = [&](size_t v, size_t i) {
    const auto at_least = [](size_t b) { return std::max<size_t>(b, 16); };
    return round16(v * vbytes_) + ring_slots(v) * vbytes_ + at_least(ntrees * 16) + at_least(i * cells_ * 8) +
           at_least((2 * v + 31) / 32 * 4) + 2 * at_least(v * 4) + at_least((i * cells_ + 31) / 32 * 4) + host_bytes(v, i);
  };
  while (budget > 0 && sv > ntrees && exact(sv, si) > budget) {
    --sv;
    if (si > sv) si = sv;
  }
  const VkPhysicalDeviceLimits& lim = ctx.properties().limits;
  // Segments are uniform texel buffers of 16-byte texels (four words of values, two child
  // entries), never bound as storage buffers: as large as a view may be and an allocation may
  // be (2 GiB on lavapipe, against 128 MiB as storage buffers). The default budget fits one
  // segment (default_budget), so the shader's pick among segments (a fetch from each on
  // lavapipe) is not paid unless a user asks for a larger pool.
  const size_t device_seg = ctx.max_texel_view_bytes(16);
  const size_t limit = segment_bytes ? segment_bytes : device_seg;
  segment_shift_ = 2;  // at least one texel
  while ((size_t(4) << (segment_shift_ + 1)) <= limit) ++segment_shift_;
  const size_t seg = size_t(4) << segment_shift_;
  // Device limits cap the pool whatever the budget: BT_POOL_SEGMENTS value segments and
  // BT_CHILD_SEGMENTS child-table segments, each one texel-buffer view.
  sv = std::min(sv, BT_POOL_SEGMENTS * (seg / vbytes_));
  // The stamps the shader writes (a word per value slot) and the request bits (a bit per child
  // entry) are storage buffers: one binding each.
  sv = std::min(sv, size_t(lim.maxStorageBufferRange) / 4);
  // The shader addresses a value by one signed 32-bit index, slot * N^3 + cell (bricktree.comp
  // pool_value, and block records' bases): 2^31 values at most, which only a budget well above
  // the default reaches (8 segments of N >= 8 bricks; the default fits one segment).
  sv = std::min(sv, (size_t(1) << 31) / cells_);
  const size_t child_limit = child_segment_bytes ? child_segment_bytes : device_seg;
  child_shift_ = 0;  // log2 of the ivec2 entries per child segment, at least one index slot
  while ((size_t(8) << (child_shift_ + 1)) <= child_limit || (size_t(1) << child_shift_) < cells_) ++child_shift_;
  const size_t child_seg_entries = size_t(1) << child_shift_;
  const size_t si_device =
      std::min(BT_CHILD_SEGMENTS * (child_seg_entries / cells_), size_t(lim.maxStorageBufferRange) * 8 / cells_);
  if (si > si_device) {
    // With fewer index slots, fewer value slots are useful (the same share as above), and the
    // budget is not spent on slots that cannot fill.
    si = si_device;
    if (r > 0) sv = std::min(sv, std::max(ntrees, size_t(double(si) / r)));
  }
  if (sv < ntrees) throw Error("brick pool: the device cannot hold the " + std::to_string(ntrees) + " root bricks of " + f.dir());
  const size_t vals = sv * vbytes_;
  // Values that fit one view of 4-byte texels are read as such, one word per fetch (12% faster
  // frames than 8-byte texels once the bricktree shader stopped walking complete pools, session
  // 17); those that fit one view of 8-byte texels two words per fetch instead of four (3-8%
  // faster, RENDERING.md). Forced segment sizes keep 16-byte texels; tests force each width.
  texel_words_ = texel_words                           ? texel_words
                 : segment_bytes                       ? 4
                 : vals <= ctx.max_texel_view_bytes(4) ? 1
                 : vals <= ctx.max_texel_view_bytes(8) ? 2
                                                       : 4;
  if (texel_words_ != 4 && (segment_bytes || vals > ctx.max_texel_view_bytes(4 * texel_words_)))
    throw Error("brick pool: values of " + std::to_string(vals) + " bytes do not fit one view of " +
                std::to_string(4 * texel_words_) + "-byte texels");
  for (size_t at = 0; at < std::max<size_t>(vals, 1); at += seg) {
    const size_t bytes = round16(std::min(seg, vals - at));  // whole texels
    if (staging) segments_.emplace_back(ctx, bytes, Buffer::Memory::DeviceLocal, Buffer::Usage::Texel);
    else segments_.push_back(make_buffer(ctx, bytes, -1, Buffer::Usage::Texel));
  }
  if (!staging) {
    std::vector<std::pair<std::byte*, size_t>> regions;
    for (Buffer& b : segments_) regions.emplace_back(static_cast<std::byte*>(b.data()), b.size());
    prefault_ = std::make_unique<PoolPrefault>(std::move(regions), kPrefaultAhead);
    prefault_->advance(0);
  }
  if (staging) {
    const size_t r = ring_slots(sv);
    ring_ = make_buffer(ctx, r * vbytes_, -1);
    for (size_t i = r; i-- > 0;) free_ring_.push_back(int32_t(i));
  }
  trees_ = make_buffer(ctx, ntrees * sizeof(gpu::TreeRecord), 0);
  owned_.assign(ntrees, 1u);
  const size_t entries = std::max<size_t>(si, 1) * cells_;
  // An index slot's child entries, a value slot's bounds and stamp are all written at commit;
  // the shader reaches a slot only through a committed reference. The cull bits are shared
  // between slots in words, so they start cleared.
  for (size_t at = 0; at < entries; at += child_seg_entries)
    children_.push_back(make_buffer(ctx, round16(std::min(child_seg_entries, entries - at) * 8), -1, Buffer::Usage::Texel));
  cull_ = make_buffer(ctx, (2 * sv + 31) / 32 * 4, 0);  // two bits a slot (set_cull_bit)
  mip_bound_ = make_buffer(ctx, sv * 4, -1, Buffer::Usage::Texel);
  steps_ = make_buffer(ctx, (sv + 3) / 4 * 4, 0, Buffer::Usage::Texel);
  used_ = make_buffer(ctx, sv * 4, -1);
  requests_ = make_buffer(ctx, (si * cells_ + 31) / 32 * 4, 0);
  block_table_ = make_buffer(ctx, 16, 0, Buffer::Usage::Texel);
  block_quads_ = make_buffer(ctx, 16, 0, Buffer::Usage::Texel);
  skip_blocks_ = make_buffer(ctx, 16, 0, Buffer::Usage::Texel);
  coarse_table_ = make_buffer(ctx, 16, 0, Buffer::Usage::Texel);
  bytes_ = round16(vals) + (staging ? ring_.size() : 0) + trees_.size() + cull_.size() + mip_bound_.size() + steps_.size() +
           used_.size() + requests_.size() + host_bytes(sv, si);
  for (const Buffer& b : children_) bytes_ += b.size();
  index_owner_.assign(si, kFreeSlot);
  free_values_.slots = sv;
  free_index_.slots = si;
}

int32_t BrickPool::FreeSlots::take() {
  if (released.empty()) return int32_t(next++);
  const int32_t s = released.back();
  released.pop_back();
  return s;
}

bool BrickPool::reserve(bool inner, int32_t& value_slot, int32_t& index_slot) {
  value_slot = index_slot = -1;
  if (free_values_.empty() || (inner && free_index_.empty()) || !can_stage()) return false;
  value_slot = free_values_.take();
  if (size_t(value_slot) >= slots_.size()) {
    slots_.resize(free_values_.next);  // grows with the high-water mark
    if (prefault_) prefault_->advance(free_values_.next * vbytes_);
  }
  if (staging_) {
    ring_of_[value_slot] = free_ring_.back();
    free_ring_.pop_back();
  }
  if (inner) {
    index_slot = free_index_.take();
    index_owner_[size_t(index_slot)] = kReservedSlot;
  }
  return true;
}

bool BrickPool::reserve_index(int32_t& index_slot) {
  index_slot = -1;
  if (free_index_.empty()) return false;
  index_slot = free_index_.take();
  index_owner_[size_t(index_slot)] = kReservedSlot;
  return true;
}

void BrickPool::release(int32_t value_slot, int32_t index_slot) {
  if (auto r = ring_of_.find(value_slot); value_slot >= 0 && r != ring_of_.end()) {
    free_ring_.push_back(r->second);
    std::erase_if(copies_, [&](const auto& c) { return c.second == value_slot; });
    ring_of_.erase(r);
  }
  if (value_slot >= 0) {
    free_values_.released.push_back(value_slot);
  }
  if (index_slot >= 0) {
    index_owner_[size_t(index_slot)] = kFreeSlot;
    free_index_.released.push_back(index_slot);
  }
}

std::byte* BrickPool::value_ptr(int32_t slot) {
  if (staging_) return static_cast<std::byte*>(ring_.data()) + size_t(ring_of_.at(slot)) * vbytes_;
  const size_t at = size_t(slot) * vbytes_, seg = size_t(4) << segment_shift_;
  // Bricks never straddle segments: a segment is 2^k words, a brick 2^j bytes.
  return static_cast<std::byte*>(segments_.at(at / seg).data()) + at % seg;
}

void BrickPool::write_values(int32_t slot, const std::byte* values) {
  if (!staging_) {
    std::memcpy(value_ptr(slot), values, vbytes_);
    return;
  }
  if (!ring_of_.count(slot)) {
    if (free_ring_.empty()) flush_uploads();
    if (free_ring_.empty()) throw Error("brick pool: the staging ring is full");
    ring_of_[slot] = free_ring_.back();
    free_ring_.pop_back();
    copies_.emplace_back(ring_of_[slot], slot);  // a committed slot: copied at the next flush
  }
  std::memcpy(value_ptr(slot), values, vbytes_);
}

void BrickPool::flush_uploads() {
  if (copies_.empty()) return;
  const size_t seg = size_t(4) << segment_shift_;
  std::vector<std::vector<VkBufferCopy>> per_segment(segments_.size());
  // Consecutive ring slots to consecutive pool slots (the usual case) become one region.
  std::sort(copies_.begin(), copies_.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  for (const auto& [ring, slot] : copies_) {
    const size_t at = size_t(slot) * vbytes_;
    auto& regions = per_segment[at / seg];
    VkBufferCopy* last = regions.empty() ? nullptr : &regions.back();
    if (last && last->srcOffset + last->size == size_t(ring) * vbytes_ && last->dstOffset + last->size == at % seg)
      last->size += vbytes_;
    else regions.push_back(VkBufferCopy{size_t(ring) * vbytes_, at % seg, vbytes_});
  }
  ctx_.run_once([&](VkCommandBuffer cb) {
    for (size_t s = 0; s < per_segment.size(); ++s)
      if (!per_segment[s].empty())
        vkCmdCopyBuffer(cb, ring_.handle(), segments_[s].handle(), uint32_t(per_segment[s].size()), per_segment[s].data());
    // The copies before any later dispatch's reads.
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
    vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0, nullptr, 0,
                         nullptr);
  });
  for (const auto& [ring, slot] : copies_) {
    free_ring_.push_back(ring);
    ring_of_.erase(slot);
  }
  copies_.clear();
}

int32_t* BrickPool::child_entries(int32_t index_slot) {
  // Index slots never straddle segments: a segment holds 2^k entries, an index slot 2^j.
  const size_t at = size_t(index_slot) * cells_;
  return static_cast<int32_t*>(children_.at(at >> child_shift_).data()) + (at & ((size_t(1) << child_shift_) - 1)) * 2;
}
const int32_t* BrickPool::child_entries(int32_t index_slot) const {
  return const_cast<BrickPool*>(this)->child_entries(index_slot);
}

int32_t BrickPool::child_id(int32_t index_slot, int cell) const {
  const int32_t* e = child_entries(index_slot) + 2 * cell;
  if (e[0] >= 0) return int32_t(uint32_t(slots_[size_t(e[0])].key));
  return e[0] == kChildMissing ? e[1] : -1;
}

// Two bits a slot, (slot & 15) * 2 in word slot >> 4: skippable (DVR: transparent; isosurface:
// on one side), and "sealed": neither the brick nor any resident brick below it is skippable, so
// a skip walk that reaches it cannot skip there or below (bricktree.comp skip_box). A sealed bit
// may be 0 where it could be 1 (the walk then only goes on as it did without it), never the
// reverse: a commit seals a brick without resident children that is not skippable and unseals
// its ancestors if it is not sealed; an eviction leaves them (what stays below is still sealed);
// update_culling recomputes all. Not for MIP, whose test depends on the ray.
void BrickPool::set_cull_bit(int32_t slot, const float range[2]) {
  uint32_t* bits = static_cast<uint32_t*>(cull_.data());
  const uint32_t skip = 1u << (2 * (uint32_t(slot) & 15)), sealed = skip << 1;
  uint32_t& w = bits[slot >> 4];
  w &= ~(skip | sealed);
  if (cull_set_ && cull_test_.mode != RenderMode::Mip) w |= cull_test_.skip(range[0], range[1]) ? skip : sealed;
  static_cast<float*>(mip_bound_.data())[slot] = range[1] + SkipTest::widen(range[0], range[1]);
  if (steps_bound_) set_step_class(slot, range);
}

void BrickPool::set_step_class(int32_t slot, const float range[2]) {
  static_cast<uint8_t*>(steps_.data())[slot] =
      uint8_t(step_class(steps_bound_->max_opacity(range[0], range[1]), steps_h_, steps_tolerance_));
}

void BrickPool::update_steps(const TransferFunction& tf, float tolerance, float step) {
  const bool same_tf = steps_tf_ && steps_tf_->table == tf.table && steps_tf_->lo == tf.lo && steps_tf_->hi == tf.hi;
  if (steps_bound_ && same_tf && steps_tolerance_ == tolerance && steps_h_ == step) return;
  if (!same_tf) {
    steps_tf_ = tf;
    steps_bound_ = std::make_unique<TfOpacityBound>(*steps_tf_);
  }
  steps_tolerance_ = tolerance;
  steps_h_ = step;
  for (size_t v = 0; v < slots_.size(); ++v)
    if (slots_[v].key != kNoKey) set_step_class(int32_t(v), slots_[v].range);
}

bool BrickPool::sealed(int32_t slot) const {
  return (static_cast<const uint32_t*>(cull_.data())[slot >> 4] >> (2 * (uint32_t(slot) & 15) + 1) & 1u) != 0;
}

bool BrickPool::skippable(int32_t slot) const {
  return (static_cast<const uint32_t*>(cull_.data())[slot >> 4] >> (2 * (uint32_t(slot) & 15)) & 1u) != 0;
}

// After a commit: a brick with resident children (linked at its commit: tests) is left
// unsealed, and an unsealed brick unseals its ancestors.
void BrickPool::seal_after_commit(int32_t slot) {
  uint32_t* bits = static_cast<uint32_t*>(cull_.data());
  const auto unseal = [&](int32_t s) { bits[s >> 4] &= ~(2u << (2 * (uint32_t(s) & 15))); };
  if (slots_[size_t(slot)].resident_children > 0) unseal(slot);
  if (sealed(slot)) return;
  for (int32_t p = slots_[size_t(slot)].parent; p >= 0 && sealed(p); p = slots_[size_t(p)].parent) unseal(p);
}

void BrickPool::set_child_org(Slot& child, const Slot& parent, int cell) const {
  const int64_t cs = meta_.tree_size >> (uint32_t(std::countr_zero(meta_.brick_size)) * uint32_t(parent.level + 1));
  const uint32_t n = meta_.brick_size, c = uint32_t(cell);
  child.org[0] = int32_t(parent.org[0] + int64_t(c % n) * cs);
  child.org[1] = int32_t(parent.org[1] + int64_t(c / n % n) * cs);
  child.org[2] = int32_t(parent.org[2] + int64_t(c / (n * n)) * cs);
}

bool BrickPool::resident(NodeKey k) const { return slot_of_.count(k.packed()) != 0; }

int32_t BrickPool::value_slot(NodeKey k) const {
  auto it = slot_of_.find(k.packed());
  if (it == slot_of_.end())
    throw Error("brick pool: brick " + std::to_string(k.brick) + " of tree " + std::to_string(k.tree) + " is not resident");
  return it->second;
}

void BrickPool::commit(NodeKey k, const NodeData& d, int32_t vs, int32_t is, const Link* link) {
  if (slot_of_.count(k.packed())) throw Error("brick pool: brick " + std::to_string(k.brick) + " committed twice");
  ++generation_;
  if ((is >= 0) != !d.children.empty()) throw Error("brick pool: index slot does not match the node");
  if (d.level > int(format::kMaxDepth)) throw Error("brick pool: level out of range");
  Slot& node = slots_.at(size_t(vs));
  node = Slot{};  // not in use until its child entries are written (link_children)
  int32_t parent = -1;
  int cell = 0;
  if (k.brick == 0) {
    const Dims& o = trees_info_.at(size_t(k.tree)).origin;
    for (int a = 0; a < 3; ++a) node.org[a] = int32_t(o[a]);
  } else if (link) {
    if (auto p = slot_of_.find(link->parent.packed()); p != slot_of_.end()) parent = p->second, cell = link->cell;
  } else {
    // No parent given (set_resident in tests): find it among the resident inner nodes, if there.
    for (size_t s = 0; s < slots_.size() && parent < 0; ++s) {
      const Slot& c = slots_[s];
      if (c.key == kNoKey || c.index_slot < 0 || int(c.key >> 32) != k.tree) continue;
      for (uint32_t i = 0; i < cells_; ++i)
        if (child_id(c.index_slot, int(i)) == int32_t(k.brick)) {
          parent = int32_t(s), cell = int(i);
          break;
        }
    }
  }
  node.key = k.packed();
  node.index_slot = is;
  node.level = uint32_t(d.level);
  ++level_bricks_[node.level];
  node.range[0] = d.range[0];
  node.range[1] = d.range[1];
  slot_of_.emplace(k.packed(), vs);
  if (staging_) copies_.emplace_back(ring_of_.at(vs), vs);
  set_cull_bit(vs, d.range);
  static_cast<uint32_t*>(used_.data())[vs] = frame_;
  if (parent >= 0) {
    Slot& p = slots_[size_t(parent)];
    node.parent = parent;
    node.cell = uint32_t(cell);
    set_child_org(node, p, cell);
  }
  if (is >= 0) link_children(k, vs, d.children);
  if (k.brick == 0) {
    static_cast<gpu::TreeRecord*>(trees_.data())[k.tree].base = glm::uvec4(uint32_t(vs), uint32_t(is), owned_[size_t(k.tree)], 0);
  } else if (parent >= 0) {
    Slot& p = slots_[size_t(parent)];
    int32_t* e = child_entries(p.index_slot) + 2 * cell;
    if (e[0] == kChildMissing) --missing_;
    e[0] = vs;
    e[1] = is;
    ++p.resident_children;
  }
  seal_after_commit(vs);
}

// A missing child's entry keeps its id in the second word, which the shader reads only for a
// resident child (its index slot): the host needs no copy of the Indexbrick.
void BrickPool::link_children(NodeKey k, int32_t vs, const std::vector<int32_t>& children) {
  Slot& node = slots_[size_t(vs)];
  index_owner_[size_t(node.index_slot)] = vs;
  int32_t* e = child_entries(node.index_slot);
  node.resident_children = 0;
  for (uint32_t c = 0; c < cells_; ++c) {
    const int32_t ch = children[c];
    if (ch < 0) {
      e[2 * c] = kChildCollapsed;
      e[2 * c + 1] = -1;
      continue;
    }
    auto it = slot_of_.find(NodeKey{k.tree, uint32_t(ch)}.packed());
    if (it != slot_of_.end()) {  // resident before its parent (set_resident): link it now
      Slot& child = slots_[size_t(it->second)];
      e[2 * c] = it->second;
      e[2 * c + 1] = child.index_slot;
      child.parent = vs;
      child.cell = c;
      set_child_org(child, node, int(c));
      ++node.resident_children;
    } else {
      e[2 * c] = kChildMissing;
      e[2 * c + 1] = ch;
      ++missing_;
    }
  }
}

// A node's child entries leave the pool (eviction, a replaced root): its missing ones no longer count.
void BrickPool::uncount_missing(int32_t index_slot) {
  const int32_t* e = child_entries(index_slot);
  for (uint32_t c = 0; c < cells_; ++c) missing_ -= e[2 * c] == kChildMissing ? 1 : 0;
}

double BrickPool::run_fraction() const {
  const uint32_t n = meta_.brick_size, nlog = uint32_t(std::countr_zero(n));
  const Dims& d = meta_.dims;
  double weighted = 0;
  for (const Slot& s : slots_) {
    if (s.key == kNoKey) continue;
    const int64_t cs = int64_t(meta_.tree_size) >> (nlog * (s.level + 1));
    if (cs <= 3) continue;  // no shaded run fits a cell this small
    const int32_t* e = s.index_slot >= 0 ? child_entries(s.index_slot) : nullptr;
    for (uint32_t c = 0; c < cells_; ++c) {
      if (e && e[2 * c] != kChildCollapsed) continue;
      const int64_t at[3] = {s.org[0] + int64_t(c % n) * cs, s.org[1] + int64_t(c / n % n) * cs,
                             s.org[2] + int64_t(c / (n * n)) * cs};
      double inside = 1;
      for (int a = 0; a < 3; ++a) inside *= double(std::clamp<int64_t>(int64_t(d[a]) - at[a], 0, cs));
      weighted += inside * double(cs - 3) / double(cs);
    }
  }
  return weighted / (double(d[0]) * double(d[1]) * double(d[2]));
}

bool BrickPool::every_cell_refined(const TreeInfo& t, const ForestMeta& m) {
  if (t.standin || t.levels.size() != m.depth) return false;
  for (uint32_t l = 0; l + 1 < m.depth; ++l) {
    uint64_t cell = 1;  // voxels per axis of a cell of level l: N^(D-1-l)
    for (uint32_t i = l + 1; i < m.depth; ++i) cell *= m.brick_size;
    uint64_t inside = 1;
    for (int a = 0; a < 3; ++a) inside *= (t.extent[a] + cell - 1) / cell;
    if (t.levels[l + 1].num_value_bricks != inside) return false;
  }
  return true;
}

void BrickPool::replace_root(const TreeInfo& info, const NodeData& d, const std::byte* values) {
  const NodeKey k{info.id, 0};
  auto it = slot_of_.find(k.packed());
  if (it == slot_of_.end()) throw Error("brick pool: tree " + std::to_string(info.id) + " has no root to replace");
  const int32_t vs = it->second;
  Slot& node = slots_[size_t(vs)];
  if (node.resident_children > 0)
    throw Error("brick pool: the root of tree " + std::to_string(info.id) + " has resident children");
  ++generation_;
  const bool inner = !d.children.empty();
  if (node.index_slot >= 0) uncount_missing(node.index_slot);
  coarse_trees_ -= every_cell_refined(trees_info_.at(size_t(k.tree)), meta_) ? 0 : 1;
  coarse_trees_ += every_cell_refined(info, meta_) ? 0 : 1;
  if (inner && node.index_slot < 0) {
    if (free_index_.empty()) throw Error("brick pool: no index slot left for the root of tree " + std::to_string(info.id));
    node.index_slot = free_index_.take();
  } else if (!inner && node.index_slot >= 0) {
    index_owner_[size_t(node.index_slot)] = kFreeSlot;
    free_index_.released.push_back(node.index_slot);
    node.index_slot = -1;
  }
  write_values(vs, values);
  --level_bricks_[node.level];
  node.level = uint32_t(d.level);
  ++level_bricks_[node.level];
  node.range[0] = d.range[0];
  node.range[1] = d.range[1];
  set_cull_bit(vs, d.range);
  static_cast<uint32_t*>(used_.data())[vs] = frame_;
  if (inner) link_children(k, vs, d.children);
  seal_after_commit(vs);
  static_cast<gpu::TreeRecord*>(trees_.data())[k.tree].base =
      glm::uvec4(uint32_t(vs), uint32_t(node.index_slot), owned_[size_t(k.tree)], 0);
  trees_info_.at(size_t(k.tree)) = info;
}

void BrickPool::evict(NodeKey k) {
  auto it = slot_of_.find(k.packed());
  if (it == slot_of_.end()) return;
  if (k.brick == 0) throw Error("brick pool: roots stay resident");
  ++generation_;
  const int32_t vs = it->second;
  Slot& n = slots_[size_t(vs)];
  if (n.parent >= 0) {
    Slot& p = slots_[size_t(n.parent)];
    int32_t* e = child_entries(p.index_slot) + 2 * n.cell;
    e[0] = kChildMissing;
    e[1] = int32_t(k.brick);
    ++missing_;
    --p.resident_children;
  }
  if (n.index_slot >= 0) uncount_missing(n.index_slot);
  if (n.index_slot >= 0 && n.resident_children > 0) {
    // Its resident children stay in the pool, unreachable, until it comes back (tests only:
    // the streamer evicts nodes without resident children).
    const int32_t* e = child_entries(n.index_slot);
    for (uint32_t c = 0; c < cells_; ++c)
      if (e[2 * c] >= 0) slots_[size_t(e[2 * c])].parent = -1;
  }
  const int32_t is = n.index_slot;
  --level_bricks_[n.level];
  n = Slot{};
  slot_of_.erase(it);
  release(vs, is);
}

bool BrickPool::has_resident_children(NodeKey k) const {
  auto it = slot_of_.find(k.packed());
  return it != slot_of_.end() && slots_[size_t(it->second)].resident_children > 0;
}

std::vector<NodeKey> BrickPool::eviction_candidates(uint32_t frame, size_t max, bool inner_only) const {
  const uint32_t* used = static_cast<const uint32_t*>(used_.data());
  std::vector<std::pair<uint32_t, NodeKey>> c;
  for (size_t s = 0; s < slots_.size(); ++s) {
    const Slot& n = slots_[s];
    if (n.key == kNoKey) continue;
    const NodeKey k{int(n.key >> 32), uint32_t(n.key)};
    if (k.brick == 0 || n.resident_children > 0 || (inner_only && n.index_slot < 0)) continue;
    const uint32_t u = used[s];
    if (u >= frame) continue;  // the last frame needed it
    c.emplace_back(u, k);
  }
  const size_t m = std::min(max, c.size());
  std::partial_sort(c.begin(), c.begin() + ptrdiff_t(m), c.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first : a.second.packed() < b.second.packed();
  });
  std::vector<NodeKey> out;
  for (size_t i = 0; i < m; ++i) out.push_back(c[i].second);
  return out;
}

std::vector<BrickPool::Request> BrickPool::requests() const {
  std::vector<Request> out;
  const uint32_t* bits = static_cast<const uint32_t*>(requests_.data());
  const size_t words = requests_.size() / 4;
  for (size_t w = 0; w < words; ++w) {
    for (uint32_t b = bits[w]; b; b &= b - 1) {
      const size_t at = w * 32 + size_t(std::countr_zero(b));
      const size_t is = at / cells_, cell = at % cells_;
      if (is >= index_owner_.size()) continue;
      const int32_t owner = index_owner_[is];
      if (owner < 0) continue;
      const Slot& p = slots_[size_t(owner)];
      const int32_t* e = child_entries(int32_t(is)) + 2 * cell;
      if (e[0] != kChildMissing) continue;  // arrived since
      const NodeKey parent{int(p.key >> 32), uint32_t(p.key)};
      out.push_back({NodeKey{parent.tree, uint32_t(e[1])}, parent, int(cell)});
    }
  }
  std::sort(out.begin(), out.end(), [](const Request& a, const Request& b) { return a.key.packed() < b.key.packed(); });
  return out;
}

std::vector<BrickPool::Request> BrickPool::missing_children(int tree) const {
  std::vector<Request> out;
  for (const Slot& n : slots_) {
    if (n.key == kNoKey || n.index_slot < 0 || int(n.key >> 32) != tree) continue;
    const NodeKey parent{tree, uint32_t(n.key)};
    const int32_t* e = child_entries(n.index_slot);
    for (uint32_t c = 0; c < cells_; ++c)
      if (e[2 * c] == kChildMissing) out.push_back({NodeKey{tree, uint32_t(e[2 * c + 1])}, parent, int(c)});
  }
  std::sort(out.begin(), out.end(), [](const Request& a, const Request& b) { return a.key.packed() < b.key.packed(); });
  return out;
}

void BrickPool::clear_requests() { std::memset(requests_.data(), 0, requests_.size()); }

bool BrickPool::region(const Request& q, Dims& org, int64_t& span) const {
  auto p = slot_of_.find(q.parent.packed());
  if (p == slot_of_.end()) return false;
  const Slot& parent = slots_[size_t(p->second)];
  Slot child;
  set_child_org(child, parent, q.cell);
  org = {child.org[0], child.org[1], child.org[2]};
  span = meta_.tree_size >> (uint32_t(std::countr_zero(meta_.brick_size)) * uint32_t(parent.level + 1));
  return true;
}

int BrickPool::level(const Request& q) const {
  auto p = slot_of_.find(q.parent.packed());
  return p == slot_of_.end() ? 0 : slots_[size_t(p->second)].level + 1;
}

void BrickPool::update_culling(const TransferFunction& tf, RenderMode mode, float iso) {
  cull_mode_ = mode;
  if (mode == RenderMode::Mip) return;  // the bounds are kept per slot as bricks arrive
  const bool same_tf = cull_tf_ && cull_tf_->table == tf.table && cull_tf_->lo == tf.lo && cull_tf_->hi == tf.hi;
  if (cull_set_ && cull_test_.mode == mode && (mode == RenderMode::Iso ? cull_iso_ == iso : same_tf)) return;
  if (!same_tf) {
    cull_tf_ = tf;
    cull_tf_test_ = std::make_unique<TfCulling>(*cull_tf_);
  }
  cull_test_ = SkipTest{};
  cull_test_.mode = mode;
  cull_test_.tf = cull_tf_test_.get();
  cull_test_.iso = iso;
  cull_iso_ = iso;
  cull_set_ = true;
  ++cull_version_;
  uint32_t* bits = static_cast<uint32_t*>(cull_.data());
  std::memset(bits, 0, cull_.size());
  // Deepest level first, so that a brick is sealed once all its resident children are.
  std::vector<std::vector<int32_t>> by_level(format::kMaxDepth + 1);
  for (size_t v = 0; v < slots_.size(); ++v)
    if (slots_[v].key != kNoKey) by_level[slots_[v].level].push_back(int32_t(v));
  for (size_t l = by_level.size(); l-- > 0;)
    for (const int32_t v : by_level[l]) {
      const Slot& s = slots_[size_t(v)];
      const uint32_t skip = 1u << (2 * (uint32_t(v) & 15));
      if (cull_test_.skip(s.range[0], s.range[1])) {
        bits[v >> 4] |= skip;
        continue;
      }
      bool all = true;
      if (s.index_slot >= 0 && s.resident_children > 0) {
        const int32_t* e = child_entries(s.index_slot);
        for (uint32_t c = 0; c < cells_ && all; ++c) all = e[2 * c] < 0 || sealed(e[2 * c]);
      }
      if (all) bits[v >> 4] |= skip << 1;
    }
}

void BrickPool::set_owned(const std::vector<bool>& owned) {
  if (!owned.empty() && owned.size() != owned_.size())
    throw Error("brick pool: ownership for " + std::to_string(owned.size()) + " trees, the forest has " +
                std::to_string(owned_.size()));
  auto* rec = static_cast<gpu::TreeRecord*>(trees_.data());
  for (size_t t = 0; t < owned_.size(); ++t) {
    owned_[t] = owned.empty() || owned[t] ? 1u : 0u;
    rec[t].base.z = owned_[t];
  }
}

}  // namespace bt::vk
