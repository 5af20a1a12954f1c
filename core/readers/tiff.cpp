// SPDX-License-Identifier: Apache-2.0
// TIFF through OpenImageIO: a multi-page file (page k is plane z = k) or a folder of single-page
// files sorted by name (a microscope's or scanner's stack). Values are read in the file's own
// type and widened exactly here; OIIO's own conversion would rescale integers to the new range.
#include <sys/stat.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <filesystem>
#include <mutex>
#include <regex>

#include "errors.h"
#include "formats_module.h"

namespace bt::readers {
namespace {

namespace fs = std::filesystem;
using OIIO::TypeDesc;

SrcType tiff_type(const std::string& path, TypeDesc t) {
  switch (t.basetype) {
    case TypeDesc::UINT8: return SrcType::U8;
    case TypeDesc::INT8: return SrcType::I8;
    case TypeDesc::UINT16: return SrcType::U16;
    case TypeDesc::INT16: return SrcType::I16;
    case TypeDesc::UINT32: return SrcType::U32;
    case TypeDesc::INT32: return SrcType::I32;
    case TypeDesc::FLOAT: return SrcType::F32;
    case TypeDesc::DOUBLE: return SrcType::F64;
    default: fail(path, std::string("TIFF sample type ") + t.c_str() + " is not supported");
  }
}

TypeDesc oiio_type(SrcType t) {
  switch (t) {
    case SrcType::U8: return TypeDesc::UINT8;
    case SrcType::I8: return TypeDesc::INT8;
    case SrcType::U16: return TypeDesc::UINT16;
    case SrcType::I16: return TypeDesc::INT16;
    case SrcType::U32: return TypeDesc::UINT32;
    case SrcType::I32: return TypeDesc::INT32;
    case SrcType::F32: return TypeDesc::FLOAT;
    case SrcType::F64: return TypeDesc::DOUBLE;
  }
  return TypeDesc::UINT8;
}

// Pages announced by the writer: tifffile's {"shape": [Z, Y, X]} or ImageJ's "images=Z"; 0 if none.
int pages_announced(const std::string& d) {
  static const std::regex shape(R"re("shape"\s*:\s*\[\s*(\d+)\s*,\s*\d+\s*,\s*\d+\s*\])re");
  static const std::regex imagej(R"(images=(\d+))");
  std::smatch m;
  if ((std::regex_search(d, m, shape) || std::regex_search(d, m, imagej)) && m[1].length() <= 9) return std::stoi(m[1].str());
  return 0;
}

std::unique_ptr<OIIO::ImageInput> open_input(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) fail(path, "is not a regular file");
  auto in = OIIO::ImageInput::open(path);
  if (!in) fail(path, "cannot read as TIFF (" + OIIO::geterror() + ")");
  return in;
}

class TiffReader final : public VolumeReader {
 public:
  explicit TiffReader(const std::string& path) {
    desc_.path = path;
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
      for (const auto& e : fs::directory_iterator(path)) {
        const std::string ext = lower(e.path().extension().string());
        if (ext == ".tif" || ext == ".tiff") files_.push_back(e.path().string());
      }
      std::sort(files_.begin(), files_.end());
      if (files_.empty()) fail(path, "folder holds no .tif or .tiff files");
      format_ = "TIFF stack of " + std::to_string(files_.size()) + " files";
    } else {
      files_.push_back(path);
      format_ = "TIFF";
    }
    // Every page must have the first page's size, channel count and type.
    int pages = 0;
    for (const auto& f : files_) {
      auto in = open_input(f);
      const int expected = pages_announced(in->spec().get_string_attribute("ImageDescription"));
      int s = 0;
      for (; in->seek_subimage(s, 0); ++s, ++pages) {
        const OIIO::ImageSpec& sp = in->spec();
        const std::string where = f + (files_.size() == 1 ? " page " + std::to_string(s) : std::string());
        if (sp.nchannels != 1)
          fail(where, std::to_string(sp.nchannels) + " channels per pixel; only single-channel (scalar) TIFFs are volumes");
        if (sp.depth > 1) fail(where, "3-D TIFF tiles are not supported");
        const SrcType t = tiff_type(where, sp.format);
        if (pages == 0) {
          type_ = t;
          desc_.dims = {sp.width, sp.height, 0};
        } else if (sp.width != desc_.dims[0] || sp.height != desc_.dims[1] || t != type_) {
          fail(where, std::to_string(sp.width) + "x" + std::to_string(sp.height) + " " + src_type_name(t) +
                          " differs from the first page's " + std::to_string(desc_.dims[0]) + "x" +
                          std::to_string(desc_.dims[1]) + " " + src_type_name(type_));
        }
        if (files_.size() > 1 && s > 0) fail(f, "a stack's files must have one page each");
      }
      // A cut file ends its page chain early; libtiff says so only through this message.
      const std::string err = in->geterror();
      if (err.find("Failed to read directory") != std::string::npos)
        fail(f, "page " + std::to_string(s) + " unreadable (truncated file?): " + err);
      if (expected > 0 && expected != s)
        fail(f, "its description announces " + std::to_string(expected) + " pages, the file has " + std::to_string(s) +
                    " (truncated file?)");
    }
    if (pages == 0) fail(path, "no pages");
    desc_.dims[2] = pages;
    desc_.dtype = widened_type(type_);
    if (files_.size() > 1) format_ += ", one page each";
    else format_ += ", " + std::to_string(pages) + " pages";
  }

  void read_rows(int64_t z, int64_t y0, int64_t y1, void* dst) const override {
    const size_t es = src_type_size(type_);
    const bool widen = dtype_size(desc_.dtype) != es;
    const size_t n = size_t((y1 - y0) * desc_.dims[0]);
    std::vector<unsigned char> tmp(widen ? n * es : 0);
    void* target = widen ? tmp.data() : dst;
    const std::string& file = files_.size() == 1 ? files_[0] : files_[size_t(z)];
    const int sub = files_.size() == 1 ? int(z) : 0;
    {
      std::lock_guard lk(mu_);
      if (!in_ || open_ != file) {
        in_ = open_input(file);
        open_ = file;
      }
      if (!in_->read_scanlines(sub, 0, int(y0), int(y1), 0, 0, 1, oiio_type(type_), target))
        fail(file, "page " + std::to_string(sub) + " rows " + std::to_string(y0) + ".." + std::to_string(y1) + " unreadable (" +
                       in_->geterror() + ")");
    }
    if (widen) widen_values(type_, tmp.data(), n, desc_.dtype, dst);
  }

 private:
  std::vector<std::string> files_;
  SrcType type_ = SrcType::U8;
  mutable std::mutex mu_;
  mutable std::unique_ptr<OIIO::ImageInput> in_;
  mutable std::string open_;
};

}  // namespace

std::unique_ptr<VolumeReader> tiff_reader(const std::string& path) { return std::make_unique<TiffReader>(path); }

}  // namespace bt::readers
