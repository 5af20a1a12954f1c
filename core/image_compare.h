// SPDX-License-Identifier: Apache-2.0
#pragma once
// Image differences in linear float: what bt-compare prints and what the differential tests assert.
#include <array>
#include <cstdint>

#include "image.h"

namespace bt {

struct ImageDiff {
  std::array<float, 4> max_abs{};  // per channel R, G, B, A
  std::array<double, 4> mean_abs{};
  double rmse = 0;               // over RGB
  double psnr = 0;               // dB, peak 1.0; infinite for identical images
  uint64_t over_tolerance = 0;   // pixels with any channel differing by more than the tolerance
  int worst_x = 0, worst_y = 0;  // pixel of the largest difference
};

ImageDiff compare_images(const Image& a, const Image& b, float tolerance);  // throws on size mismatch
// Largest channel difference per pixel in false colour: black 0, blue, green, yellow, red at >= scale.
Image difference_image(const Image& a, const Image& b, float scale);

}  // namespace bt
