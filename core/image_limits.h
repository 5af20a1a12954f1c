// SPDX-License-Identifier: Apache-2.0
#pragma once
// Refuses an image file whose header declares more pixels than a tool ever makes (16384 per side)
// or than its bytes can hold at the best compression its format has (about 1000:1 at one bit per
// pixel), before any pixel memory is allocated. Inline: the formats module (EXR) uses it too.
#include <cstdint>
#include <string>

#include "errors.h"

namespace bt {

inline void check_declared_image_size(const std::string& path, uint64_t width, uint64_t height, uint64_t file_bytes,
                                      uint64_t channels = 1) {
  const std::string dims = std::to_string(width) + "x" + std::to_string(height);
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    fail(path, "declares " + dims + " pixels: an image must have 1 to 16384 pixels per side");
  if (width * height * channels / 8 > file_bytes * 1040 + 65536)
    fail(path, "declares " + dims + " pixels, more than its " + std::to_string(file_bytes) + " bytes can hold");
}

}  // namespace bt
