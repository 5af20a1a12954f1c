// SPDX-License-Identifier: Apache-2.0
#include "forest_sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "render_math.h"

namespace bt::ref {

ForestData ForestData::load(const Forest& f) {
  ForestData d;
  d.meta = f.meta();
  d.trees.reserve(size_t(f.num_trees()));
  for (int t = 0; t < f.num_trees(); ++t) d.trees.push_back(f.load_tree(t));
  d.refresh_values();
  return d;
}

void ForestData::refresh_values() {
  values.resize(trees.size());
  const uint32_t cells = meta.brick_size * meta.brick_size * meta.brick_size;
  for (size_t t = 0; t < trees.size(); ++t) {
    values[t].resize(trees[t].num_value_bricks() * cells);
    for (size_t b = 0; b < trees[t].num_value_bricks(); ++b)
      for (uint32_t c = 0; c < cells; ++c) values[t][b * cells + c] = float(trees[t].cell_value(uint32_t(b), c));
  }
}

Residency::Residency(const ForestData& f, bool all_resident) {
  for (const auto& t : f.trees) {
    res_.emplace_back(t.num_value_bricks(), all_resident ? 1 : 0);
    req_.emplace_back(new std::atomic<uint8_t>[t.num_value_bricks()]);
    for (size_t b = 0; b < t.num_value_bricks(); ++b) req_.back()[b].store(0);
  }
}

void Residency::clear_requests() {
  for (size_t t = 0; t < res_.size(); ++t)
    for (size_t b = 0; b < res_[t].size(); ++b) req_[t][b].store(0);
}

size_t Residency::num_requested() const {
  size_t n = 0;
  for (size_t t = 0; t < res_.size(); ++t)
    for (size_t b = 0; b < res_[t].size(); ++b) n += req_[t][b].load() != 0;
  return n;
}

float Lod::projected_pixels(const Dims& org, int64_t span) const {
  const float s = float(span);
  const glm::vec3 c_vox(float(org[0]) + 0.5f * (s - 1.0f), float(org[1]) + 0.5f * (s - 1.0f), float(org[2]) + 0.5f * (s - 1.0f));
  const glm::vec3 c = frame.to_world(c_vox);
  const glm::vec3 ext = frame.spacing * s;
  const float radius = 0.5f * std::sqrt(ext.x * ext.x + ext.y * ext.y + ext.z * ext.z);
  if (camera.orthographic) return 2.0f * radius / camera.ortho_height * float(camera.height);
  const glm::vec3 d = c - camera.eye;
  const float dist = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
  if (dist <= radius) return INFINITY;  // the eye is inside the sphere
  return radius * float(camera.height) / (dist * std::tan(0.5f * glm::radians(camera.fov_y)));
}

ForestSampler::ForestSampler(const ForestData& f, const Residency* residency, const Lod& lod, bool neighbour_reuse)
    : f_(f), res_(residency), lod_(lod), reuse_(neighbour_reuse), n_(f.meta.brick_size) {
  nlog_ = 0;
  while ((1u << nlog_) < n_) ++nlog_;
  root_cs_ = f.meta.tree_size / n_;
}

// One traversal step from brick c towards voxel (x,y,z): true and the child if the traversal may
// go on; false and the current cell's value otherwise.
bool ForestSampler::descend(const Cursor& c, int64_t x, int64_t y, int64_t z, Cursor& child, float& value, bool* stand) const {
  const TreeData& t = f_.trees[size_t(c.tree)];
  // Cell sizes are powers of two: shifts, not divisions, on the hottest path of the reference.
  const int64_t cx = (x - c.org[0]) >> c.shift, cy = (y - c.org[1]) >> c.shift, cz = (z - c.org[2]) >> c.shift;
  const uint32_t cell = uint32_t((cz << (2 * nlog_)) | (cy << nlog_) | cx);
  value = f_.values[size_t(c.tree)][(size_t(c.brick) << (3 * nlog_)) + cell];
  const int32_t ib = t.index_brick_of[c.brick];
  if (ib < 0) return false;
  const int32_t ch = t.index_bricks[(size_t(ib) << (3 * nlog_)) + cell];
  if (ch < 0) return false;
  child.tree = c.tree;
  child.brick = uint32_t(ch);
  child.org = {c.org[0] + (cx << c.shift), c.org[1] + (cy << c.shift), c.org[2] + (cz << c.shift)};
  child.cs = c.cs >> nlog_;
  child.shift = c.shift - nlog_;
  if (res_ && !res_->resident(c.tree, child.brick)) {
    res_->request(c.tree, child.brick);
    if (stand) *stand = true;
    return false;
  }
  if (lod_.lod_pixels > 0 && lod_.projected_pixels(child.org, c.cs) < lod_.lod_pixels) {
    if (stand) *stand = true;
    return false;
  }
  return true;
}

float ForestSampler::fetch(int64_t x, int64_t y, int64_t z, Cursor* cursor, int64_t* stand_cells) const {
  Cursor c;
  if (cursor && cursor->tree >= 0 && cursor->contains(x, y, z, n_)) {
    c = *cursor;  // same brick region: the path from the root to it is the same
  } else {
    const int64_t s = f_.meta.tree_size;
    const auto& g = f_.meta.tree_grid;
    c.tree = int(x / s + g[0] * (y / s + g[1] * (z / s)));
    c.brick = 0;
    c.org = {x / s * s, y / s * s, z / s * s};
    c.cs = root_cs_;
    c.shift = (int(f_.meta.depth) - 1) * nlog_;
  }
  float value = 0;
  Cursor child;
  bool stand = false;
  while (descend(c, x, y, z, child, value, &stand)) c = child;
  if (cursor) *cursor = c;
  if (stand_cells) *stand_cells = stand ? c.cs : 1;
  return value;
}

int64_t ForestSampler::level_cells(glm::vec3 p) const {
  const rm::Corners k = rm::corners_of(p, dims());
  int64_t cells = 1;
  fetch(k.i0[0], k.i0[1], k.i0[2], nullptr, &cells);
  return cells;
}

ForestSampler::Spacing ForestSampler::spacing(glm::vec3 p, bool level) const {
  const rm::Corners k = rm::corners_of(p, dims());
  Spacing s;
  Cursor c;
  fetch(k.i0[0], k.i0[1], k.i0[2], &c, &s.cells);
  if (!level) s.cells = 1;
  if (classes_) s.cells = std::max(s.cells, int64_t(1) << (*classes_)[size_t(c.tree)][c.brick]);
  for (int a = 0; a < 3; ++a) {
    // Every voxel of a cell, and of a brick of voxel cells, ends its walk in the same brick.
    s.lo[a] = c.cs == 1 ? c.org[a] : c.org[a] + (((k.i0[a] - c.org[a]) >> c.shift) << c.shift);
    s.hi[a] = s.lo[a] + (c.cs == 1 ? int64_t(n_) : c.cs);
  }
  return s;
}

bool ForestSampler::Spacing::holds(glm::vec3 q, const Dims& d) const {
  const rm::Corners k = rm::corners_of(q, d);
  for (int a = 0; a < 3; ++a)
    if (k.i0[a] < lo[a] || k.i0[a] >= hi[a]) return false;
  return true;
}

float ForestSampler::sample(glm::vec3 p, float c[8]) const {
  const rm::Corners k = rm::corners_of(p, dims());
  Cursor cur;
  Cursor* cp = reuse_ ? &cur : nullptr;
  for (int i = 0; i < 8; ++i) c[i] = fetch(k.x(i), k.y(i), k.z(i), cp);
  return rm::trilinear(c, p - k.floor_p);
}

glm::vec3 ForestSampler::gradient(glm::vec3 p, const float c[8], float v, Gradient kind) const {
  const rm::Corners k = rm::corners_of(p, dims());
  Cursor cur;
  Cursor* cp = reuse_ ? &cur : nullptr;
  return rm::gradient_of(kind, k, c, v, p - k.floor_p, dims(),
                         [&](int64_t x, int64_t y, int64_t z) { return fetch(x, y, z, cp); });
}

bool ForestSampler::skip_box(glm::vec3 p, const SkipRule& test, SkipBox& box) const {
  const Dims& d = dims();
  const rm::Corners k = rm::corners_of(p, d);
  const int64_t* i0 = k.i0;
  const int64_t* i1 = k.i1;
  Cursor c;
  const int64_t s = f_.meta.tree_size;
  const auto& g = f_.meta.tree_grid;
  c.tree = int(i0[0] / s + g[0] * (i0[1] / s + g[1] * (i0[2] / s)));
  c.org = {i0[0] / s * s, i0[1] / s * s, i0[2] / s * s};
  c.cs = root_cs_;
  c.shift = (int(f_.meta.depth) - 1) * nlog_;
  for (;;) {
    const TreeData& t = f_.trees[size_t(c.tree)];
    // Bricks below one that misses a corner miss it too.
    if (!c.contains(i1[0], i1[1], i1[2], n_)) return false;
    if (test.skip(t.ranges[2 * c.brick], t.ranges[2 * c.brick + 1])) {
      const int64_t span = c.cs * n_;
      for (int a = 0; a < 3; ++a) box.lo[a] = c.org[a], box.hi[a] = std::min(c.org[a] + span, d[a]);
      return true;
    }
    Cursor child;
    float value;
    if (!descend(c, i0[0], i0[1], i0[2], child, value)) return false;
    c = child;
  }
}

}  // namespace bt::ref
