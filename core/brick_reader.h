// SPDX-License-Identifier: Apache-2.0
#pragma once
// One node of a tree, read on its own for streaming: its Valuebrick, its indexBrickID, its apron
// range and, for inner nodes, the child ids of its Indexbrick. Copies at computed offsets out of
// each tree file mapped read-only (preads where it cannot be mapped), through files kept open;
// safe to call from several threads at once.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "file_io.h"
#include "forest.h"

namespace bt {

struct NodeData {
  int level = 0;
  int32_t index_brick = -1;       // -1: no Indexbrick (every cell is final)
  float range[2] = {0, 0};        // apron min, max
  std::vector<int32_t> children;  // N^3 child ids, -1 = collapsed; empty without an Indexbrick
};

class BrickReader {
 public:
  struct Options {
    bool mapped = true;  // false: preads only
    // Every page copied from stays mapped, and so in the process's RSS, until released: once
    // the 2 MiB regions copied from add up to release_every the kernel is let drop their
    // page-table entries (the file's pages stay cached). Releasing after each job instead cost
    // level order five times its load time in page-table work (STREAMING.md).
    uint64_t release_every = uint64_t(64) << 20;
  };
  explicit BrickReader(const Forest& f) : BrickReader(f, Options{}) {}
  BrickReader(const Forest& f, const Options& o);
  // Reads the node's values (N^3 cells in the stored type) into `values` and returns the rest.
  // Throws bt::Error naming the file on a short read.
  NodeData read(int tree, uint32_t brick, std::byte* values) const;
  // Nodes first .. first + count - 1 of one level, one copy (or pread) per array: the values of node i
  // go to values[i]. The breadth-first order makes a level's requested bricks mostly runs; a null
  // values[i] is a brick in a gap between them, read past (its NodeData left empty).
  std::vector<NodeData> read_run(int tree, uint32_t first, uint32_t count, std::byte* const* values) const;
  // The same, with node i's data written to *out[i] where values[i] is not null: loaders fill
  // their own records, without a vector of the whole span made and moved per run.
  void read_run(int tree, uint32_t first, uint32_t count, std::byte* const* values, NodeData* const* out) const;
  int level_of(int tree, uint32_t brick) const;
  size_t value_brick_bytes() const { return value_bytes_; }

 private:
  // A tree file, open and (where mmap allows) mapped whole as it was when opened.
  struct TreeFile {
    File fh;
    const std::byte* map = nullptr;
    size_t map_bytes = 0;
    // A bit per 2 MiB region of the mapping copied from since the last release.
    std::unique_ptr<std::atomic<uint64_t>[]> regions;
    size_t region_words = 0;
    // Per level: 0 not yet checked, 1 its block's checksum matched, 2 it did not.
    std::unique_ptr<std::atomic<uint8_t>[]> level_state;
    TreeFile(File f, bool mapped, size_t levels);
    ~TreeFile();
    TreeFile(const TreeFile&) = delete;
    TreeFile& operator=(const TreeFile&) = delete;
  };
  // The mapping's unit of alignment and of release: a PMD-mapped folio's size on x86-64.
  static constexpr uint64_t kRegion = uint64_t(2) << 20;
  // n bytes at offset: from the mapping, or a pread where it has none or the file shrank.
  void read(const TreeFile& tf, void* dst, size_t n, uint64_t offset) const;
  // Notes the 2 MiB regions a copy from the mapping touched; releases all noted regions each
  // o_.release_every bytes of them.
  void copied(const TreeFile& tf, uint64_t lo, uint64_t hi) const;
  const TreeFile& file(int tree) const;
  // The first read from a level checks the whole level block against its checksum (once per
  // opened file); throws "corrupt forest: FILE: level L block: checksum mismatch".
  void verify_level(const TreeFile& tf, const TreeInfo& t, int level) const;
  void read_values(const TreeFile& tf, uint64_t at, uint32_t count, std::byte* const* values) const;
  void read_values_by_pread(const File& fh, uint64_t at, uint32_t count, std::byte* const* values) const;
  const Forest& f_;
  Options o_;
  size_t value_bytes_;
  mutable std::mutex mu_;
  mutable std::vector<std::unique_ptr<TreeFile>> files_;
  mutable std::atomic<uint64_t> unreleased_{0};
};

}  // namespace bt
