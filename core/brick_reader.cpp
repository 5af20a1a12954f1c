#include "brick_reader.h"

#include "errors.h"

namespace bt {

BrickReader::BrickReader(const Forest& f)
    : f_(f),
      value_bytes_(size_t(f.meta().brick_size) * f.meta().brick_size * f.meta().brick_size * dtype_size(f.meta().dtype)),
      files_(size_t(f.num_trees())) {}

const File& BrickReader::file(int tree) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto& p = files_.at(size_t(tree));
  if (!p) p = std::make_unique<File>(File::open_read(f_.tree(tree).bin_path));
  return *p;
}

int BrickReader::level_of(int tree, uint32_t brick) const {
  const TreeInfo& t = f_.tree(tree);
  for (size_t l = 0; l < t.levels.size(); ++l) {
    const auto& e = t.levels[l];
    if (brick >= e.first_value_brick && brick - e.first_value_brick < e.num_value_bricks) return int(l);
  }
  throw Error(t.bin_path + ": value brick " + std::to_string(brick) + " does not exist");
}

NodeData BrickReader::read(int tree, uint32_t brick, std::byte* values) const {
  const TreeInfo& t = f_.tree(tree);
  NodeData d;
  d.level = level_of(tree, brick);
  const auto& e = t.levels[size_t(d.level)];
  const ForestMeta& m = f_.meta();
  const auto lay = format::level_layout(e.num_value_bricks, e.num_index_bricks, m.brick_size, dtype_size(m.dtype));
  const uint64_t i = brick - e.first_value_brick;
  const File& fh = file(tree);
  fh.pread_exact(values, value_bytes_, e.offset + lay.values + i * lay.value_brick_bytes);
  fh.pread_exact(&d.index_brick, sizeof d.index_brick, e.offset + lay.index_ids + i * sizeof(int32_t));
  fh.pread_exact(d.range, sizeof d.range, e.offset + lay.ranges + i * 2 * sizeof(float));
  if (d.index_brick >= 0) {
    // Indexbricks of level l's nodes are stored in level l's block.
    if (uint32_t(d.index_brick) < e.first_index_brick || uint32_t(d.index_brick) - e.first_index_brick >= e.num_index_bricks)
      throw Error(t.bin_path + ": brick " + std::to_string(brick) + " names index brick " + std::to_string(d.index_brick) +
                  " outside its level");
    d.children.resize(size_t(m.brick_size) * m.brick_size * m.brick_size);
    fh.pread_exact(d.children.data(), lay.index_brick_bytes,
                   e.offset + lay.index + uint64_t(uint32_t(d.index_brick) - e.first_index_brick) * lay.index_brick_bytes);
    for (int32_t c : d.children)
      if (c < -1 || (c >= 0 && uint64_t(c) >= t.num_value_bricks))
        throw Error(t.bin_path + ": brick " + std::to_string(brick) + " has child id " + std::to_string(c) + " out of range");
  }
  return d;
}

}  // namespace bt
