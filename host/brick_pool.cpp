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
constexpr uint64_t kFree = ~uint64_t(0), kReserved = ~uint64_t(0) - 1;

constexpr size_t round16(size_t b) { return (b + 15) / 16 * 16; }

// fill < 0: left as allocated, and the pages untouched until written: a table whose entries are
// written before any frame can read them (a slot's are when it commits).
Buffer make_buffer(const Context& ctx, size_t bytes, int fill, Buffer::Usage usage = Buffer::Usage::Storage) {
  Buffer b(ctx, std::max<size_t>(bytes, 16), Buffer::Memory::Mapped, usage);
  if (fill >= 0) std::memset(b.data(), fill, b.size());
  return b;
}

// Bytes per value slot and per index slot across all the pool's tables, and the index slots a
// value slot gets: inner nodes are a small share of a forest but a large one of a coarse, partly
// loaded view, so four times the forest's own share, at most one per value slot.
struct SlotCosts {
  double per_value, per_index, index_share;
  explicit SlotCosts(const ForestMeta& m) {
    const double cells = double(m.brick_size) * m.brick_size * m.brick_size;
    per_value = cells * double(dtype_size(m.dtype)) + 8.0 + 1.0 / 8.0;
    per_index = cells * (8.0 + 1.0 / 8.0);
    index_share = std::min(1.0, 4.0 * double(m.num_index_bricks) / double(std::max<size_t>(m.num_value_bricks, 1)));
  }
};
}  // namespace

size_t BrickPool::default_budget(const Context& ctx, const Forest& f) {
  const ForestMeta& m = f.meta();
  const size_t ram = size_t(sysconf(_SC_PHYS_PAGES)) * size_t(sysconf(_SC_PAGESIZE)) / 4;
  const SlotCosts c(m);
  const double vbytes = double(m.brick_size) * m.brick_size * m.brick_size * double(dtype_size(m.dtype));
  const double seg = double(ctx.max_texel_view_bytes(16));
  const double one_segment = 16.0 * double(m.num_trees()) + std::floor(seg / vbytes) * (c.per_value + c.index_share * c.per_index);
  return std::min(ram, size_t(one_segment));
}

BrickPool::BrickPool(Context& ctx, const Forest& f, size_t budget, size_t segment_bytes, bool staging, size_t child_segment_bytes)
    : ctx_(ctx), meta_(f.meta()), staging_(staging) {
  for (int t = 0; t < f.num_trees(); ++t) trees_info_.push_back(f.tree(t));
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
    return round16(v * vbytes_) + ring_slots(v) * vbytes_ + at_least(ntrees * 16) + at_least(i * cells_ * 8) + at_least((v + 31) / 32 * 4) + 2 * at_least(v * 4) +
           at_least((i * cells_ + 31) / 32 * 4);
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
  const size_t child_limit = child_segment_bytes ? child_segment_bytes : device_seg;
  child_shift_ = 0;  // log2 of the ivec2 entries per child segment, at least one index slot
  while ((size_t(8) << (child_shift_ + 1)) <= child_limit || (size_t(1) << child_shift_) < cells_) ++child_shift_;
  const size_t child_seg_entries = size_t(1) << child_shift_;
  const size_t si_device = std::min(BT_CHILD_SEGMENTS * (child_seg_entries / cells_), size_t(lim.maxStorageBufferRange) * 8 / cells_);
  if (si > si_device) {
    // With fewer index slots, fewer value slots are useful (the same share as above), and the
    // budget is not spent on slots that cannot fill.
    si = si_device;
    if (r > 0) sv = std::min(sv, std::max(ntrees, size_t(double(si) / r)));
  }
  if (sv < ntrees) throw Error("brick pool: the device cannot hold the " + std::to_string(ntrees) + " root bricks of " + f.dir());
  const size_t vals = sv * vbytes_;
  for (size_t at = 0; at < std::max<size_t>(vals, 1); at += seg) {
    const size_t bytes = round16(std::min(seg, vals - at));  // whole texels
    if (staging) segments_.emplace_back(ctx, bytes, Buffer::Memory::DeviceLocal, Buffer::Usage::Texel);
    else segments_.push_back(make_buffer(ctx, bytes, -1, Buffer::Usage::Texel));
  }
  if (staging) {
    const size_t r = ring_slots(sv);
    ring_ = make_buffer(ctx, r * vbytes_, -1);
    for (size_t i = r; i-- > 0;) free_ring_.push_back(int32_t(i));
  }
  trees_ = make_buffer(ctx, ntrees * sizeof(gpu::TreeRecord), 0);
  const size_t entries = std::max<size_t>(si, 1) * cells_;
  // An index slot's child entries, a value slot's bounds and stamp are all written at commit;
  // the shader reaches a slot only through a committed reference. The cull bits are shared
  // between slots in words, so they start cleared.
  for (size_t at = 0; at < entries; at += child_seg_entries)
    children_.push_back(make_buffer(ctx, round16(std::min(child_seg_entries, entries - at) * 8), -1, Buffer::Usage::Texel));
  cull_ = make_buffer(ctx, (sv + 31) / 32 * 4, 0);
  mip_bound_ = make_buffer(ctx, sv * 4, -1, Buffer::Usage::Texel);
  used_ = make_buffer(ctx, sv * 4, -1);
  requests_ = make_buffer(ctx, (si * cells_ + 31) / 32 * 4, 0);
  bytes_ = round16(vals) + (staging ? ring_.size() : 0) + trees_.size() + cull_.size() + mip_bound_.size() + used_.size() + requests_.size();
  for (const Buffer& b : children_) bytes_ += b.size();
  index_owner_.assign(si, kFree);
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
  if (staging_) {
    ring_of_[value_slot] = free_ring_.back();
    free_ring_.pop_back();
  }
  if (inner) {
    index_slot = free_index_.take();
    index_owner_[size_t(index_slot)] = kReserved;
  }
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
    index_owner_[size_t(index_slot)] = kFree;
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
    else
      regions.push_back(VkBufferCopy{size_t(ring) * vbytes_, at % seg, vbytes_});
  }
  ctx_.run_once([&](VkCommandBuffer cb) {
    for (size_t s = 0; s < per_segment.size(); ++s)
      if (!per_segment[s].empty())
        vkCmdCopyBuffer(cb, ring_.handle(), segments_[s].handle(), uint32_t(per_segment[s].size()), per_segment[s].data());
    // The copies before any later dispatch's reads.
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
    vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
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

void BrickPool::set_cull_bit(int32_t slot, const float range[2]) {
  uint32_t* bits = static_cast<uint32_t*>(cull_.data());
  const uint32_t bit = 1u << (uint32_t(slot) & 31);
  if (cull_set_ && cull_test_.mode != RenderMode::Mip && cull_test_.skip(range[0], range[1])) bits[slot >> 5] |= bit;
  else bits[slot >> 5] &= ~bit;
  static_cast<float*>(mip_bound_.data())[slot] = range[1] + SkipTest::widen(range[0], range[1]);
}

Dims BrickPool::child_org(const Node& parent, int cell) const {
  const int64_t cs = meta_.tree_size >> (uint32_t(std::countr_zero(meta_.brick_size)) * uint32_t(parent.level + 1));
  const uint32_t n = meta_.brick_size, c = uint32_t(cell);
  return Dims{parent.org[0] + int64_t(c % n) * cs, parent.org[1] + int64_t(c / n % n) * cs, parent.org[2] + int64_t(c / (n * n)) * cs};
}

void BrickPool::commit(NodeKey k, const NodeData& d, int32_t vs, int32_t is, const Link* link) {
  if (nodes_.count(k.packed())) throw Error("brick pool: brick " + std::to_string(k.brick) + " committed twice");
  if ((is >= 0) != !d.children.empty()) throw Error("brick pool: index slot does not match the node");
  Node node;
  node.value_slot = vs;
  node.index_slot = is;
  node.level = d.level;
  node.range[0] = d.range[0];
  node.range[1] = d.range[1];
  node.children = d.children;
  if (k.brick == 0) {
    node.org = trees_info_.at(size_t(k.tree)).origin;
  } else if (link) {
    node.parent = *link;
    node.has_parent = true;
  } else {
    // No parent given (set_resident in tests): find it among the resident nodes, if there.
    for (const auto& [packed, n] : nodes_)
      if (int(packed >> 32) == k.tree)
        for (size_t c = 0; c < n.children.size(); ++c)
          if (n.children[c] == int32_t(k.brick)) {
            node.parent = Link{NodeKey{k.tree, uint32_t(packed)}, int(c)};
            node.has_parent = true;
          }
  }
  Node* parent = nullptr;
  if (node.has_parent) {
    auto p = nodes_.find(node.parent.parent.packed());
    if (p != nodes_.end()) {
      parent = &p->second;
      node.org = child_org(*parent, node.parent.cell);
    }
  }
  if (staging_) copies_.emplace_back(ring_of_.at(vs), vs);
  set_cull_bit(vs, d.range);
  static_cast<uint32_t*>(used_.data())[vs] = frame_;
  if (is >= 0) link_children(k, node);
  if (k.brick == 0) {
    auto* rec = static_cast<gpu::TreeRecord*>(trees_.data());
    rec[k.tree].base = glm::uvec4(uint32_t(vs), uint32_t(is), 0, 0);
  } else if (parent) {
    int32_t* e = child_entries(parent->index_slot) + 2 * node.parent.cell;
    e[0] = vs;
    e[1] = is;
    ++parent->resident_children;
  }
  nodes_.emplace(k.packed(), std::move(node));
}

void BrickPool::link_children(NodeKey k, Node& node) {
  index_owner_[size_t(node.index_slot)] = k.packed();
  int32_t* e = child_entries(node.index_slot);
  for (uint32_t c = 0; c < cells_; ++c) {
    const int32_t ch = node.children[c];
    e[2 * c + 1] = -1;
    if (ch < 0) {
      e[2 * c] = kChildCollapsed;
      continue;
    }
    auto it = nodes_.find(NodeKey{k.tree, uint32_t(ch)}.packed());
    if (it != nodes_.end()) {  // resident before its parent (set_resident): link it now
      e[2 * c] = it->second.value_slot;
      e[2 * c + 1] = it->second.index_slot;
      it->second.parent = Link{k, int(c)};
      it->second.has_parent = true;
      it->second.org = child_org(node, int(c));
      ++node.resident_children;
    } else {
      e[2 * c] = kChildMissing;
    }
  }
}

void BrickPool::replace_root(const TreeInfo& info, const NodeData& d, const std::byte* values) {
  const NodeKey k{info.id, 0};
  auto it = nodes_.find(k.packed());
  if (it == nodes_.end()) throw Error("brick pool: tree " + std::to_string(info.id) + " has no root to replace");
  Node& node = it->second;
  if (node.resident_children > 0) throw Error("brick pool: the root of tree " + std::to_string(info.id) + " has resident children");
  const bool inner = !d.children.empty();
  if (inner && node.index_slot < 0) {
    if (free_index_.empty()) throw Error("brick pool: no index slot left for the root of tree " + std::to_string(info.id));
    node.index_slot = free_index_.take();
  } else if (!inner && node.index_slot >= 0) {
    index_owner_[size_t(node.index_slot)] = kFree;
    free_index_.released.push_back(node.index_slot);
    node.index_slot = -1;
  }
  write_values(node.value_slot, values);
  node.level = d.level;
  node.range[0] = d.range[0];
  node.range[1] = d.range[1];
  node.children = d.children;
  node.resident_children = 0;
  set_cull_bit(node.value_slot, d.range);
  static_cast<uint32_t*>(used_.data())[node.value_slot] = frame_;
  if (inner) link_children(k, node);
  static_cast<gpu::TreeRecord*>(trees_.data())[k.tree].base = glm::uvec4(uint32_t(node.value_slot), uint32_t(node.index_slot), 0, 0);
  trees_info_.at(size_t(k.tree)) = info;
}

void BrickPool::evict(NodeKey k) {
  auto it = nodes_.find(k.packed());
  if (it == nodes_.end()) return;
  if (k.brick == 0) throw Error("brick pool: roots stay resident");
  if (it->second.has_parent) {
    auto p = nodes_.find(it->second.parent.parent.packed());
    if (p != nodes_.end()) {
      int32_t* e = child_entries(p->second.index_slot) + 2 * it->second.parent.cell;
      e[0] = kChildMissing;
      e[1] = -1;
      --p->second.resident_children;
    }
  }
  const Node& n = it->second;
  release(n.value_slot, n.index_slot);
  nodes_.erase(it);
}

bool BrickPool::has_resident_children(NodeKey k) const {
  auto it = nodes_.find(k.packed());
  return it != nodes_.end() && it->second.resident_children > 0;
}

std::vector<NodeKey> BrickPool::eviction_candidates(uint32_t frame, size_t max, bool inner_only) const {
  const uint32_t* used = static_cast<const uint32_t*>(used_.data());
  std::vector<std::pair<uint32_t, NodeKey>> c;
  for (const auto& [packed, n] : nodes_) {
    const NodeKey k{int(packed >> 32), uint32_t(packed)};
    if (k.brick == 0 || n.resident_children > 0 || (inner_only && n.index_slot < 0)) continue;
    const uint32_t u = used[n.value_slot];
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
      const uint64_t owner = index_owner_[is];
      auto it = nodes_.find(owner);
      if (it == nodes_.end()) continue;
      const NodeKey parent{int(owner >> 32), uint32_t(owner)};
      const int32_t ch = it->second.children[cell];
      if (ch >= 0) out.push_back({NodeKey{parent.tree, uint32_t(ch)}, parent, int(cell)});
    }
  }
  std::sort(out.begin(), out.end(), [](const Request& a, const Request& b) { return a.key.packed() < b.key.packed(); });
  return out;
}

std::vector<BrickPool::Request> BrickPool::missing_children(int tree) const {
  std::vector<Request> out;
  for (const auto& [packed, n] : nodes_) {
    if (int(packed >> 32) != tree) continue;
    const NodeKey parent{tree, uint32_t(packed)};
    for (size_t c = 0; c < n.children.size(); ++c) {
      const int32_t ch = n.children[c];
      if (ch >= 0 && !nodes_.count(NodeKey{tree, uint32_t(ch)}.packed())) out.push_back({NodeKey{tree, uint32_t(ch)}, parent, int(c)});
    }
  }
  std::sort(out.begin(), out.end(), [](const Request& a, const Request& b) { return a.key.packed() < b.key.packed(); });
  return out;
}

void BrickPool::clear_requests() { std::memset(requests_.data(), 0, requests_.size()); }

bool BrickPool::region(const Request& q, Dims& org, int64_t& span) const {
  auto p = nodes_.find(q.parent.packed());
  if (p == nodes_.end()) return false;
  org = child_org(p->second, q.cell);
  span = meta_.tree_size >> (uint32_t(std::countr_zero(meta_.brick_size)) * uint32_t(p->second.level + 1));
  return true;
}

int BrickPool::level(const Request& q) const {
  auto p = nodes_.find(q.parent.packed());
  return p == nodes_.end() ? 0 : p->second.level + 1;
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
  uint32_t* bits = static_cast<uint32_t*>(cull_.data());
  std::memset(bits, 0, cull_.size());
  for (const auto& [packed, n] : nodes_)
    if (cull_test_.skip(n.range[0], n.range[1])) bits[n.value_slot >> 5] |= 1u << (uint32_t(n.value_slot) & 31);
}

}  // namespace bt::vk
