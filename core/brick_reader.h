#pragma once
// One node of a tree, read on its own for streaming: its Valuebrick, its indexBrickID, its apron
// range and, for inner nodes, the child ids of its Indexbrick. A handful of preads at computed
// offsets through file handles kept open; safe to call from several threads at once.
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
  int32_t index_brick = -1;          // -1: no Indexbrick (every cell is final)
  float range[2] = {0, 0};           // apron min, max
  std::vector<int32_t> children;     // N^3 child ids, -1 = collapsed; empty without an Indexbrick
};

class BrickReader {
 public:
  explicit BrickReader(const Forest& f);
  // Reads the node's values (N^3 cells in the stored type) into `values` and returns the rest.
  // Throws bt::Error naming the file on a short read.
  NodeData read(int tree, uint32_t brick, std::byte* values) const;
  // Nodes first .. first + count - 1 of one level, with one pread per array: the values of node i
  // go to values[i]. The breadth-first order makes a level's requested bricks mostly runs; a null
  // values[i] is a brick in a gap between them, read past (its NodeData left empty).
  std::vector<NodeData> read_run(int tree, uint32_t first, uint32_t count, std::byte* const* values) const;
  // The same, with node i's data written to *out[i] where values[i] is not null: loaders fill
  // their own records, without a vector of the whole span made and moved per run.
  void read_run(int tree, uint32_t first, uint32_t count, std::byte* const* values, NodeData* const* out) const;
  int level_of(int tree, uint32_t brick) const;
  size_t value_brick_bytes() const { return value_bytes_; }

 private:
  const File& file(int tree) const;
  void read_values(const File& fh, uint64_t at, uint32_t count, std::byte* const* values) const;
  const Forest& f_;
  size_t value_bytes_;
  mutable std::mutex mu_;
  mutable std::vector<std::unique_ptr<File>> files_;
};

}  // namespace bt
