// SPDX-License-Identifier: Apache-2.0
#pragma once
// Every input format behind one interface: what the volume is (dims, type, spacing, origin) and a
// slab reader that the builder and the dense loader call from several threads at once, so inputs
// larger than RAM stream a few planes at a time whatever their format.
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "raw_volume.h"

namespace bt {

class VolumeReader {
 public:
  virtual ~VolumeReader() = default;
  // dims, dtype (a type the builder converts from), spacing, origin; path is the input as named.
  const RawDesc& desc() const { return desc_; }
  // What was read, for messages: "NRRD, gzip", "NIfTI-1, int8 -> int16".
  const std::string& format() const { return format_; }
  // Rows [y0, y1) of plane z, x fastest, in host byte order and desc().dtype. Thread-safe.
  virtual void read_rows(int64_t z, int64_t y0, int64_t y1, void* dst) const = 0;
  // When every voxel of rows [y0, y1) of planes [z0, z1) is known to have one value without
  // reading them (the holes of a sparse file), that value; the builder then makes uniform trees
  // without reading or building them voxel by voxel.
  virtual std::optional<double> uniform_region(int64_t /*z0*/, int64_t /*z1*/, int64_t /*y0*/, int64_t /*y1*/) const {
    return std::nullopt;
  }
  // The user's word beats the file's (bt-build --spacing).
  void set_spacing(const std::array<double, 3>& s) { desc_.spacing = s; }
  void set_origin(const std::array<double, 3>& o) { desc_.origin = o; }

 protected:
  RawDesc desc_;
  std::string format_;
};

// Voxel types found in input files; those the builder does not take are widened exactly by the
// reader (int8 -> int16, int32/uint32 -> float64).
enum class SrcType { U8, I8, U16, I16, U32, I32, F32, F64 };
size_t src_type_size(SrcType t);
const char* src_type_name(SrcType t);
DType widened_type(SrcType t);  // the builder's type for a file's type, exact
// n values of type `from` (host byte order) -> widened_type(from) (or float64 when scaled).
void widen_values(SrcType from, const void* src, size_t n, DType to, void* dst, double scale = 1, double shift = 0);

// Where a header-plus-data format keeps its voxels (NRRD, MetaImage, NIfTI, raw).
struct FileLayout {
  std::string input;      // the file the user named (messages)
  std::string data_path;  // the file holding the voxels (may be input itself)
  SrcType type = SrcType::U8;
  bool big_endian = false;
  Dims dims{0, 0, 0};
  std::array<double, 3> spacing{1, 1, 1}, origin{0, 0, 0};
  // Uncompressed: the first voxel's byte offset in data_path; from_end: the voxels are the file's
  // last bytes (NRRD "byte skip: -1", MetaImage "HeaderSize = -1").
  uint64_t offset = 0;
  bool from_end = false;
  // Compressed (gzip or zlib, detected): the stream starts at stream_offset in data_path and the
  // voxels start `offset` bytes into what it inflates to.
  bool compressed = false;
  uint64_t stream_offset = 0;
  double scale = 1, shift = 0;  // value = scale * stored + shift (NIfTI scl_slope/scl_inter)
  std::string format;           // for messages
};

// Decompression writes a nameless temporary file first (progress reported, interruptible), so
// the builder's slab reads stay random-access: RAM use stays that of one slab.
using ReadProgress = std::function<void(uint64_t done, uint64_t total)>;
std::unique_ptr<VolumeReader> open_layout(const FileLayout& l, const ReadProgress& progress = {});
// A raw input whose dims and type are known (sidecar, file name or options); its size is checked.
std::unique_ptr<VolumeReader> open_raw(const RawDesc& d, const std::string& format = "raw");

}  // namespace bt
