// The formats module's entry points (core/module.h, core/module_api.h): OpenImageIO's image
// files other than PNG, and the TIFF and HDF5 volume readers.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <filesystem>

#include "errors.h"
#include "formats_module.h"
#include "image_limits.h"
#include "module_api.h"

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
  {
    // The header first: its declared size is checked before any pixel is allocated.
    auto probe = OIIO::ImageInput::open(path);
    if (!probe) bt::fail(path, "cannot read image (" + OIIO::geterror() + ")");
    const OIIO::ImageSpec& s = probe->spec();
    std::error_code ec;
    const uint64_t bytes = std::filesystem::file_size(path, ec);
    const uint64_t w = s.width > 0 ? uint64_t(s.width) : 0, h = s.height > 0 ? uint64_t(s.height) : 0;
    if (s.nchannels < 1 || s.nchannels > 64 || s.depth != 1) bt::fail(path, "is not a 2D image with 1 to 64 channels");
    bt::check_declared_image_size(path, w, h, ec ? 0 : bytes);
  }
  OIIO::ImageBuf in(path);
  if (!in.read(0, 0, true, OIIO::TypeDesc::FLOAT)) bt::fail(path, "cannot read image (" + in.geterror() + ")");
  const auto& spec = in.spec();
  img = bt::Image(spec.width, spec.height);
  std::vector<float> px(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
  in.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, px.data());
  for (size_t i = 0; i < size_t(spec.width) * size_t(spec.height); ++i)
    for (int c = 0; c < 4; ++c)
      img.rgba[i * 4 + size_t(c)] = c < spec.nchannels ? px[i * size_t(spec.nchannels) + size_t(c)] : (c == 3 ? 1.0f : 0.0f);
}

}  // extern "C"
