// SPDX-License-Identifier: Apache-2.0
#include "dense_volume.h"
#include "parallel.h"

#include <cstring>

namespace bt::ref {

DenseVolume load_dense(const RawDesc& d) { return load_dense(*open_raw(d)); }

DenseVolume load_dense(const VolumeReader& raw) {
  const RawDesc& d = raw.desc();
  DenseVolume out;
  out.dims = d.dims;
  out.v.resize(d.voxels());
  const size_t es = dtype_size(d.dtype);
  const size_t plane = size_t(d.dims[0] * d.dims[1]);
  bt::parallel_for(int64_t(0), d.dims[2], [&](int64_t z) {
    std::vector<unsigned char> buf(plane * es);
    raw.read_rows(z, 0, d.dims[1], buf.data());
    float* dst = out.v.data() + size_t(z) * plane;
    for (size_t i = 0; i < plane; ++i) {
      const unsigned char* p = buf.data() + i * es;
      switch (d.dtype) {
        case DType::UInt8: dst[i] = float(*p); break;
        case DType::UInt16: {
          uint16_t x;
          std::memcpy(&x, p, 2);
          dst[i] = float(x);
          break;
        }
        case DType::Int16: {
          int16_t x;
          std::memcpy(&x, p, 2);
          dst[i] = float(x);
          break;
        }
        case DType::Float32: std::memcpy(&dst[i], p, 4); break;
        case DType::Float64: {
          double x;
          std::memcpy(&x, p, 8);
          dst[i] = float(x);
          break;
        }
      }
    }
  });
  return out;
}

DenseVolume dense_from_forest(const Forest& f, int max_level) {
  DenseVolume out;
  out.dims = f.meta().dims;
  out.v.resize(size_t(out.dims[0] * out.dims[1] * out.dims[2]));
  for (int id = 0; id < f.num_trees(); ++id) {
    const TreeData t = f.load_tree(id);
    bt::parallel_for(int64_t(0), t.extent[2], [&](int64_t z) {
      for (int64_t y = 0; y < t.extent[1]; ++y)
        for (int64_t x = 0; x < t.extent[0]; ++x)
          out.at(t.origin[0] + x, t.origin[1] + y, t.origin[2] + z) = float(t.fetch(x, y, z, max_level));
    });
  }
  return out;
}

}  // namespace bt::ref
