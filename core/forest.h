// SPDX-License-Identifier: Apache-2.0
#pragma once
// Reading a Bricktree forest: metadata, one brick, one level block, one whole tree, one voxel.
// Opening reads metadata and checks every tree file's header and size; level blocks are
// verified against their checksum each time they are read.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dtype.h"
#include "format.h"

namespace bt {

using Dims = std::array<int64_t, 3>;

struct Histogram {
  double lo = 0, hi = 0;         // bin i covers [lo + i*w, lo + (i+1)*w), w = (hi-lo)/bins
  std::vector<uint64_t> counts;  // the last bin includes hi
};

struct ForestMeta {
  Dims dims{};
  DType dtype = DType::UInt8;         // stored type
  DType source_dtype = DType::UInt8;  // type of the input it was built from
  uint32_t brick_size = 4;            // N
  uint32_t depth = 1;                 // D
  int64_t tree_size = 4;              // S = N^D voxels per axis
  Dims tree_grid{};
  std::array<double, 3> spacing{1, 1, 1};
  std::array<double, 3> origin{0, 0, 0};
  double value_min = 0, value_max = 0;
  double threshold = 0;
  uint64_t num_value_bricks = 0, num_index_bricks = 0, tree_bytes = 0;
  Histogram histogram;
  int num_trees() const { return int(tree_grid[0] * tree_grid[1] * tree_grid[2]); }
};

// A tree of a forest still being built (bt-view's background build): a root brick of coarse
// values (standin.h) with no children, shown until the tree's files land.
struct StandIn {
  std::vector<std::byte> values;  // N^3 cells in the stored type
  float range[2] = {0, 0};        // bounds every value a sample near this tree can interpolate
};

struct TreeInfo {
  int id = 0;
  Dims coord{}, origin{}, extent{};     // extent: voxels of the volume inside this tree
  double value_min = 0, value_max = 0;  // over the tree's own voxels
  std::string meta_path, bin_path;
  uint64_t file_bytes = 0, num_value_bricks = 0, num_index_bricks = 0;
  std::vector<format::LevelEntry> levels;
  std::shared_ptr<const StandIn> standin;  // set while the tree is not built
};

// One level block as read from disk, checksum verified.
struct LevelBlock {
  int level = 0;
  format::LevelEntry entry{};
  format::LevelLayout layout{};
  std::vector<std::byte> bytes;
  const std::byte* values() const { return bytes.data() + layout.values; }
  const int32_t* index_ids() const { return reinterpret_cast<const int32_t*>(bytes.data() + layout.index_ids); }
  const float* ranges() const { return reinterpret_cast<const float*>(bytes.data() + layout.ranges); }
  const uint8_t* levels() const { return reinterpret_cast<const uint8_t*>(bytes.data() + layout.levels); }
  const int32_t* index() const { return reinterpret_cast<const int32_t*>(bytes.data() + layout.index); }
};

// A whole tree in memory: the paper's three arrays plus ranges and levels, indexed by global id.
struct TreeData {
  uint32_t n = 4, depth = 1;
  DType dtype = DType::UInt8;
  Dims origin{}, extent{};
  std::vector<std::byte> values;        // num_value_bricks * N^3 * sizeof(T)
  std::vector<int32_t> index_brick_of;  // per Valuebrick
  std::vector<float> ranges;            // 2 per Valuebrick
  std::vector<uint8_t> levels;          // per Valuebrick
  std::vector<int32_t> index_bricks;    // num_index_bricks * N^3

  size_t num_value_bricks() const { return index_brick_of.size(); }
  double cell_value(uint32_t brick, uint32_t cell) const;
  // Value of tree-local voxel (x, y, z), walking at most down to max_level (-1: to the leaves).
  double fetch(int64_t x, int64_t y, int64_t z, int max_level = -1) const;
};

// A folder is taken for a forest unless it is a TIFF stack (.tif files and no forest.json), so
// that a damaged forest still gets the forest's error messages.
bool is_forest_folder(const std::string& path);

class Forest {
 public:
  static Forest open(const std::string& dir);
  // A forest being built into `dir`: the builder's layout (build_layout) and one stand-in root
  // per tree, in tree id order. The layout's value range and histogram are kept (an estimate
  // from the stand-ins' samples until the build ends); the brick counts become full trees'.
  static Forest live(const ForestMeta& layout, const std::string& dir, std::vector<StandIn> roots);
  bool built(int tree) const { return !trees_.at(size_t(tree)).standin; }
  int stand_ins() const { return stand_ins_; }  // trees not built yet
  // Puts a built tree in place of its stand-in, after checking its file as open() does. Changes
  // only that tree's entry: readers of other trees may run meanwhile.
  void set_tree(const TreeInfo& t);

  const std::string& dir() const { return dir_; }
  const ForestMeta& meta() const { return meta_; }
  const TreeInfo& tree(int id) const { return trees_.at(size_t(id)); }
  int num_trees() const { return int(trees_.size()); }
  int tree_of_voxel(int64_t x, int64_t y, int64_t z) const;

  LevelBlock read_level(int tree, int level) const;
  // Single bricks: one pread each at a computed 64-bit offset (no checksum: blocks carry it).
  std::vector<std::byte> read_value_brick(int tree, uint32_t brick) const;
  std::vector<int32_t> read_index_brick(int tree, uint32_t index_brick) const;
  TreeData load_tree(int tree) const;

  // Every checksum and structural invariant; returns problems, one line each (empty = valid).
  std::vector<std::string> validate() const;

 private:
  std::string dir_;
  ForestMeta meta_;
  std::vector<TreeInfo> trees_;
  int stand_ins_ = 0;
};

std::string tree_file_stem(int id);  // "tree_000042"
// The builder's rule for a volume's frame, also the reader's: each spacing finite and in
// [1e-20, 1e20], no axis more than 1e6 times another's (float32 world coordinates stay exact
// enough to march), origin finite. Throws bt::Error naming `where`.
void check_spacing_origin(const std::array<double, 3>& spacing, const std::array<double, 3>& origin, const std::string& where);

// Where a forest's bytes go, against the raw volume in the stored type.
struct ForestSizes {
  uint64_t raw = 0, tree = 0;
  uint64_t leaf_values = 0, inner_values = 0, index = 0;  // brick payload bytes
  // The paper's overhead: (inner Valuebricks + Indexbricks) / raw.
  double overhead() const { return double(inner_values + index) / double(raw); }
  double ratio() const { return double(tree) / double(raw); }
};
ForestSizes forest_sizes(const Forest& f);

}  // namespace bt
