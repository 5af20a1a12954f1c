// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace bt {

// Value types a forest may store (SEMANTICS.md); float64 exists only as an input type.
enum class DType : uint32_t { UInt8 = 0, UInt16 = 1, Int16 = 2, Float32 = 3, Float64 = 4 };

size_t dtype_size(DType t);
std::string_view dtype_name(DType t);
std::optional<DType> parse_dtype(std::string_view name);  // accepts uint8/u8/uchar, float/float32, ...
inline bool dtype_storable(DType t) { return t != DType::Float64; }
inline bool dtype_is_float(DType t) { return t == DType::Float32 || t == DType::Float64; }
double dtype_lowest(DType t);
double dtype_highest(DType t);

template <class T>
constexpr DType dtype_of();
template <>
constexpr DType dtype_of<uint8_t>() {
  return DType::UInt8;
}
template <>
constexpr DType dtype_of<uint16_t>() {
  return DType::UInt16;
}
template <>
constexpr DType dtype_of<int16_t>() {
  return DType::Int16;
}
template <>
constexpr DType dtype_of<float>() {
  return DType::Float32;
}
template <>
constexpr DType dtype_of<double>() {
  return DType::Float64;
}

// Calls f(T{}) with T the C++ type of a storable dtype.
template <class F>
decltype(auto) dispatch_storable(DType t, F&& f) {
  switch (t) {
    case DType::UInt8: return f(uint8_t{});
    case DType::UInt16: return f(uint16_t{});
    case DType::Int16: return f(int16_t{});
    default: return f(float{});
  }
}

}  // namespace bt
