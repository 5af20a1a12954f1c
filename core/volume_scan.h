// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the builder learns of a volume while it builds (value range, histogram, NaN/Inf), for a
// volume rendered as it is: a raw file and the forest built from it losslessly then get the same
// default scene, and NaN/Inf the same rule (refused with the voxel named, or replaced).
#include <optional>

#include "forest.h"
#include "volume_reader.h"

namespace bt {

struct VolumeScan {
  double value_min = 0, value_max = 0;  // over the values as a forest would store them
  Histogram histogram;                  // as forest.json's
  uint64_t replaced = 0;                // NaN/Inf voxels given nan_value
};

// Throws bt::Error naming the file and the first NaN/Inf voxel when nan_value is not given.
VolumeScan scan_volume(const VolumeReader& r, std::optional<double> nan_value);

}  // namespace bt
