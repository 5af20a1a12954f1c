// SPDX-License-Identifier: Apache-2.0
#pragma once
// The reference bricktree sampler (paper, Algorithms 2 and 4; SEMANTICS.md "Fetching a voxel"):
// per-corner traversal from the tree's root, stopping at non-resident bricks (the parent cell's
// average stands in, and the brick is requested) or where level of detail says the brick is small
// enough on screen. Written independently of the shader, on purpose.
#include <atomic>
#include <memory>
#include <vector>

#include "forest.h"
#include "scene.h"
#include "skip_rule.h"

namespace bt::ref {

struct ForestData {
  ForestMeta meta;
  std::vector<TreeData> trees;
  std::vector<std::vector<float>> values;  // per tree, every cell value as float (the sampling type)
  static ForestData load(const Forest& f);
  // Call after editing trees[].values (tests perturb bricks) to refresh the float copies.
  void refresh_values();
};

// Which Valuebricks are in the brick pool, and which the renderer asked for. Roots are always
// resident. Requests are recorded from many threads at once.
class Residency {
 public:
  explicit Residency(const ForestData& f, bool all_resident);
  bool resident(int tree, uint32_t brick) const { return brick == 0 || res_[size_t(tree)][brick] != 0; }
  void set_resident(int tree, uint32_t brick, bool r) { res_[size_t(tree)][brick] = r ? 1 : 0; }
  void request(int tree, uint32_t brick) const { req_[size_t(tree)][brick].store(1, std::memory_order_relaxed); }
  bool requested(int tree, uint32_t brick) const { return req_[size_t(tree)][brick].load(std::memory_order_relaxed) != 0; }
  size_t num_requested() const;
  void clear_requests();  // before a frame, to see what that frame asked for

 private:
  std::vector<std::vector<uint8_t>> res_;
  std::vector<std::unique_ptr<std::atomic<uint8_t>[]>> req_;
};

// Projected-size test of SEMANTICS.md: a brick's bounding sphere on screen, in pixels.
struct Lod {
  float lod_pixels = 0;
  Camera camera;
  VolumeFrame frame;
  // Diameter in pixels of the bounding sphere of the voxel box [org, org + span).
  float projected_pixels(const Dims& org, int64_t span) const;
};

// A position in a tree: a brick and the voxel region it covers.
struct Cursor {
  int tree = -1;
  uint32_t brick = 0;
  Dims org{};      // global voxel of the brick's first cell
  int64_t cs = 1;  // voxels per cell axis, a power of two
  int shift = 0;   // log2(cs)
  bool contains(int64_t x, int64_t y, int64_t z, uint32_t n) const {
    const int64_t span = cs * n;
    return x >= org[0] && y >= org[1] && z >= org[2] && x < org[0] + span && y < org[1] + span && z < org[2] + span;
  }
};

// A box in voxel space where every sample is known to have zero opacity.
struct SkipBox {
  Dims lo{}, hi{};  // voxel range [lo, hi) that both corners of every axis must lie in
};

class ForestSampler {
 public:
  ForestSampler(const ForestData& f, const Residency* residency, const Lod& lod, bool neighbour_reuse);
  const Dims& dims() const { return f_.meta.dims; }
  // With `stand_cells`, the voxels per axis of the cell the walk stopped in where that cell
  // stands in for a child brick (not resident, or cut by LOD), else 1.
  float fetch(int64_t x, int64_t y, int64_t z, Cursor* cursor, int64_t* stand_cells = nullptr) const;
  // The level step's sample spacing at p (RENDERING.md "Level step"): stand_cells of p's first
  // corner, floor(p) clamped to the volume.
  int64_t level_cells(glm::vec3 p) const;
  // The adaptive step's classes (step_class.h), per tree and brick; null: the option off.
  void set_step_classes(const std::vector<std::vector<uint8_t>>* classes) { classes_ = classes; }
  // Sample p's spacing in steps (SEMANTICS.md "Adaptive step"): the larger of the level step's
  // (with `level`) and 2^(class of the brick where the walk of p's first corner ends); and the
  // box of first corners that share it (the cell the walk ends in, or a brick of voxel cells).
  struct Spacing {
    int64_t cells = 1;
    Dims lo{}, hi{};
    bool holds(glm::vec3 q, const Dims& d) const;  // q's first corner (floor(q), clamped) in the box
  };
  Spacing spacing(glm::vec3 p, bool level) const;
  float sample(glm::vec3 p) const {
    float c[8];
    return sample(p, c);
  }
  // The sample, and its 8 corner values (rm::trilinear order) for gradient().
  float sample(glm::vec3 p, float c[8]) const;
  // v: the sample at p (what sample(p, c) returned), which forward differences subtract.
  glm::vec3 gradient(glm::vec3 p, const float c[8], float v, Gradient kind = Gradient::Central) const;
  // The coarsest brick on floor(p)'s path whose range the test skips and that holds all 8
  // corners of p.
  bool skip_box(glm::vec3 p, const SkipRule& test, SkipBox& box) const;

 private:
  // `stand`: false returned because the child exists but is not used (not resident, or LOD).
  bool descend(const Cursor& c, int64_t x, int64_t y, int64_t z, Cursor& child, float& value, bool* stand = nullptr) const;
  const ForestData& f_;
  const Residency* res_;
  Lod lod_;
  bool reuse_;
  uint32_t n_;
  int nlog_;  // log2(N)
  int64_t root_cs_;
  const std::vector<std::vector<uint8_t>>* classes_ = nullptr;
};

}  // namespace bt::ref
