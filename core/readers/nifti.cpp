// SPDX-License-Identifier: Apache-2.0
// NIfTI-1 (https://nifti.nimh.nih.gov/nifti-1): a 348-byte binary header, in the data's byte
// order, then the voxels at vox_offset (.nii, or .nii.gz as one gzip stream), or a .hdr/.img
// pair. Values are scaled by scl_slope/scl_inter when the header asks for it. The orientation
// matrix is not applied: voxel axes render as stored, with the sform (else qform) translation
// as the origin.
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "errors.h"
#include "file_io.h"
#include "formats.h"

namespace bt::readers {
namespace {

constexpr size_t kHeader = 348;

template <class T>
T field(const unsigned char* h, size_t off, bool swap) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, h + off, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && lower(s.substr(s.size() - e.size())) == e;
}

void read_header(const std::string& path, bool gz, unsigned char* h) {
  if (!gz) {
    const File f = File::open_read(path);
    if (f.size() < kHeader)
      fail(path, "NIfTI file of " + std::to_string(f.size()) + " bytes is shorter than its 348-byte header");
    f.pread_exact(h, kHeader, 0);
    return;
  }
  require_regular_file(path);  // zlib opens by name: a FIFO would block it
  gzFile g = gzopen(path.c_str(), "rb");
  if (!g) fail(path, "cannot open");
  const int n = gzread(g, h, unsigned(kHeader));
  int err = 0;
  const char* msg = gzerror(g, &err);
  const std::string why = err != Z_OK && err != Z_STREAM_END ? std::string(msg) : "";
  gzclose(g);
  if (n != int(kHeader)) fail(path, "gzip stream ends before the 348-byte NIfTI header" + (why.empty() ? "" : " (" + why + ")"));
}

SrcType nifti_type(const std::string& path, int16_t code) {
  switch (code) {
    case 2: return SrcType::U8;
    case 4: return SrcType::I16;
    case 8: return SrcType::I32;
    case 16: return SrcType::F32;
    case 64: return SrcType::F64;
    case 256: return SrcType::I8;
    case 512: return SrcType::U16;
    case 768: return SrcType::U32;
  }
  fail(path, "NIfTI datatype " + std::to_string(code) + " is not supported (scalar 8/16/32-bit integers, float32, float64)");
}

}  // namespace

FileLayout nifti_layout(const std::string& path) {
  const bool gz = ends_with(path, ".gz");
  unsigned char h[kHeader];
  read_header(path, gz, h);
  int32_t sizeof_hdr;
  std::memcpy(&sizeof_hdr, h, 4);
  bool swap = false;
  if (sizeof_hdr != 348) {
    if (__builtin_bswap32(uint32_t(sizeof_hdr)) == 348) swap = true;
    else if (sizeof_hdr == 540 || __builtin_bswap32(uint32_t(sizeof_hdr)) == 540)
      fail(path, "NIfTI-2 is not supported (NIfTI-1 only)");
    else fail(path, "not a NIfTI-1 file (sizeof_hdr is " + std::to_string(sizeof_hdr) + ", not 348)");
  }
  const std::string magic(reinterpret_cast<const char*>(h + 344), 3);
  if (magic != "n+1" && magic != "ni1") fail(path, "not a NIfTI-1 file (magic is not n+1 or ni1)");
  FileLayout l;
  l.input = path;
  l.big_endian = swap ? std::endian::native == std::endian::little : std::endian::native == std::endian::big;
  const int16_t ndim = field<int16_t>(h, 40, swap);
  if (ndim < 2 || ndim > 7) fail(path, "NIfTI dim[0] " + std::to_string(ndim) + " is not 2..7");
  for (int a = 0; a < 3; ++a) l.dims[a] = a < ndim ? field<int16_t>(h, 42 + 2 * size_t(a), swap) : 1;
  for (int a = 3; a < ndim; ++a)
    if (field<int16_t>(h, 42 + 2 * size_t(a), swap) > 1)
      fail(path, "NIfTI time series and vector images are not supported (dim[" + std::to_string(a + 1) + "] > 1)");
  l.type = nifti_type(path, field<int16_t>(h, 70, swap));
  for (int a = 0; a < 3; ++a) {
    const float s = std::fabs(field<float>(h, 80 + 4 * size_t(a), swap));
    l.spacing[a] = std::isfinite(s) && s > 0 ? s : 1.0;
  }
  const float slope = field<float>(h, 112, swap), inter = field<float>(h, 116, swap);
  if (std::isfinite(slope) && slope != 0) {
    if (!std::isfinite(inter)) fail(path, "NIfTI scl_inter " + std::to_string(inter) + " is not finite");
    l.scale = slope;
    l.shift = inter;
  } else if (std::isinf(slope)) {
    fail(path, "NIfTI scl_slope is infinite");
  }
  const int16_t qform = field<int16_t>(h, 252, swap), sform = field<int16_t>(h, 254, swap);
  if (sform > 0)
    for (int a = 0; a < 3; ++a) l.origin[a] = field<float>(h, 280 + 16 * size_t(a) + 12, swap);
  else if (qform > 0)
    for (int a = 0; a < 3; ++a) l.origin[a] = field<float>(h, 268 + 4 * size_t(a), swap);
  const float vox_offset = field<float>(h, 108, swap);
  if (!(vox_offset >= 0 && vox_offset <= 9007199254740992.0) || vox_offset != std::floor(vox_offset))
    fail(path, "NIfTI vox_offset " + std::to_string(vox_offset) + " is not a whole number of bytes");
  if (magic == "ni1") {  // header and image in two files
    if (gz) fail(path, "gzipped .hdr/.img pairs are not supported");
    l.data_path = std::filesystem::path(path).replace_extension(".img").string();
    l.offset = uint64_t(vox_offset);
    l.format = "NIfTI-1, .hdr + .img";
  } else {
    if (vox_offset < kHeader) fail(path, "NIfTI vox_offset " + std::to_string(vox_offset) + " lies inside the header");
    l.data_path = path;
    l.offset = uint64_t(vox_offset);
    l.compressed = gz;
    l.format = gz ? "NIfTI-1, gzip" : "NIfTI-1";
  }
  if (l.scale != 1 || l.shift != 0) l.format += ", scaled";
  return l;
}

}  // namespace bt::readers
