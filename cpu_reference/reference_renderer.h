// SPDX-License-Identifier: Apache-2.0
#pragma once
// The CPU reference renderer: SEMANTICS.md implemented plainly, over a dense volume (the truth)
// or a bricktree forest (with residency, LOD, neighbour reuse and culling). oneTBB over tiles.
#include "dense_volume.h"
#include "forest_sampler.h"
#include "image.h"
#include "scene.h"

namespace bt::ref {

struct RenderStats {
  uint64_t samples = 0, skipped = 0, rays = 0;
};

Image render_dense(const DenseVolume& v, const VolumeFrame& frame, const Scene& scene, RenderStats* stats = nullptr);
// residency == nullptr: every brick resident.
Image render_forest(const ForestData& f, const Scene& scene, const Residency* residency = nullptr, RenderStats* stats = nullptr);

// "Gold" for accuracy charts: rendered on the dense volume, no LOD, a quarter of the step.
Scene gold_scene(Scene s);

}  // namespace bt::ref
