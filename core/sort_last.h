// SPDX-License-Identifier: Apache-2.0
#pragma once
// Sort-last rendering across processes (mpirun bt-render, docs/MPI.md): the trees are split into
// K slabs along one axis of the tree grid, each process renders the samples of its slab's trees
// into a partial image over a black background (host: VulkanRenderer::set_owned_trees), and the
// partials are blended front to back by "over" in the order of their slabs along each pixel's
// ray. A slab is a box, so a ray crosses each one in one interval, and along one axis that order
// is the sign of the ray's direction on it.
#include <cstdint>
#include <vector>

#include "image.h"
#include "metadata.h"
#include "scene.h"

namespace bt {

struct SlabSplit {
  int axis = 0;                // of the tree grid
  std::vector<int64_t> first;  // K + 1 tree coordinates: slab r holds [first[r], first[r + 1])
  int slabs() const { return int(first.size()) - 1; }
  std::vector<bool> owned(const ForestMeta& m, int slab) const;  // per tree id
};

// K slabs of as equal a number of tree layers as can be along the tree grid's longest axis.
// Throws bt::Error when that axis has fewer than K layers of trees.
SlabSplit split_slabs(const ForestMeta& m, int k);

// The final image: partials[r] is slab r's (premultiplied colour, opacity), composited per pixel
// front to back over `background`, as the one-process march does (C + (1 - A) background, A).
// Early ray termination at `termination` (RenderParams::termination) applies between slabs: once
// the opacity in front reaches it, the slabs behind are left out, as the one-process ray leaves
// their samples out. (Within the slab where it is reached that slab's ray, which began at zero
// opacity, went on further: at most 1 - termination of the light differs.)
Image composite_slabs(const std::vector<Image>& partials, const SlabSplit& s, const Camera& camera, const VolumeFrame& frame,
                      glm::vec3 background, float termination = 1.0f);

}  // namespace bt
