// SPDX-License-Identifier: Apache-2.0
#include "vk_buffer.h"

#include <cstring>
#include <utility>

#include "vk_check.h"

namespace bt::vk {

Buffer::Buffer(const Context& ctx, size_t bytes, Memory memory, Usage usage) : device_(ctx.device()), size_(bytes) {
  if (bytes == 0) bytes = 16;  // bindings must not be empty
  if (usage == Usage::Storage && bytes > ctx.properties().limits.maxStorageBufferRange)
    throw Error("Vulkan: a buffer of " + std::to_string(bytes) + " bytes exceeds maxStorageBufferRange (" +
                std::to_string(ctx.properties().limits.maxStorageBufferRange) + ") of " + ctx.device_name());
  if (ctx.max_allocation() && bytes > ctx.max_allocation())
    throw Error("Vulkan: a buffer of " + std::to_string(bytes) + " bytes exceeds maxMemoryAllocationSize (" +
                std::to_string(ctx.max_allocation()) + ") of " + ctx.device_name());
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = bytes;
  bi.usage = (usage == Usage::Storage ? VkBufferUsageFlags(VK_BUFFER_USAGE_STORAGE_BUFFER_BIT) : VkBufferUsageFlags(0)) |
             VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  BT_VK(vkCreateBuffer(device_, &bi, nullptr, &buffer_));
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_, buffer_, &req);
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex =
      memory == Memory::Mapped
          ? ctx.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT)
          : ctx.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  try {
    BT_VK(vkAllocateMemory(device_, &ai, nullptr, &memory_));
    BT_VK(vkBindBufferMemory(device_, buffer_, memory_, 0));
    if (memory == Memory::Mapped) BT_VK(vkMapMemory(device_, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_));
  } catch (...) {
    reset();
    throw;
  }
}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(device_, o.device_);
    std::swap(buffer_, o.buffer_);
    std::swap(memory_, o.memory_);
    std::swap(size_, o.size_);
    std::swap(mapped_, o.mapped_);
  }
  return *this;
}

void Buffer::upload(const void* src, size_t bytes, size_t offset) {
  if (offset + bytes > size_) throw Error("Vulkan: upload outside the buffer");
  if (!mapped_) throw Error("Vulkan: upload to an unmapped buffer (use a staging copy)");
  if (bytes) std::memcpy(static_cast<char*>(mapped_) + offset, src, bytes);
}

void Buffer::reset() {
  if (device_) {
    if (mapped_) vkUnmapMemory(device_, memory_);
    if (buffer_) vkDestroyBuffer(device_, buffer_, nullptr);
    if (memory_) vkFreeMemory(device_, memory_, nullptr);
  }
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
  size_ = 0;
}

}  // namespace bt::vk
