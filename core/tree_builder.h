// SPDX-License-Identifier: Apache-2.0
#pragma once
// Builds one tree of the forest from its voxels plus a one-voxel apron (SEMANTICS.md,
// "Bricktree forest"): cell means in double, exact values for uniform cells, collapse of children
// whose voxel range is <= threshold, per-brick apron ranges, breadth-first ids.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "forest.h"

namespace bt {

// Voxels of the box [lo, hi) in global voxel coordinates (already clipped to the volume), with
// strides in elements: voxel (x,y,z) is data[(z-lo.z)*sz + (y-lo.y)*sy + (x-lo.x)].
template <class T>
struct VoxelView {
  const T* data = nullptr;
  int64_t sy = 0, sz = 0;
  Dims lo{}, hi{};
  const T* row(int64_t y, int64_t z) const { return data + (z - lo[2]) * sz + (y - lo[1]) * sy - lo[0]; }
};

struct TreeBuildParams {
  int id = 0;
  Dims coord{}, origin{}, extent{};
  uint32_t n = 4, depth = 1;
  int64_t tree_size = 4;
  double threshold = 0;
};

struct TreeBuildResult {
  TreeInfo info;  // levels, counts, own value range, file_bytes; paths left empty
  // The complete tree_NNNNNN.bin image; not value-initialised, since zeroing tens of MiB per tree
  // costs as much as computing them (every byte, padding included, is written explicitly).
  std::unique_ptr<std::byte[]> file;
  size_t file_bytes = 0;
};

template <class T>
TreeBuildResult build_tree(const VoxelView<T>& v, const TreeBuildParams& p);

// The tree of a region whose voxels, apron included, all have one value: the file build_tree
// would write for it, byte for byte, without touching N^3D voxels.
template <class T>
TreeBuildResult build_uniform_tree(const TreeBuildParams& p, T value);

// Upper bound of the memory one build_tree call needs beyond its input voxels.
uint64_t tree_working_set_bytes(uint32_t n, uint32_t depth, size_t value_bytes);

}  // namespace bt
