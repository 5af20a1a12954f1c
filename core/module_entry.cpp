// SPDX-License-Identifier: Apache-2.0
// The formats module's entry points (core/module.h, core/module_api.h): OpenImageIO's image
// files other than PNG, and the TIFF and HDF5 volume readers.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "errors.h"
#include "formats_module.h"
#include "image_limits.h"
#include "module_api.h"

namespace {
// An EXR header's dataWindow, read by hand before OpenEXR sees the file: OpenEXR sizes its
// tables from it while opening, so a tiny file declaring a huge image would cost gigabytes first.
void check_exr_data_window(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return;  // OpenImageIO says why
  std::vector<unsigned char> b(65536);
  b.resize(std::fread(b.data(), 1, b.size(), f));
  std::fclose(f);
  if (b.size() < 8 || b[0] != 0x76 || b[1] != 0x2f || b[2] != 0x31 || b[3] != 0x01) return;
  size_t at = 8;
  const auto cstr = [&](std::string& out) {
    const size_t end = std::find(b.begin() + long(at), b.end(), 0) - b.begin();
    if (end >= b.size()) return false;
    out.assign(reinterpret_cast<const char*>(b.data() + at), end - at);
    at = end + 1;
    return true;
  };
  for (;;) {
    std::string name, type;
    if (!cstr(name) || name.empty() || !cstr(type) || at + 4 > b.size()) return;
    int32_t size = 0;
    std::memcpy(&size, b.data() + at, 4);
    at += 4;
    std::error_code ec;
    const uint64_t file_bytes = std::filesystem::file_size(path, ec);
    if (size < 0 || (!ec && at + uint64_t(size) > file_bytes))
      bt::fail(path, "EXR attribute " + bt::quote_for_message(name) + " declares " + std::to_string(size) +
                         " bytes, beyond the end of the file");
    if (at + size_t(size) > b.size()) return;  // beyond what was read: OpenEXR checks the rest
    if (name == "dataWindow" && type == "box2i" && size == 16) {
      int32_t box[4];
      std::memcpy(box, b.data() + at, 16);
      const int64_t w = int64_t(box[2]) - box[0] + 1, h = int64_t(box[3]) - box[1] + 1;
      std::error_code ec;
      const uint64_t bytes = std::filesystem::file_size(path, ec);
      bt::check_declared_image_size(path, w > 0 ? uint64_t(w) : 0, h > 0 ? uint64_t(h) : 0, ec ? 0 : bytes);
      return;
    }
    at += size_t(size);
  }
}
}  // namespace

extern "C" {

__attribute__((visibility("default"))) void bt_open_tiff(const std::string& path, std::unique_ptr<bt::VolumeReader>& out) {
  out = bt::readers::tiff_reader(path);
}

__attribute__((visibility("default"))) void bt_open_hdf5(const std::string& file, const std::string& dataset,
                                                         std::unique_ptr<bt::VolumeReader>& out) {
  out = bt::readers::hdf5_reader(file, dataset);
}

__attribute__((visibility("default"))) void bt_write_exr(const std::string& path, const bt::Image& img) {
  OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf src(spec, const_cast<float*>(img.rgba.data()));
  OIIO::ImageBuf out;
  out.copy(src);
  out.set_write_format(OIIO::TypeDesc::FLOAT);
  // The caller hands a temporary path of its own (bt::TempOutput) and publishes it.
  if (!out.write(path)) bt::fail(path, "cannot write image (" + out.geterror() + ")");
}

__attribute__((visibility("default"))) void bt_read_image(const std::string& path, bt::Image& img) {
  check_exr_data_window(path);
  // One ImageInput, no ImageCache: the header's declared size is checked before any pixel is
  // allocated, and nothing of the file is kept after the read.
  auto in = OIIO::ImageInput::open(path);
  if (!in) bt::fail(path, "cannot read image (" + OIIO::geterror() + ")");
  const OIIO::ImageSpec& s = in->spec();
  if (s.nchannels < 1 || s.nchannels > 64 || s.depth != 1) bt::fail(path, "is not a 2D image with 1 to 64 channels");
  std::error_code ec;
  const uint64_t bytes = std::filesystem::file_size(path, ec);
  const uint64_t w = s.width > 0 ? uint64_t(s.width) : 0, h = s.height > 0 ? uint64_t(s.height) : 0;
  // Every channel of every pixel must be held by the file's bytes at the best compression.
  bt::check_declared_image_size(path, w, h, ec ? 0 : bytes, uint64_t(s.nchannels));
  std::vector<float> px(size_t(w) * size_t(h) * size_t(s.nchannels));
  if (!in->read_image(0, 0, 0, s.nchannels, OIIO::TypeDesc::FLOAT, px.data()))
    bt::fail(path, "cannot read image (" + in->geterror() + ")");
  img = bt::Image(int(w), int(h));
  for (size_t i = 0; i < size_t(w) * size_t(h); ++i)
    for (int c = 0; c < 4; ++c)
      img.rgba[i * 4 + size_t(c)] = c < s.nchannels ? px[i * size_t(s.nchannels) + size_t(c)] : (c == 3 ? 1.0f : 0.0f);
}

}  // extern "C"
