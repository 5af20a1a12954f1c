// SPDX-License-Identifier: Apache-2.0
#include "sort_last.h"

#include <string>

#include "errors.h"
#include "render_math.h"

namespace bt {

std::vector<bool> SlabSplit::owned(const ForestMeta& m, int slab) const {
  std::vector<bool> o(size_t(m.num_trees()), false);
  const Dims& g = m.tree_grid;
  for (int64_t z = 0; z < g[2]; ++z)
    for (int64_t y = 0; y < g[1]; ++y)
      for (int64_t x = 0; x < g[0]; ++x) {
        const int64_t c = axis == 0 ? x : axis == 1 ? y : z;
        o[size_t(x + g[0] * (y + g[1] * z))] = c >= first[size_t(slab)] && c < first[size_t(slab) + 1];
      }
  return o;
}

SlabSplit split_slabs(const ForestMeta& m, int k) {
  SlabSplit s;
  const Dims& g = m.tree_grid;
  s.axis = g[1] > g[s.axis] ? 1 : 0;
  if (g[2] > g[s.axis]) s.axis = 2;
  const int64_t n = g[size_t(s.axis)];
  if (k < 1 || k > n)
    throw Error(std::to_string(k) + " processes cannot share " + std::to_string(n) + " layers of trees (the forest's grid is " +
                std::to_string(g[0]) + " x " + std::to_string(g[1]) + " x " + std::to_string(g[2]) + "): use at most " +
                std::to_string(n) + ", or build smaller trees (--depth)");
  for (int r = 0; r <= k; ++r) s.first.push_back(n * r / k);
  return s;
}

Image composite_slabs(const std::vector<Image>& partials, const SlabSplit& s, const Camera& camera, const VolumeFrame& frame,
                      glm::vec3 background, float termination) {
  const int k = s.slabs();
  if (int(partials.size()) != k)
    throw Error("composite: " + std::to_string(partials.size()) + " partial images for " + std::to_string(k) + " slabs");
  const int w = camera.width, h = camera.height;
  for (const Image& p : partials)
    if (p.width != w || p.height != h)
      throw Error("composite: a partial image is not " + std::to_string(w) + " x " + std::to_string(h));
  Image out(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool forward = rm::camera_ray(camera, frame, x, y).d[s.axis] >= 0.0f;
      glm::vec3 c(0.0f);
      float a = 0.0f;
      for (int i = 0; i < k && a < termination; ++i) {
        const glm::vec4 p = partials[size_t(forward ? i : k - 1 - i)].at(x, y);
        const float rest = 1.0f - a;
        c += rest * glm::vec3(p);
        a += rest * p.a;
      }
      const float rest = 1.0f - a;
      out.set(x, y, glm::vec4(c.r + rest * background.r, c.g + rest * background.g, c.b + rest * background.b, a));
    }
  return out;
}

}  // namespace bt
