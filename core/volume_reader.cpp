// SPDX-License-Identifier: Apache-2.0
#include "volume_reader.h"

#include <zlib.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "errors.h"
#include "interrupt.h"
#include "raw_volume.h"

namespace bt {

namespace {

std::string dims_text(const Dims& d) { return std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]); }

DType stored_as(SrcType t, bool scaled) { return scaled ? DType::Float64 : widened_type(t); }

// Inflates [stream_offset, end) of `in` (gzip or zlib, concatenated members too), skips `skip`
// bytes of output and writes the next `want` bytes to `out`.
void inflate_to(const File& in, uint64_t stream_offset, uint64_t skip, uint64_t want, File& out, const ReadProgress& progress,
                const std::string& name) {
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK) fail(name, "cannot start zlib");
  struct End {
    z_stream* z;
    ~End() { inflateEnd(z); }
  } end{&zs};
  const uint64_t in_size = in.size();
  std::vector<unsigned char> ibuf(1 << 20), obuf(1 << 20);
  uint64_t pos = stream_offset, produced = 0, written = 0;
  const uint64_t total = skip + want;
  bool ended = false;
  while (written < want) {
    throw_if_interrupted();
    if (zs.avail_in == 0) {
      if (pos >= in_size) break;
      const size_t n = size_t(std::min<uint64_t>(ibuf.size(), in_size - pos));
      in.pread_exact(ibuf.data(), n, pos);
      pos += n;
      zs.next_in = ibuf.data();
      zs.avail_in = uInt(n);
    }
    if (ended) {  // another gzip member follows
      if (inflateReset(&zs) != Z_OK) fail(name, "cannot restart zlib");
      ended = false;
    }
    zs.next_out = obuf.data();
    zs.avail_out = uInt(obuf.size());
    const int r = inflate(&zs, Z_NO_FLUSH);
    if (r != Z_OK && r != Z_STREAM_END && r != Z_BUF_ERROR)
      fail(name, std::string("compressed data is corrupt (zlib: ") + (zs.msg ? zs.msg : "error") + ")");
    const uint64_t got = obuf.size() - zs.avail_out;
    // Copy the part of [produced, produced + got) that lies past the skipped bytes.
    const uint64_t from = std::max(produced, skip), to = std::min(produced + got, total);
    if (to > from) {
      out.write_all(obuf.data() + (from - produced), size_t(to - from));
      written += to - from;
      if (progress) progress(written, want);
    }
    produced += got;
    if (r == Z_STREAM_END) ended = true;
    if (r == Z_BUF_ERROR && zs.avail_in == 0 && pos >= in_size) break;
  }
  if (written < want)
    fail(name, "compressed data ends after " + std::to_string(produced) + " bytes; the header's dims and type need " +
                   std::to_string(total) + " (truncated file?)");
}

class LayoutReader final : public VolumeReader {
 public:
  LayoutReader(const FileLayout& l, const ReadProgress& progress) : type_(l.type), swap_(l.big_endian) {
    for (int a = 0; a < 3; ++a)
      if (l.dims[a] < 1) fail(l.input, "dims " + dims_text(l.dims) + " must be positive");
    const bool scaled = l.scale != 1 || l.shift != 0;
    if (!std::isfinite(l.scale) || !std::isfinite(l.shift)) fail(l.input, "value scaling is not finite");
    desc_.path = l.input;
    desc_.dims = l.dims;
    desc_.dtype = stored_as(l.type, scaled);
    desc_.spacing = l.spacing;
    desc_.origin = l.origin;
    scale_ = l.scale;
    shift_ = l.shift;
    convert_ = scaled || dtype_size(desc_.dtype) != src_type_size(l.type);
    format_ = l.format;
    if (convert_) format_ += std::string(", ") + src_type_name(l.type) + " -> " + std::string(dtype_name(desc_.dtype));
    const uint64_t bytes = checked_volume_bytes(l.dims, src_type_size(l.type), l.input);
    if (l.offset > uint64_t(INT64_MAX) - bytes)
      fail(l.input,
           "header offset " + std::to_string(l.offset) + " plus the data's " + std::to_string(bytes) + " bytes overflows");
    File data = File::open_read(l.data_path);
    if (l.compressed) {
      f_ = File::anonymous_temp(l.data_path + " inflated");
      inflate_to(data, l.stream_offset, l.offset, bytes, f_, progress, l.data_path);
      base_ = 0;
    } else {
      const uint64_t have = data.size();
      if (l.from_end) {
        if (have < bytes) fail(l.data_path, size_problem(have, bytes, l));
        base_ = have - bytes;
      } else {
        if (have != l.offset + bytes) fail(l.data_path, size_problem(have, l.offset + bytes, l));
        base_ = l.offset;
      }
      f_ = std::move(data);
    }
  }

  std::optional<double> uniform_region(int64_t z0, int64_t z1, int64_t y0, int64_t y1) const override {
    const uint64_t row = uint64_t(desc_.dims[0]) * src_type_size(type_);
    for (int64_t z = z0; z < z1; ++z) {
      const uint64_t off = base_ + (uint64_t(z) * uint64_t(desc_.dims[1]) + uint64_t(y0)) * row;
      if (!f_.is_hole(off, uint64_t(y1 - y0) * row)) return std::nullopt;
    }
    return convert_ ? scale_ * 0.0 + shift_ : 0.0;  // holes read as zero bytes
  }

  void read_rows(int64_t z, int64_t y0, int64_t y1, void* dst) const override {
    const size_t es = src_type_size(type_);
    const uint64_t row = uint64_t(desc_.dims[0]) * es;
    const uint64_t off = base_ + (uint64_t(z) * uint64_t(desc_.dims[1]) + uint64_t(y0)) * row;
    const size_t n = size_t(uint64_t(y1 - y0) * row);
    std::vector<unsigned char> tmp;
    auto* b = static_cast<unsigned char*>(dst);
    if (convert_) {
      tmp.resize(n);
      b = tmp.data();
    }
    f_.pread_exact(b, n, off);
    if (swap_ && es > 1)
      for (size_t i = 0; i < n; i += es) std::reverse(b + i, b + i + es);
    if (!convert_) return;
    widen_values(type_, b, n / es, desc_.dtype, dst, scale_, shift_);
  }

 private:
  static std::string size_problem(uint64_t have, uint64_t need, const FileLayout& l) {
    return "size " + std::to_string(have) + " bytes does not match dims " + dims_text(l.dims) + " " + src_type_name(l.type) +
           (l.offset ? " after a " + std::to_string(l.offset) + "-byte header" : std::string()) + " (" + std::to_string(need) +
           " bytes)";
  }

  File f_;
  uint64_t base_ = 0;
  SrcType type_;
  bool swap_, convert_ = false;
  double scale_ = 1, shift_ = 0;
};

SrcType src_of(DType t) {
  switch (t) {
    case DType::UInt8: return SrcType::U8;
    case DType::UInt16: return SrcType::U16;
    case DType::Int16: return SrcType::I16;
    case DType::Float32: return SrcType::F32;
    case DType::Float64: return SrcType::F64;
  }
  return SrcType::U8;
}

}  // namespace

std::unique_ptr<VolumeReader> open_layout(const FileLayout& l, const ReadProgress& progress) {
  return std::make_unique<LayoutReader>(l, progress);
}

std::unique_ptr<VolumeReader> open_raw(const RawDesc& d, const std::string& format) {
  FileLayout l;
  l.input = l.data_path = d.path;
  l.type = src_of(d.dtype);
  l.big_endian = d.big_endian;
  l.dims = d.dims;
  l.spacing = d.spacing;
  l.origin = d.origin;
  l.offset = d.header_bytes;
  l.format = format;
  return open_layout(l);
}

}  // namespace bt
