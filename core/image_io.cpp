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

namespace {
void write_atomic(const std::string& path, OIIO::ImageBuf& out) {
  const std::string ext = lower_ext(path);
  const std::string tmp = path + ".partial" + ext;
  if (!out.write(tmp)) {
    std::remove(tmp.c_str());
    fail(path, "cannot write image (" + out.geterror() + ")");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) fail(path, "cannot rename image into place (" + ec.message() + ")");
}
}  // namespace

std::vector<unsigned char> to_srgb8(const Image& img) {
  OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf src(spec, const_cast<float*>(img.rgba.data()));
  // The composited colour, opaque, in sRGB: PNG readers treat alpha as straight transparency,
  // which is not what our alpha (accumulated opacity over the background) means.
  const int rgb[3] = {0, 1, 2};
  OIIO::ImageBuf colour = OIIO::ImageBufAlgo::channels(src, 3, rgb);
  OIIO::ImageBuf out = OIIO::ImageBufAlgo::colorconvert(colour, "linear", "sRGB", false);
  if (out.has_error()) throw Error("image: colour conversion failed: " + out.geterror());
  std::vector<unsigned char> c(size_t(img.width) * size_t(img.height) * 3), rgba(size_t(img.width) * size_t(img.height) * 4);
  out.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::UINT8, c.data());
  for (size_t i = 0; i < size_t(img.width) * size_t(img.height); ++i) {
    rgba[4 * i] = c[3 * i];
    rgba[4 * i + 1] = c[3 * i + 1];
    rgba[4 * i + 2] = c[3 * i + 2];
    rgba[4 * i + 3] = 255;
  }
  return rgba;
}

void write_png8(const std::string& path, int width, int height, const std::vector<unsigned char>& rgba) {
  if (lower_ext(path) != ".png") fail(path, "not a .png name");
  if (rgba.size() != size_t(width) * size_t(height) * 4) fail(path, "pixel buffer does not match the image size");
  std::vector<unsigned char> c(size_t(width) * size_t(height) * 3);
  for (size_t i = 0; i < size_t(width) * size_t(height); ++i)
    for (int k = 0; k < 3; ++k) c[3 * i + size_t(k)] = rgba[4 * i + size_t(k)];
  OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
  OIIO::ImageBuf out(spec, c.data());
  write_atomic(path, out);
}

void write_image(const std::string& path, const Image& img) {
  const std::string ext = lower_ext(path);
  if (ext != ".png" && ext != ".exr") fail(path, "unknown image type (use .png or .exr)");
  if (ext == ".png") {
    write_png8(path, img.width, img.height, to_srgb8(img));
    return;
  }
  OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf src(spec, const_cast<float*>(img.rgba.data()));
  OIIO::ImageBuf out;
  out.copy(src);
  out.set_write_format(OIIO::TypeDesc::FLOAT);
  write_atomic(path, out);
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
