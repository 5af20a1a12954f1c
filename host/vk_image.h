// SPDX-License-Identifier: Apache-2.0
#pragma once
// The render target: a 2D RGBA32F storage image in device memory, kept in the GENERAL layout,
// that the shaders write with imageStore and read back (passes) with imageLoad, and that is
// copied into a mapped buffer for the host after the frame's last dispatch.
#include <vulkan/vulkan.h>

#include <cstdint>

#include "vk_buffer.h"
#include "vk_context.h"

namespace bt::vk {

class StorageImage {
 public:
  // Throws bt::Error naming the device's limit when the image is larger than it allows.
  StorageImage(Context& ctx, uint32_t width, uint32_t height);
  ~StorageImage();
  StorageImage(const StorageImage&) = delete;
  StorageImage& operator=(const StorageImage&) = delete;

  VkImageView view() const { return view_; }
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  // Waits for the shader's writes, copies the image row by row into `dst` (width * height
  // RGBA32F texels, mapped), and makes the copy visible to the host.
  void read_back(const Buffer& dst);

 private:
  Context& ctx_;
  uint32_t width_, height_;
  VkImage image_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkImageView view_ = VK_NULL_HANDLE;
};

}  // namespace bt::vk
