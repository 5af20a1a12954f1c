// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "errors.h"
#include "file_io.h"
#include "image.h"
#include "output_guard.h"
#include "module.h"
#include "module_api.h"
#include "png_io.h"

namespace bt {

std::vector<unsigned char> to_srgb8(const Image& img) {
  // The composited colour, opaque, in sRGB: PNG readers treat alpha as straight transparency,
  // which is not what our alpha (accumulated opacity over the background) means.
  const size_t n = size_t(img.width) * size_t(img.height);
  std::vector<unsigned char> rgba(n * 4);
  for (size_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < 3; ++c) rgba[4 * i + c] = srgb8(img.rgba[4 * i + c]);
    rgba[4 * i + 3] = 255;
  }
  return rgba;
}

void write_png8(const std::string& path, int width, int height, const std::vector<unsigned char>& rgba) {
  if (image_extension(path) != ".png") fail(path, "not a .png name");
  if (rgba.size() != size_t(width) * size_t(height) * 4) fail(path, "pixel buffer does not match the image size");
  std::vector<unsigned char> c(size_t(width) * size_t(height) * 3);
  for (size_t i = 0; i < size_t(width) * size_t(height); ++i)
    for (size_t k = 0; k < 3; ++k) c[3 * i + k] = rgba[4 * i + k];
  TempOutput t(path, {OutputKind::Image, false, {}});
  write_png_rgb8(t.temp(), width, height, c.data());
  t.publish();
}

void write_image(const std::string& path, const Image& img) {
  const std::string ext = image_extension(path);
  if (ext != ".png" && ext != ".exr") fail(path, "unknown image type (use .png or .exr)");
  if (ext == ".png") {
    write_png8(path, img.width, img.height, to_srgb8(img));
    return;
  }
  TempOutput t(path, {OutputKind::Image, false, {}});
  reinterpret_cast<bt_write_exr_fn*>(module_symbol("bt_write_exr", path))(t.temp(), img);
  t.publish();
}

Image read_image(const std::string& path) {
  require_regular_file(path);
  Image img;
  if (image_extension(path) != ".png") {
    reinterpret_cast<bt_read_image_fn*>(module_symbol("bt_read_image", path))(path, img);
    return img;
  }
  int w = 0, h = 0;
  const std::vector<unsigned char> px = read_png_rgba8(path, w, h);
  // The 256 possible codes decoded once: every pixel is one of them.
  float lin[256];
  for (int v = 0; v < 256; ++v) lin[v] = srgb_decode(float(v) / 255.0f);
  img = Image(w, h);
  for (size_t i = 0; i < size_t(w) * size_t(h); ++i) {
    for (size_t c = 0; c < 3; ++c) img.rgba[4 * i + c] = lin[px[4 * i + c]];
    img.rgba[4 * i + 3] = float(px[4 * i + 3]) / 255.0f;
  }
  return img;
}

}  // namespace bt
