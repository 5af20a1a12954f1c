// SPDX-License-Identifier: Apache-2.0
// Source value types and their conversion to stored types (volume_reader.h): pure functions,
// also compiled into the formats module (core/module.h).
#include <cstdint>
#include <cstring>

#include "volume_reader.h"

namespace bt {

size_t src_type_size(SrcType t) {
  switch (t) {
    case SrcType::U8:
    case SrcType::I8: return 1;
    case SrcType::U16:
    case SrcType::I16: return 2;
    case SrcType::U32:
    case SrcType::I32:
    case SrcType::F32: return 4;
    case SrcType::F64: return 8;
  }
  return 1;
}

const char* src_type_name(SrcType t) {
  static const char* names[] = {"uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64"};
  return names[int(t)];
}

namespace {

template <class S>
double load_as_double(const unsigned char* p) {
  S v;
  std::memcpy(&v, p, sizeof v);
  return double(v);
}

double load(SrcType t, const unsigned char* p) {
  switch (t) {
    case SrcType::U8: return load_as_double<uint8_t>(p);
    case SrcType::I8: return load_as_double<int8_t>(p);
    case SrcType::U16: return load_as_double<uint16_t>(p);
    case SrcType::I16: return load_as_double<int16_t>(p);
    case SrcType::U32: return load_as_double<uint32_t>(p);
    case SrcType::I32: return load_as_double<int32_t>(p);
    case SrcType::F32: return load_as_double<float>(p);
    case SrcType::F64: return load_as_double<double>(p);
  }
  return 0;
}

void store(DType t, double v, unsigned char* p) {
  switch (t) {
    case DType::UInt8: {
      uint8_t x = uint8_t(v);
      std::memcpy(p, &x, 1);
      break;
    }
    case DType::UInt16: {
      uint16_t x = uint16_t(v);
      std::memcpy(p, &x, 2);
      break;
    }
    case DType::Int16: {
      int16_t x = int16_t(v);
      std::memcpy(p, &x, 2);
      break;
    }
    case DType::Float32: {
      float x = float(v);
      std::memcpy(p, &x, 4);
      break;
    }
    case DType::Float64: std::memcpy(p, &v, 8); break;
  }
}

}  // namespace

DType widened_type(SrcType t) {
  switch (t) {
    case SrcType::U8: return DType::UInt8;
    case SrcType::I8:
    case SrcType::I16: return DType::Int16;
    case SrcType::U16: return DType::UInt16;
    case SrcType::F32: return DType::Float32;
    default: return DType::Float64;
  }
}

void widen_values(SrcType from, const void* src, size_t n, DType to, void* dst, double scale, double shift) {
  const size_t es = src_type_size(from), os = dtype_size(to);
  const auto* b = static_cast<const unsigned char*>(src);
  auto* o = static_cast<unsigned char*>(dst);
  for (size_t k = 0; k < n; ++k) store(to, scale * load(from, b + k * es) + shift, o + k * os);
}

}  // namespace bt
