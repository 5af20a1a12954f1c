// SPDX-License-Identifier: Apache-2.0
#pragma once
// Numbers read from JSON into C++ types without nlohmann's silent conversions: a float (2.5,
// 1e30) where an integer belongs, a negative number for an unsigned field, or a value beyond
// the field's type is refused instead of truncated, wrapped or converted with undefined
// behaviour. Arrays and vectors are checked element by element.
#include <array>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

namespace bt {

template <class T, class Json>
bool json_fits(const Json& v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v.is_boolean();
  } else if constexpr (std::is_integral_v<T>) {
    if (v.is_number_unsigned()) return v.template get<uint64_t>() <= uint64_t(std::numeric_limits<T>::max());
    if (v.is_number_integer()) {
      const int64_t x = v.template get<int64_t>();
      if constexpr (std::is_unsigned_v<T>) return x >= 0 && uint64_t(x) <= uint64_t(std::numeric_limits<T>::max());
      else return x >= int64_t(std::numeric_limits<T>::min()) && x <= int64_t(std::numeric_limits<T>::max());
    }
    return false;
  } else if constexpr (std::is_floating_point_v<T>) {
    return v.is_number();
  } else {
    return true;  // strings and objects: nlohmann's own type checks suffice
  }
}

template <class E, size_t N, class Json>
bool json_fits_array(const Json& v) {
  if (!v.is_array() || v.size() != N) return false;
  for (const auto& e : v)
    if (!json_fits<E>(e)) return false;
  return true;
}

// json_fits for T itself, std::array<E, N> or std::vector<E>.
template <class T>
struct JsonShape {
  template <class Json>
  static bool ok(const Json& v) {
    return json_fits<T>(v);
  }
};
template <class E, size_t N>
struct JsonShape<std::array<E, N>> {
  template <class Json>
  static bool ok(const Json& v) {
    return json_fits_array<E, N>(v);
  }
};
template <class E>
struct JsonShape<std::vector<E>> {
  template <class Json>
  static bool ok(const Json& v) {
    if (!v.is_array()) return false;
    for (const auto& e : v)
      if (!json_fits<E>(e)) return false;
    return true;
  }
};

}  // namespace bt
