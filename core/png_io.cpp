// SPDX-License-Identifier: Apache-2.0
// PNG through libpng's simplified API: the common output of every tool, without OpenImageIO's
// dependency tree (250 shared libraries, 0.2-0.4 s at each process start; core/plugin.h).
#include "png_io.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "errors.h"
#include "image_limits.h"

namespace bt {

float srgb_encode(float linear) {
  const float x = std::clamp(linear, 0.0f, 1.0f);  // NaN stays NaN: srgb8() writes it as 0
  return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}

float srgb_decode(float encoded) { return encoded <= 0.04045f ? encoded / 12.92f : std::pow((encoded + 0.055f) / 1.055f, 2.4f); }

unsigned char srgb8(float linear) {
  const float e = srgb_encode(linear);
  return std::isnan(e) ? 0 : static_cast<unsigned char>(std::lround(e * 255.0f));
}

void write_png_rgb8(const std::string& path, int width, int height, const unsigned char* rgb) {
  // The caller hands a temporary path of its own (bt::TempOutput) and publishes it.
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  img.width = png_uint_32(width);
  img.height = png_uint_32(height);
  img.format = PNG_FORMAT_RGB;
  // Speed over size: libpng's default filters and zlib level took 85 ms of a 1024x768 first
  // frame's 0.8 s (the image is the product a user waits for, not an archive).
  img.flags |= PNG_IMAGE_FLAG_FAST;
  if (!png_image_write_to_file(&img, path.c_str(), 0, rgb, 0, nullptr)) {
    const std::string why = img.message;
    png_image_free(&img);
    fail(path, "cannot write image (" + why + ")");
  }
}

std::vector<unsigned char> read_png_rgba8(const std::string& path, int& width, int& height) {
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&img, path.c_str())) fail(path, std::string("cannot read image (") + img.message + ")");
  std::error_code ec;
  const uint64_t bytes = std::filesystem::file_size(path, ec);
  try {
    check_declared_image_size(path, img.width, img.height, ec ? 0 : bytes);
  } catch (...) {
    png_image_free(&img);
    throw;
  }
  img.format = PNG_FORMAT_RGBA;
  std::vector<unsigned char> px(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, px.data(), 0, nullptr)) {
    const std::string why = img.message;
    png_image_free(&img);
    fail(path, "cannot read image (" + why + ")");
  }
  width = int(img.width);
  height = int(img.height);
  return px;
}

}  // namespace bt
