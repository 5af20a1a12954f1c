// SPDX-License-Identifier: Apache-2.0
#include "image_compare.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "errors.h"

namespace bt {

ImageDiff compare_images(const Image& a, const Image& b, float tolerance) {
  if (a.width != b.width || a.height != b.height)
    throw Error("images differ in size: " + std::to_string(a.width) + "x" + std::to_string(a.height) + " vs " +
                std::to_string(b.width) + "x" + std::to_string(b.height));
  ImageDiff d;
  double se = 0;
  float worst = -1;
  const size_t n = size_t(a.width) * size_t(a.height);
  for (size_t i = 0; i < n; ++i) {
    bool over = false;
    for (size_t c = 0; c < 4; ++c) {
      const float x = a.rgba[i * 4 + c], y = b.rgba[i * 4 + c];
      // NaN anywhere counts as an infinite difference.
      const float e = (std::isnan(x) || std::isnan(y)) ? std::numeric_limits<float>::infinity() : std::fabs(x - y);
      d.max_abs[c] = std::max(d.max_abs[c], e);
      d.mean_abs[c] += e;
      if (c < 3) se += double(e) * e;
      over |= e > tolerance;
      if (e > worst) worst = e, d.worst_x = int(i % size_t(a.width)), d.worst_y = int(i / size_t(a.width));
    }
    d.over_tolerance += over;
  }
  for (auto& m : d.mean_abs) m /= double(std::max<size_t>(n, 1));
  const double mse = se / double(std::max<size_t>(3 * n, 1));
  d.rmse = std::sqrt(mse);
  d.psnr = mse > 0 ? 10.0 * std::log10(1.0 / mse) : std::numeric_limits<double>::infinity();
  return d;
}

Image difference_image(const Image& a, const Image& b, float scale) {
  compare_images(a, b, 0);  // size check
  Image out(a.width, a.height);
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const glm::vec4 p = a.at(x, y), q = b.at(x, y);
      float e = 0;
      for (int c = 0; c < 4; ++c) e = std::max(e, std::isnan(p[c]) || std::isnan(q[c]) ? INFINITY : std::fabs(p[c] - q[c]));
      const float u = std::clamp(e / scale, 0.0f, 1.0f);
      glm::vec3 col = e == 0         ? glm::vec3(0)
                      : u < 1.0f / 3 ? glm::vec3(0, 0, 0.3f + 2.1f * u)
                      : u < 2.0f / 3 ? glm::vec3(0, 3 * (u - 1.0f / 3), 1 - 3 * (u - 1.0f / 3))
                                     : glm::vec3(3 * (u - 2.0f / 3), 1 - 3 * (u - 2.0f / 3), 0);
      out.set(x, y, {col, 1.0f});
    }
  return out;
}

}  // namespace bt
