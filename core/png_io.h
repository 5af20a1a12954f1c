// SPDX-License-Identifier: Apache-2.0
#pragma once
// 8-bit sRGB PNG files (libpng) and the sRGB transfer curve (IEC 61966-2-1).
#include <string>
#include <vector>

namespace bt {

float srgb_encode(float linear);    // [0, 1] linear -> [0, 1] sRGB, clamped
float srgb_decode(float encoded);   // [0, 1] sRGB -> linear
unsigned char srgb8(float linear);  // encoded and rounded to 8 bits
// Through a temporary name and a rename: a failed write never leaves a valid-looking file.
void write_png_rgb8(const std::string& path, int width, int height, const unsigned char* rgb);
// Any PNG as RGBA8 (grey, palette and 16-bit expanded or reduced by libpng).
std::vector<unsigned char> read_png_rgba8(const std::string& path, int& width, int& height);

}  // namespace bt
