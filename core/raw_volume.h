// SPDX-License-Identifier: Apache-2.0
#pragma once
// Headerless raw volumes (x fastest, then y, then z) and their JSON sidecars, the format of
// ../shared/data and of bt-extract's output.
#include <array>
#include <cstdint>
#include <string>

#include "dtype.h"
#include "file_io.h"
#include "forest.h"

namespace bt {

struct RawDesc {
  std::string path;
  Dims dims{0, 0, 0};
  DType dtype = DType::UInt8;
  bool big_endian = false;
  uint64_t header_bytes = 0;  // bytes to skip before the first voxel
  std::array<double, 3> spacing{1, 1, 1};
  std::array<double, 3> origin{0, 0, 0};
  uint64_t voxels() const { return uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]); }
  uint64_t bytes() const { return voxels() * dtype_size(dtype); }
};

std::string sidecar_path_for(const std::string& raw_path);  // a.raw -> a.json
// Fills dims/dtype/spacing/origin/byte order from a sidecar; raw path stays the caller's.
void read_sidecar(const std::string& json_path, RawDesc& d);
// Replaces only a sidecar (core/output_guard.h); force is the raw file's.
void write_sidecar(const std::string& json_path, const RawDesc& d, bool force = false);
// dims[0] * dims[1] * dims[2] * elem bytes, or bt::Error naming `where` if any dim is < 1 or the
// product does not fit in 63 bits.
uint64_t checked_volume_bytes(const Dims& dims, size_t elem, const std::string& where);
// The naming convention of public scientific-visualization datasets, NAME_XxYxZ_TYPE.raw (e.g.
// bonsai_256x256x256_uint8.raw): fills dims and dtype and returns true when the file name has it.
bool raw_desc_from_name(const std::string& raw_path, RawDesc& d);
// A raw input's description: its sidecar if there is one, else its file name; else an error
// naming both.
RawDesc describe_raw(const std::string& raw_path);

}  // namespace bt
