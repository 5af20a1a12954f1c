// SPDX-License-Identifier: Apache-2.0
#include "brick_reader.h"

#include "checksum.h"

#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>

#include "errors.h"
#include "mapped_copy.h"
#include "page_populate.h"

namespace bt {

BrickReader::BrickReader(const Forest& f, const Options& o)
    : f_(f),
      o_(o),
      value_bytes_(size_t(f.meta().brick_size) * f.meta().brick_size * f.meta().brick_size * dtype_size(f.meta().dtype)),
      files_(size_t(f.num_trees())) {}

BrickReader::TreeFile::TreeFile(File f, bool mapped, size_t levels)
    : fh(std::move(f)), level_state(new std::atomic<uint8_t>[levels]()) {
  const uint64_t n = fh.size();
  if (!mapped || n == 0 || n > uint64_t(SIZE_MAX)) return;
  // At a 2 MiB boundary: where the page cache holds the file in 2 MiB folios (as a build's large
  // writes leave it) the kernel maps each with one page-middle entry instead of 512 page-table
  // entries, so populating, releasing and the TLB cost a 512th (STREAMING.md "Folios, slot pages and job order").
  constexpr size_t kHuge = kRegion, kPage = 4096;
  const size_t len = (size_t(n) + kPage - 1) & ~(kPage - 1);
  void* room = ::mmap(nullptr, len + kHuge, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (room == MAP_FAILED) return;  // out of address space or map count: preads instead
  auto* const base = static_cast<std::byte*>(room);
  auto* const at = reinterpret_cast<std::byte*>((reinterpret_cast<uintptr_t>(base) + kHuge - 1) & ~uintptr_t(kHuge - 1));
  void* p = ::mmap(at, size_t(n), PROT_READ, MAP_SHARED | MAP_FIXED, fh.fd(), 0);
  if (p == MAP_FAILED) {
    ::munmap(room, len + kHuge);
    return;
  }
  if (at > base) ::munmap(base, size_t(at - base));
  if (base + len + kHuge > at + len) ::munmap(at + len, size_t(base + len + kHuge - (at + len)));
  map = static_cast<const std::byte*>(p);
  map_bytes = size_t(n);
  region_words = (map_bytes + kRegion * 64 - 1) / (kRegion * 64);
  regions = std::make_unique<std::atomic<uint64_t>[]>(region_words);
  for (size_t w = 0; w < region_words; ++w) regions[w].store(0, std::memory_order_relaxed);
}

BrickReader::TreeFile::~TreeFile() {
  if (map) ::munmap(const_cast<std::byte*>(map), map_bytes);
}

void BrickReader::read(const TreeFile& tf, void* dst, size_t n, uint64_t offset) const {
  if (tf.map && offset <= tf.map_bytes && n <= tf.map_bytes - offset) {
    const std::byte* src = tf.map + offset;
    if (copy_guarded(src, src + n, [&] { std::memcpy(dst, src, n); })) {
      copied(tf, offset, offset + n);
      return;
    }
  }
  tf.fh.pread_exact(dst, n, offset);  // reports a file that is now shorter than that
}

void BrickReader::copied(const TreeFile& tf, uint64_t lo, uint64_t hi) const {
  // Counted by the regions a copy may have mapped, each once until released: a 2 MiB folio is
  // mapped whole by one access, so copied bytes alone would not bound the RSS.
  if (hi <= lo) return;
  uint64_t mapped = 0;
  for (uint64_t r = lo / kRegion; r <= (hi - 1) / kRegion; ++r) {
    const uint64_t bit = uint64_t(1) << (r % 64);
    if (!(tf.regions[r / 64].fetch_or(bit, std::memory_order_relaxed) & bit)) mapped += kRegion;
  }
  if (mapped == 0) return;
  const uint64_t before = unreleased_.fetch_add(mapped, std::memory_order_relaxed);
  if (before / o_.release_every == (before + mapped) / o_.release_every) return;
  // This thread crossed the mark: it releases for all. A loader still copying from a region
  // dropped here only faults its pages in again from the cache (a read-only shared mapping
  // loses nothing), and a region noted meanwhile waits for the next release.
  std::vector<const TreeFile*> open;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& p : files_)
      if (p && p->map) open.push_back(p.get());
  }
  // One call per file, from its first region noted to its last: each call ends in a TLB
  // shootdown on every core the loaders run on, and regions between that are not mapped cost
  // the kernel next to nothing.
  for (const TreeFile* t : open) {
    uint64_t first = UINT64_MAX, last = 0;
    for (size_t w = 0; w < t->region_words; ++w)
      if (const uint64_t bits = t->regions[w].exchange(0, std::memory_order_relaxed)) {
        first = std::min<uint64_t>(first, uint64_t(w) * 64 + uint64_t(__builtin_ctzll(bits)));
        last = uint64_t(w) * 64 + uint64_t(63 - __builtin_clzll(bits));
      }
    if (first > last) continue;
    const uint64_t a = first * kRegion;
    const uint64_t b = std::min<uint64_t>((last + 1) * kRegion, (t->map_bytes + 4095) & ~uint64_t(4095));
    if (a < b) (void)::madvise(const_cast<std::byte*>(t->map) + a, size_t(b - a), MADV_DONTNEED);
  }
}

const BrickReader::TreeFile& BrickReader::file(int tree) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto& p = files_.at(size_t(tree));
  if (!p) p = std::make_unique<TreeFile>(File::open_read(f_.tree(tree).bin_path), o_.mapped, f_.tree(tree).levels.size());
  return *p;
}

void BrickReader::verify_level(const TreeFile& tf, const TreeInfo& t, int level) const {
  std::atomic<uint8_t>& state = tf.level_state[size_t(level)];
  uint8_t s = state.load(std::memory_order_acquire);
  if (s == 0) {
    // Two loaders may check one block at once: the same answer, and the cost of a block twice.
    const auto& e = t.levels[size_t(level)];
    s = checksum64_of(tf.fh, e.offset, e.bytes) == e.checksum ? 1 : 2;
    state.store(s, std::memory_order_release);
  }
  if (s == 2) throw Error("corrupt forest: " + t.bin_path + ": level " + std::to_string(level) + " block: checksum mismatch");
}

int BrickReader::level_of(int tree, uint32_t brick) const {
  const TreeInfo& t = f_.tree(tree);
  if (t.standin && brick == 0) return 0;
  for (size_t l = 0; l < t.levels.size(); ++l) {
    const auto& e = t.levels[l];
    if (brick >= e.first_value_brick && brick - e.first_value_brick < e.num_value_bricks) return int(l);
  }
  throw Error(t.bin_path + ": value brick " + std::to_string(brick) + " does not exist");
}

NodeData BrickReader::read(int tree, uint32_t brick, std::byte* values) const {
  return std::move(read_run(tree, brick, 1, &values).front());
}

void BrickReader::read_values(const TreeFile& tf, uint64_t at, uint32_t count, std::byte* const* values) const {
  const size_t vb = value_bytes_;
  uint32_t a = 0, b = count;
  while (a < b && !values[a]) ++a;
  while (b > a && !values[b - 1]) --b;
  if (a == b) return;
  const uint64_t lo = at + uint64_t(a) * vb, hi = at + uint64_t(b) * vb;
  {
    std::byte *dlo = nullptr, *dhi = nullptr;
    size_t n = 0;
    for (uint32_t q = a; q < b; ++q)
      if (values[q]) {
        dlo = dlo ? std::min(dlo, values[q]) : values[q];
        dhi = std::max(dhi, values[q] + vb);
        ++n;
      }
    // The slots of a job ascend (Streamer::schedule), consecutive in a fresh pool: their span
    // is populated at once where it is not much larger than what is written. Beyond one page
    // (a root, a single brick: one fault at most either way), asked for in one call the kernel
    // fills the pages without a fault each. A hint: failures are ignored.
    if (size_t(dhi - dlo) <= 2 * n * vb && size_t(dhi - dlo) > 4096) populate_missing_pages(dlo, size_t(dhi - dlo));
  }
  if (tf.map && hi <= tf.map_bytes) {
    // The source pages too, in one call; EFAULT: the file is shorter now than when it was
    // mapped, and the pread below says so.
    const std::byte* src = tf.map + at;
    if (populate_for_reading(tf.map + lo, size_t(hi - lo)) != EFAULT && copy_guarded(tf.map + lo, tf.map + hi, [&] {
          for (uint32_t q = a; q < b; ++q)
            if (values[q]) copy_streamed(values[q], src + uint64_t(q) * vb, vb);
          end_streamed_copies();
        })) {
      copied(tf, lo, hi);
      return;
    }
  }
  read_values_by_pread(tf.fh, at, count, values);
}

// Without a mapping the values of a run go straight to their slots where those follow one
// another (a fresh pool hands out consecutive slots), the rest through a buffer each thread
// keeps: a fresh buffer per run and a second copy cost loaders as much as the read itself
// (STREAMING.md "Reads").
void BrickReader::read_values_by_pread(const File& fh, uint64_t at, uint32_t count, std::byte* const* values) const {
  const size_t vb = value_bytes_;
  const auto run_at = [&](uint32_t k) {
    uint32_t n = 1;
    while (k + n < count && values[k + n] == values[k] + size_t(n) * vb) ++n;
    return n;
  };
  constexpr size_t kDirect = 4096, kChunk = size_t(4) << 20;
  const uint32_t per = uint32_t(std::max<size_t>(1, kChunk / vb));
  thread_local std::vector<std::byte> buf;  // the slots were populated by read_values
  uint32_t k = 0;
  while (k < count) {
    if (!values[k]) {  // a brick in a gap: not read
      ++k;
      continue;
    }
    const uint32_t n = run_at(k);
    if (size_t(n) * vb >= kDirect) {
      fh.pread_exact(values[k], size_t(n) * vb, at + uint64_t(k) * vb);
      k += n;
      continue;
    }
    // Short runs and scattered slots: one read up to the next long run, then copies.
    uint32_t end = k + n;
    while (end < count && end - k < per) {
      if (!values[end]) {
        ++end;
        continue;
      }
      const uint32_t m = run_at(end);
      if (size_t(m) * vb >= kDirect) break;
      end += m;
    }
    while (!values[end - 1]) --end;
    const size_t bytes = size_t(end - k) * vb;
    if (buf.size() < bytes) buf.resize(bytes);
    fh.pread_exact(buf.data(), bytes, at + uint64_t(k) * vb);
    for (uint32_t q = k; q < end; ++q)
      if (values[q]) std::memcpy(values[q], buf.data() + size_t(q - k) * vb, vb);
    k = end;
  }
}

std::vector<NodeData> BrickReader::read_run(int tree, uint32_t first, uint32_t count, std::byte* const* values) const {
  std::vector<NodeData> out(count);
  std::vector<NodeData*> to(count);
  for (uint32_t k = 0; k < count; ++k) to[k] = &out[k];
  read_run(tree, first, count, values, to.data());
  return out;
}

void BrickReader::read_run(int tree, uint32_t first, uint32_t count, std::byte* const* values, NodeData* const* out) const {
  const TreeInfo& t = f_.tree(tree);
  if (t.standin) {
    if (first != 0 || count != 1) throw Error(f_.dir() + ": tree " + std::to_string(tree) + " is not built yet");
    // An inner root whose cells are all final (collapsed), when the forest is deeper than one
    // level: its index slot is then held for the built root, which will need one.
    const StandIn& st = *t.standin;
    NodeData& d = *out[0];
    d = NodeData{};
    d.range[0] = st.range[0];
    d.range[1] = st.range[1];
    if (f_.meta().depth > 1) {
      d.index_brick = 0;
      d.children.assign(size_t(f_.meta().brick_size) * f_.meta().brick_size * f_.meta().brick_size, format::kNoBrick);
    }
    std::memcpy(values[0], st.values.data(), value_bytes_);
    return;
  }
  const int level = level_of(tree, first);
  const auto& e = t.levels[size_t(level)];
  if (count == 0 || first + uint64_t(count) > uint64_t(e.first_value_brick) + e.num_value_bricks)
    throw Error(t.bin_path + ": bricks " + std::to_string(first) + ".." + std::to_string(first + count - 1) +
                " are not one level");
  const ForestMeta& m = f_.meta();
  const auto lay = format::level_layout(e.num_value_bricks, e.num_index_bricks, m.brick_size, dtype_size(m.dtype));
  const uint64_t i = first - e.first_value_brick;
  const TreeFile& fh = file(tree);
  verify_level(fh, t, level);
  // The records first, the values last: a loader has just read the caller's records (Streamer::
  // worker), and a megabyte of values copied in between would push them out of the cache.
  // Scratch kept per thread and never cleared: every element used is read first.
  thread_local std::vector<int32_t> ids, index;
  thread_local std::vector<float> ranges;
  if (ids.size() < count) ids.resize(count);
  if (ranges.size() < size_t(count) * 2) ranges.resize(size_t(count) * 2);
  read(fh, ids.data(), size_t(count) * sizeof(int32_t), e.offset + lay.index_ids + i * sizeof(int32_t));
  read(fh, ranges.data(), size_t(count) * 2 * sizeof(float), e.offset + lay.ranges + i * 2 * sizeof(float));
  // The Indexbricks of a level's nodes are that level's, in the same order: one read from the
  // first to the last one the run needs.
  int32_t lo = -1, hi = -1;
  for (uint32_t k = 0; k < count; ++k)
    if (const int32_t ib = ids[k]; ib >= 0 && values[k]) {
      if (uint32_t(ib) < e.first_index_brick || uint32_t(ib) - e.first_index_brick >= e.num_index_bricks)
        throw Error(t.bin_path + ": a brick of level " + std::to_string(level) + " names index brick " + std::to_string(ib) +
                    " outside its level");
      lo = lo < 0 ? ib : std::min(lo, ib);
      hi = std::max(hi, ib);
    }
  const size_t cells = size_t(m.brick_size) * m.brick_size * m.brick_size;
  if (lo >= 0) {
    const size_t n = size_t(hi - lo + 1) * cells;
    if (index.size() < n) index.resize(n);
    read(fh, index.data(), n * sizeof(int32_t),
         e.offset + lay.index + uint64_t(uint32_t(lo) - e.first_index_brick) * lay.index_brick_bytes);
  }
  for (uint32_t k = 0; k < count; ++k) {
    if (!values[k]) continue;  // a brick the caller reads past
    NodeData& d = *out[k];
    d.level = level;
    d.index_brick = ids[k];
    d.range[0] = ranges[2 * k];
    d.range[1] = ranges[2 * k + 1];
    if (d.index_brick < 0) {
      d.children.clear();
      continue;
    }
    const int32_t* src = index.data() + size_t(d.index_brick - lo) * cells;
    for (size_t c = 0; c < cells; ++c)
      if (src[c] < -1 || (src[c] >= 0 && uint64_t(src[c]) >= t.num_value_bricks))
        throw Error(t.bin_path + ": brick " + std::to_string(first + k) + " has child id " + std::to_string(src[c]) +
                    " out of range");
    d.children.assign(src, src + cells);
  }
  read_values(fh, e.offset + lay.values + i * lay.value_brick_bytes, count, values);
}

}  // namespace bt
