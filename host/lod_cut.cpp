// SPDX-License-Identifier: Apache-2.0
// The LOD cut (BrickPool::set_lod, RENDERING.md "LOD cut"): the shader's walk stops at a
// resident child whose bounding sphere projects to fewer than lod_pixels pixels (bricktree.comp
// descend, SEMANTICS.md "Fetching a voxel"). That decision depends on the brick and the view only, so it
// is made here once per brick and frame, in double with bounds far wider than the shader's float
// rounding: a brick that surely descends or surely stops is cut the same way by the shader, and
// a frame whose reachable bricks are all sure reads the tables written with the cut instead of
// walking with LOD, with the walks' image. Where no brick stops the frame is the one without LOD.
#include <bit>
#include <cmath>

#include "brick_pool.h"
#include "pool_walk.h"
#include "trace.h"

namespace bt::vk {

namespace {
enum class Decision { Descend, Stop, Unsure };

// The shader's projected_pixels(org, span) against lod_pixels. Its float operations, each exact
// to half an ulp, err by far less than the relative 1e-4 and the distance slack allowed here.
Decision decide(const gpu::FrameParams& fp, const int64_t org[3], int64_t span) {
  const double lod = double(fp.march[2]), s = double(span);
  double ext2 = 0, d2 = 0, scale = 0;
  for (int a = 0; a < 3; ++a) {
    const double spacing = double(fp.spacing[a]);
    const double c = double(fp.origin[a]) + (double(org[a]) + 0.5 * (s - 1.0)) * spacing;
    ext2 += (spacing * s) * (spacing * s);
    d2 += (c - double(fp.eye[a])) * (c - double(fp.eye[a]));
    scale += std::abs(c) + std::abs(double(fp.eye[a])) + std::abs(spacing * s);
  }
  const double radius = 0.5 * std::sqrt(ext2), height = double(fp.image[1]);
  double lo, hi;
  if (fp.dims[3] != 0) {
    lo = hi = 2.0 * radius / double(fp.march[3]) * height;
  } else {
    const double dist = std::sqrt(d2), slack = 1e-5 * scale;
    if (dist - slack <= radius * (1 + 1e-4))
      return dist + slack <= radius * (1 - 1e-4) ? Decision::Descend : Decision::Unsure;  // inside: infinity
    lo = radius * height / ((dist + slack) * double(fp.eye[3]));
    hi = radius * height / ((dist - slack) * double(fp.eye[3]));
  }
  if (lo * (1 - 1e-4) >= lod) return Decision::Descend;
  if (hi * (1 + 1e-4) < lod) return Decision::Stop;
  return Decision::Unsure;
}
}  // namespace

BrickPool::LodCut BrickPool::set_lod(const gpu::FrameParams* fp) {
  cut_active_ = false;
  if (!fp || !(fp->march[2] > 0)) return LodCut::None;
  const uint32_t nlog = uint32_t(std::countr_zero(meta_.brick_size));
  std::vector<uint8_t>& stop = lod_scratch_;  // kept between frames: no allocation per frame
  stop.assign(slots_.size(), 0);
  bool any = false, unsure = false;
  // Over every brick a walk can reach (walk_resident with no cut active): none below a stop.
  walk_resident([&](int32_t value_slot, int32_t, const int64_t org[3], uint32_t level) {
    if (unsure) return false;
    if (level == 0) return true;  // a root is never tested, only a child the walk steps into
    const Decision d = decide(*fp, org, meta_.tree_size >> (nlog * level));
    if (d == Decision::Unsure) unsure = true;
    if (d != Decision::Stop) return d == Decision::Descend;
    stop[size_t(value_slot)] = 1;
    any = true;
    return false;
  });
  if (unsure) return LodCut::Unsure;
  if (!any) return LodCut::None;
  // A new cut gets a new key for the tables written with it; the same cut as before keeps its key.
  if (stop != lod_stop_) {
    lod_stop_.swap(stop);
    ++cut_version_;
  }
  cut_active_ = true;
  return LodCut::Cut;
}

bool BrickPool::lod_stops(int32_t value_slot) const {
  return cut_active_ && size_t(value_slot) < lod_stop_.size() && lod_stop_[size_t(value_slot)] != 0;
}

}  // namespace bt::vk
