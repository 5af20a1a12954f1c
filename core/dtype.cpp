// SPDX-License-Identifier: Apache-2.0
#include "dtype.h"

#include <limits>

namespace bt {

size_t dtype_size(DType t) {
  switch (t) {
    case DType::UInt8: return 1;
    case DType::UInt16:
    case DType::Int16: return 2;
    case DType::Float32: return 4;
    case DType::Float64: return 8;
  }
  return 0;
}

std::string_view dtype_name(DType t) {
  switch (t) {
    case DType::UInt8: return "uint8";
    case DType::UInt16: return "uint16";
    case DType::Int16: return "int16";
    case DType::Float32: return "float32";
    case DType::Float64: return "float64";
  }
  return "?";
}

std::optional<DType> parse_dtype(std::string_view n) {
  if (n == "uint8" || n == "u8" || n == "uchar" || n == "unsigned char") return DType::UInt8;
  if (n == "uint16" || n == "u16" || n == "ushort" || n == "unsigned short") return DType::UInt16;
  if (n == "int16" || n == "i16" || n == "short") return DType::Int16;
  if (n == "float32" || n == "f32" || n == "float") return DType::Float32;
  if (n == "float64" || n == "f64" || n == "double") return DType::Float64;
  return std::nullopt;
}

double dtype_lowest(DType t) {
  switch (t) {
    case DType::UInt8:
    case DType::UInt16: return 0;
    case DType::Int16: return std::numeric_limits<int16_t>::lowest();
    case DType::Float32: return std::numeric_limits<float>::lowest();
    case DType::Float64: return std::numeric_limits<double>::lowest();
  }
  return 0;
}

double dtype_highest(DType t) {
  switch (t) {
    case DType::UInt8: return 255;
    case DType::UInt16: return 65535;
    case DType::Int16: return 32767;
    case DType::Float32: return std::numeric_limits<float>::max();
    case DType::Float64: return std::numeric_limits<double>::max();
  }
  return 0;
}

}  // namespace bt
