// SPDX-License-Identifier: Apache-2.0
#pragma once
// A headless Vulkan compute context: instance (validation layer on request), one physical
// device (lavapipe by default, or chosen by name or index), one compute queue.
#include <vulkan/vulkan.h>

#include <algorithm>

#include <atomic>
#include <string>
#include <vector>

namespace bt::vk {

struct ContextOptions {
  bool validation = false;  // Khronos validation layer; its messages are counted (and printed)
  std::string device;       // "": prefer a CPU device (lavapipe); else an index or a name substring
};

class Context {
 public:
  explicit Context(const ContextOptions& o);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkDevice device() const { return device_; }
  VkPhysicalDevice physical() const { return physical_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return family_; }
  VkCommandPool command_pool() const { return pool_; }
  const VkPhysicalDeviceProperties& properties() const { return props_; }
  std::string device_name() const { return props_.deviceName; }
  // VkPhysicalDeviceMaintenance3Properties::maxMemoryAllocationSize: a buffer's own limit once
  // it is not bound as a storage buffer (Buffer::Usage::Texel).
  size_t max_allocation() const { return max_allocation_; }
  // The largest buffer one uniform texel-buffer view of texel_bytes texels can cover here:
  // maxTexelBufferElements texels, within one allocation.
  size_t max_texel_view_bytes(size_t texel_bytes) const {
    const size_t view = size_t(props_.limits.maxTexelBufferElements) * texel_bytes;
    return max_allocation_ ? std::min(view, max_allocation_) : view;
  }
  // Validation messages of severity warning or error seen so far.
  int validation_messages() const { return messages_.load(); }
  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }
  uint32_t memory_type(uint32_t bits, VkMemoryPropertyFlags want) const;

  // Records with f, submits, and waits.
  template <class F>
  void run_once(F&& f);
  void submit_and_wait(VkCommandBuffer cb);
  VkCommandBuffer begin_commands();

  static std::vector<std::string> list_devices();

 private:
  size_t max_allocation_ = 0;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties props_{};
  VkPhysicalDeviceMemoryProperties mem_{};
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t family_ = 0;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  std::atomic<int> messages_{0};
  friend VkBool32 VKAPI_CALL on_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT, VkDebugUtilsMessageTypeFlagsEXT,
                                                   const VkDebugUtilsMessengerCallbackDataEXT*, void*);
};

template <class F>
void Context::run_once(F&& f) {
  VkCommandBuffer cb = begin_commands();
  f(cb);
  submit_and_wait(cb);
}

}  // namespace bt::vk
