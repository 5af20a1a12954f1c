// SPDX-License-Identifier: Apache-2.0
#pragma once
// The dense volume as float32, for the ground-truth sampler of SEMANTICS.md.
#include <vector>

#include "forest.h"
#include "volume_reader.h"

namespace bt::ref {

struct DenseVolume {
  Dims dims{0, 0, 0};
  std::vector<float> v;  // x fastest
  float at(int64_t x, int64_t y, int64_t z) const { return v[size_t((z * dims[1] + y) * dims[0] + x)]; }
  float& at(int64_t x, int64_t y, int64_t z) { return v[size_t((z * dims[1] + y) * dims[0] + x)]; }
};

DenseVolume load_dense(const VolumeReader& r);  // any input type, converted by value
DenseVolume load_dense(const RawDesc& d);
// Every voxel reconstructed from the forest, stopping at max_level (-1: full resolution).
DenseVolume dense_from_forest(const Forest& f, int max_level = -1);

}  // namespace bt::ref
