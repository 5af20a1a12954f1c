#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <filesystem>

#include "errors.h"
#include "image.h"

namespace bt {
namespace {
std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
}  // namespace

void write_image(const std::string& path, const Image& img) {
  const std::string ext = lower_ext(path);
  if (ext != ".png" && ext != ".exr") fail(path, "unknown image type (use .png or .exr)");
  OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf src(spec, const_cast<float*>(img.rgba.data()));
  OIIO::ImageBuf out;
  if (ext == ".png") {
    // The composited colour, opaque, in sRGB: PNG readers treat alpha as straight transparency,
    // which is not what our alpha (accumulated opacity over the background) means.
    const int rgb[3] = {0, 1, 2};
    OIIO::ImageBuf colour = OIIO::ImageBufAlgo::channels(src, 3, rgb);
    out = OIIO::ImageBufAlgo::colorconvert(colour, "linear", "sRGB", false);
    if (out.has_error()) fail(path, "colour conversion failed: " + out.geterror());
    out.set_write_format(OIIO::TypeDesc::UINT8);
  } else {
    out.copy(src);
    out.set_write_format(OIIO::TypeDesc::FLOAT);
  }
  const std::string tmp = path + ".partial" + ext;
  if (!out.write(tmp)) {
    std::remove(tmp.c_str());
    fail(path, "cannot write image (" + out.geterror() + ")");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) fail(path, "cannot rename image into place (" + ec.message() + ")");
}

Image read_image(const std::string& path) {
  OIIO::ImageBuf in(path);
  if (!in.read(0, 0, true, OIIO::TypeDesc::FLOAT)) fail(path, "cannot read image (" + in.geterror() + ")");
  const auto& spec = in.spec();
  OIIO::ImageBuf lin = in;
  if (lower_ext(path) == ".png") {
    lin = OIIO::ImageBufAlgo::colorconvert(in, "sRGB", "linear", true);
    if (lin.has_error()) fail(path, "colour conversion failed: " + lin.geterror());
  }
  Image img(spec.width, spec.height);
  std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
  lin.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, px.data());
  for (size_t i = 0; i < size_t(spec.width) * spec.height; ++i)
    for (int c = 0; c < 4; ++c)
      img.rgba[i * 4 + size_t(c)] = c < spec.nchannels ? px[i * size_t(spec.nchannels) + size_t(c)] : (c == 3 ? 1.0f : 0.0f);
  return img;
}

}  // namespace bt
