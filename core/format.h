// SPDX-License-Identifier: Apache-2.0
#pragma once
// On-disk layout of one tree's binary file (tree_NNNNNN.bin). The metadata (forest.json,
// tree_NNNNNN.json) is JSON; this header is the part a loader reads by offset.
//
// File = TreeFileHeader | LevelEntry[num_levels] | level block 0 | level block 1 | ...
// Bricks are numbered breadth first, so the Valuebricks of level l are the contiguous id range
// [first_value_brick, first_value_brick + num_value_bricks) and stream as one read (paper, Sec. 4).
// A level block holds, each sub-array padded to 8 bytes:
//   values      num_value_bricks * N^3 * sizeof(T)   cells x fastest within a brick
//   index_ids   num_value_bricks * int32             indexBrickID per Valuebrick, -1 = leaf
//   ranges      num_value_bricks * 2 * float32       min/max over the brick region + 1-voxel apron
//   levels      num_value_bricks * uint8             the brick's level (== block level)
//   index       num_index_bricks * N^3 * int32       child Valuebrick id per cell, -1 = collapsed
#include <cstddef>
#include <cstdint>

namespace bt::format {

inline constexpr char kTreeMagic[8] = {'B', 'T', 'R', 'E', 'E', 'v', '1', '\0'};
inline constexpr uint32_t kVersion = 1;
inline constexpr uint32_t kMaxDepth = 24;
inline constexpr int32_t kNoBrick = -1;

struct TreeFileHeader {       // size 64
  char magic[8];              // (0)
  uint32_t version;           // (8)
  uint32_t header_bytes;      // (12) header + level table
  uint32_t dtype;             // (16) bt::DType
  uint32_t brick_size;        // (20) N
  uint32_t depth;             // (24) D of the forest
  uint32_t num_levels;        // (28) levels present in this tree, 1..D
  uint64_t num_value_bricks;  // (32)
  uint64_t num_index_bricks;  // (40)
  uint64_t file_bytes;        // (48)
  uint64_t table_checksum;    // (56) XXH3-64 of header bytes [0,56) and the level table
};
static_assert(sizeof(TreeFileHeader) == 64);
static_assert(offsetof(TreeFileHeader, version) == 8);
static_assert(offsetof(TreeFileHeader, num_value_bricks) == 32);
static_assert(offsetof(TreeFileHeader, table_checksum) == 56);

struct LevelEntry {            // size 48
  uint64_t offset;             // (0) of the block in the file
  uint64_t bytes;              // (8)
  uint32_t first_value_brick;  // (16)
  uint32_t num_value_bricks;   // (20)
  uint32_t first_index_brick;  // (24)
  uint32_t num_index_bricks;   // (28)
  uint64_t checksum;           // (32) XXH3-64 of the block
  uint64_t reserved;           // (40) zero
};
static_assert(sizeof(LevelEntry) == 48);
static_assert(offsetof(LevelEntry, checksum) == 32);

constexpr uint64_t pad8(uint64_t n) { return (n + 7) & ~uint64_t(7); }

// Byte offsets of the sub-arrays inside one level block.
struct LevelLayout {
  uint64_t values = 0, index_ids = 0, ranges = 0, levels = 0, index = 0, total = 0;
  uint64_t value_brick_bytes = 0, index_brick_bytes = 0;
};

constexpr LevelLayout level_layout(uint64_t num_value, uint64_t num_index, uint32_t n, uint64_t value_bytes) {
  LevelLayout l;
  const uint64_t cells = uint64_t(n) * n * n;
  l.value_brick_bytes = cells * value_bytes;
  l.index_brick_bytes = cells * sizeof(int32_t);
  l.values = 0;
  l.index_ids = pad8(num_value * l.value_brick_bytes);
  l.ranges = l.index_ids + pad8(num_value * sizeof(int32_t));
  l.levels = l.ranges + pad8(num_value * 2 * sizeof(float));
  l.index = l.levels + pad8(num_value);
  l.total = l.index + num_index * l.index_brick_bytes;
  return l;
}

}  // namespace bt::format
