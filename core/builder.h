// SPDX-License-Identifier: Apache-2.0
#pragma once
// The out-of-core, parallel forest builder behind bt-build: reads the raw input one row of trees
// at a time (a slab of whole z-planes), builds the trees of the row concurrently with oneTBB,
// and writes into a temporary folder that is renamed into place only when complete.
#include <atomic>
#include <vector>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "build_group.h"
#include "forest.h"
#include "volume_reader.h"

namespace bt {

struct BuildOptions {
  uint32_t brick_size = 4;
  uint32_t depth = 0;               // 0: default_depth()
  double threshold = 0;             // 0: lossless
  std::optional<DType> out_type;    // default: the input type (float64 -> float32)
  int workers = 0;                  // 0: all cores
  uint64_t memory_limit = 0;        // 0: default_memory_limit()
  std::optional<double> nan_value;  // replace NaN/Inf by this; unset: reject them
  bool force = false;               // replace an existing forest (or an empty folder), nothing else
  std::vector<std::string> inputs;  // files read besides the volume (sidecar, header): never the output
  bool fsync = true;
  std::function<void(uint64_t done, uint64_t total)> progress;
  std::function<void(const std::string&)> log;
  // Called once per tree, from a builder thread, as soon as its files are complete in the
  // temporary folder (the TreeInfo's paths name them there): bt-view shows trees as they land.
  std::function<void(const TreeInfo&)> tree_done;
  // Called once every tree is written, before the folder is renamed into place: after it, the
  // paths tree_done gave are gone.
  std::function<void()> before_publish;
  const std::atomic<bool>* cancel = nullptr;  // set: the build stops as if interrupted
  // Several processes build this forest together (core/build_group.h), into the same output on
  // a shared filesystem; nullptr: this process alone. Rank 0 returns the whole build's report;
  // the others return one whose meta is only the layout. progress counts this rank's share.
  BuildGroup* group = nullptr;
};

struct BuildReport {
  ForestMeta meta;
  double seconds = 0;
  uint64_t input_bytes = 0;
  uint64_t memory_limit = 0, memory_estimate = 0;
  int workers = 0, concurrent_trees = 0;
  uint64_t clamped = 0, replaced = 0;  // voxels clamped by type conversion, NaN/Inf replaced
  uint64_t uniform_trees = 0;          // made from holes of a sparse input without reading them
};

// The largest D with N^D <= 256 (a tree of at most 256^3 voxels: 16 MiB of uint8, 64 MiB of
// float32 per tree in flight), but no deeper than needed for one tree to cover the volume.
uint32_t default_depth(uint32_t n, const Dims& dims);
uint64_t default_memory_limit();  // a quarter of physical memory

// The forest a build of `in` will make, known before reading a voxel: dims, types, N, D, tree
// size and grid, spacing, origin, threshold (value range, histogram and counts left zero).
// Throws bt::Error for options the builder refuses.
ForestMeta build_layout(const RawDesc& in, const BuildOptions& o);

BuildReport build_forest(const VolumeReader& input, const std::string& out_dir, const BuildOptions& opt);
// A headerless raw input of known dims and type.
BuildReport build_forest(const RawDesc& input, const std::string& out_dir, const BuildOptions& opt);

}  // namespace bt
