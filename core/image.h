// SPDX-License-Identifier: Apache-2.0
#pragma once
// A linear-float RGBA image, row 0 at the top: what every renderer produces.
#include <glm/glm.hpp>
#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

namespace bt {

// ".png", ".exr", ...: how an image file's type is chosen (inline: the formats module shares it).
inline std::string image_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 floats per pixel, linear
  Image() = default;
  Image(int w, int h) : width(w), height(h), rgba(size_t(w) * size_t(h) * 4, 0.0f) {}
  glm::vec4 at(int x, int y) const {
    const float* p = &rgba[(size_t(y) * size_t(width) + size_t(x)) * 4];
    return {p[0], p[1], p[2], p[3]};
  }
  void set(int x, int y, glm::vec4 v) {
    float* p = &rgba[(size_t(y) * size_t(width) + size_t(x)) * 4];
    p[0] = v.r, p[1] = v.g, p[2] = v.b, p[3] = v.a;
  }
};

// By extension: .exr (linear half/float RGBA) or .png (sRGB 8-bit). Written to a temporary
// name and renamed, so a failed write never leaves a valid-looking image.
void write_image(const std::string& path, const Image& img);
Image read_image(const std::string& path);  // PNG is decoded from sRGB to linear
// The bytes a PNG of img holds: the composited colour in sRGB, 8 bits, opaque (RGBA, row 0 at
// the top). The viewer shows exactly these, so a screenshot equals bt-render's PNG.
std::vector<unsigned char> to_srgb8(const Image& img);
// Writes RGBA8 pixels (as to_srgb8 makes them; alpha dropped) as a PNG, via a temporary file.
void write_png8(const std::string& path, int width, int height, const std::vector<unsigned char>& rgba);

}  // namespace bt
