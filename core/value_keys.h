// SPDX-License-Identifier: Apache-2.0
#pragma once
// 16-bit keys that order a stored type's values: a histogram of 65536 bins needs no first pass
// over the data to find its range (the builder's, and the stand-ins' of a live build).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "forest.h"

namespace bt {

template <class T>
uint16_t hist_key(T v) {
  if constexpr (std::is_same_v<T, uint8_t> || std::is_same_v<T, uint16_t>) return uint16_t(v);
  else if constexpr (std::is_same_v<T, int16_t>) return uint16_t(int32_t(v) + 32768);
  else {
    uint32_t u = std::bit_cast<uint32_t>(v);
    u = (u & 0x80000000u) ? ~u : (u | 0x80000000u);
    return uint16_t(u >> 16);
  }
}
template <class T>
double hist_key_value(uint16_t k) {
  if constexpr (std::is_same_v<T, uint8_t> || std::is_same_v<T, uint16_t>) return k;
  else if constexpr (std::is_same_v<T, int16_t>) return double(int32_t(k) - 32768);
  else {
    uint32_t u = uint32_t(k) << 16;
    u = (u & 0x80000000u) ? (u & 0x7fffffffu) : ~u;
    float f = std::bit_cast<float>(u);
    return std::isfinite(f) ? f : 0.0;
  }
}

// 256 bins over [lo, hi] from counts per key.
template <class T>
Histogram histogram_of_keys(const std::vector<uint64_t>& keys, double lo, double hi) {
  Histogram h;
  h.lo = lo;
  h.hi = hi;
  h.counts.assign(256, 0);
  const double w = (hi - lo) / 256.0;
  for (size_t key = 0; key < keys.size(); ++key) {
    if (!keys[key]) continue;
    const double v = hist_key_value<T>(uint16_t(key));
    const int b = w > 0 ? int(std::floor((v - lo) / w)) : 0;
    h.counts[size_t(std::clamp(b, 0, 255))] += keys[key];
  }
  return h;
}

}  // namespace bt
