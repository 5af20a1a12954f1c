// SPDX-License-Identifier: Apache-2.0
#pragma once
// Stand-in roots for a forest whose build has not reached a tree yet (bt-view's background
// build): each root cell is the mean of the cell's voxels on one z-plane, the middle plane of the
// cell's layer. Reading one plane in S/N (1/64 of a volume at N = 4, S = 256) gives a coarse
// image of the whole volume before the first tree is built.
#include <vector>

#include "builder.h"
#include "forest.h"
#include "volume_reader.h"

namespace bt {

struct StandIns {
  std::vector<StandIn> roots;  // per tree id
  // Over the voxels read: the live forest's metadata until the real one exists.
  double value_min = 0, value_max = 0;
  Histogram histogram;
};

// `layout` from build_layout(in.desc(), o); o.nan_value as the build will use it (NaN/Inf are
// left out of the means when it is unset: the build itself reports them). Interruptible
// (o.cancel, SIGINT).
StandIns standin_roots(const VolumeReader& in, const ForestMeta& layout, const BuildOptions& o);

}  // namespace bt
