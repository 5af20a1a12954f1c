// SPDX-License-Identifier: Apache-2.0
#pragma once
// A storage buffer: host-visible, coherent and mapped for its lifetime (on lavapipe, and any
// device whose memory is host-visible and device-local, this is the device's own memory), or
// device-local and unmapped, filled by transfers from a mapped one (host/brick_pool.h staging).
#include <vulkan/vulkan.h>

#include <cstddef>

#include "vk_context.h"

namespace bt::vk {

class Buffer {
 public:
  Buffer() = default;
  enum class Memory { Mapped, DeviceLocal };
  // Storage: bound as a storage buffer (or a texel buffer), at most maxStorageBufferRange.
  // Texel: only ever read through texel-buffer views, so only maxMemoryAllocationSize bounds it:
  // a brick pool's segments as large as one texel-buffer view may be (fewer segments, and the
  // shader picks among fewer: a pick costs a fetch from each segment on lavapipe).
  enum class Usage { Storage, Texel };
  Buffer(const Context& ctx, size_t bytes, Memory memory = Memory::Mapped, Usage usage = Usage::Storage);
  Buffer(Buffer&& o) noexcept { *this = std::move(o); }
  Buffer& operator=(Buffer&& o) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer() { reset(); }

  VkBuffer handle() const { return buffer_; }
  size_t size() const { return size_; }
  void* data() const { return mapped_; }  // null for Memory::DeviceLocal
  void upload(const void* src, size_t bytes, size_t offset = 0);

 private:
  void reset();
  VkDevice device_ = VK_NULL_HANDLE;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  size_t size_ = 0;
  void* mapped_ = nullptr;
};

}  // namespace bt::vk
