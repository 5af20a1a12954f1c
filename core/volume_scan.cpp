// SPDX-License-Identifier: Apache-2.0
#include "volume_scan.h"
#include "parallel.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <vector>

#include "errors.h"
#include "value_keys.h"

namespace bt {
namespace {

template <class Src, class T>
VolumeScan scan_typed(const VolumeReader& r, std::optional<double> nan_value) {
  const RawDesc& d = r.desc();
  const size_t plane = size_t(d.dims[0]) * size_t(d.dims[1]);
  struct Local {
    std::vector<uint64_t> keys = std::vector<uint64_t>(65536, 0);
    double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
    uint64_t replaced = 0;
    uint64_t bad = std::numeric_limits<uint64_t>::max();
    double bad_value = 0;
  };
  PerThread<Local> locals;
  bt::parallel_for(int64_t(0), d.dims[2], [&](int64_t z) {
    Local& l = locals.local();
    thread_local std::vector<Src> buf;
    buf.resize(plane);
    r.read_rows(z, 0, d.dims[1], buf.data());
    for (size_t i = 0; i < plane; ++i) {
      T v = T(buf[i]);
      if constexpr (std::is_floating_point_v<T>) {
        if (!std::isfinite(v)) {
          if (!nan_value) {
            const uint64_t at = uint64_t(z) * plane + i;
            if (at < l.bad) l.bad = at, l.bad_value = double(buf[i]);
            continue;
          }
          v = T(*nan_value);
          ++l.replaced;
        }
      }
      ++l.keys[hist_key(v)];
      l.lo = std::min(l.lo, double(v));
      l.hi = std::max(l.hi, double(v));
    }
  });
  VolumeScan s;
  std::vector<uint64_t> keys(65536, 0);
  s.value_min = std::numeric_limits<double>::infinity();
  s.value_max = -s.value_min;
  uint64_t bad = std::numeric_limits<uint64_t>::max();
  double bad_value = 0;
  locals.each([&](const Local& l) {
    for (size_t k = 0; k < keys.size(); ++k) keys[k] += l.keys[k];
    s.value_min = std::min(s.value_min, l.lo);
    s.value_max = std::max(s.value_max, l.hi);
    s.replaced += l.replaced;
    if (l.bad < bad) bad = l.bad, bad_value = l.bad_value;
  });
  if (bad != std::numeric_limits<uint64_t>::max()) {
    const uint64_t x = bad % uint64_t(d.dims[0]), y = (bad / uint64_t(d.dims[0])) % uint64_t(d.dims[1]), z = bad / plane;
    fail(d.path, std::string(std::isnan(bad_value) ? "NaN" : "infinite value") + " at voxel (" + std::to_string(x) + ", " +
                     std::to_string(y) + ", " + std::to_string(z) + "); use --nan-value V to replace NaN/Inf");
  }
  s.histogram = histogram_of_keys<T>(keys, s.value_min, s.value_max);
  return s;
}

}  // namespace

VolumeScan scan_volume(const VolumeReader& r, std::optional<double> nan_value) {
  if (nan_value && !std::isfinite(*nan_value)) fail("", "--nan-value must be finite");
  switch (r.desc().dtype) {
    case DType::UInt8: return scan_typed<uint8_t, uint8_t>(r, nan_value);
    case DType::UInt16: return scan_typed<uint16_t, uint16_t>(r, nan_value);
    case DType::Int16: return scan_typed<int16_t, int16_t>(r, nan_value);
    case DType::Float32: return scan_typed<float, float>(r, nan_value);
    case DType::Float64: return scan_typed<double, float>(r, nan_value);  // stored as float32, as the builder does
  }
  fail(r.desc().path, "unknown voxel type");
}

}  // namespace bt
