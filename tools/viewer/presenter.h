// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shows finished frames in a GLFW window through a Vulkan swapchain. It draws nothing itself:
// the renderer's image arrives as the sRGB bytes bt-render would write to a PNG and is copied
// into the swapchain image (scaled up on the host when the viewer renders at reduced resolution
// during motion). Its own instance and device, apart from the renderer's:
// the renderer stays headless and unchanged, and on lavapipe the hand-over is a memcpy.
#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

struct GLFWwindow;

namespace bt::view {

class Presenter {
 public:
  Presenter(GLFWwindow* window, const std::string& device, bool validation);
  ~Presenter();
  Presenter(const Presenter&) = delete;
  Presenter& operator=(const Presenter&) = delete;

  // Shows w x h RGBA8 sRGB pixels (row 0 at the top) stretched over the window. With capture,
  // the window's content as presented is kept for last_capture(). False when nothing could be
  // shown (the window is minimised); the swapchain follows resizes by itself.
  // An overlay (the viewer's panels) is recorded inside a render pass on the swapchain image after
  // the frame and its capture; capture_overlay keeps what the window shows with it too.
  using Overlay = std::function<void(VkCommandBuffer)>;
  bool present(const uint8_t* rgba, int w, int h, bool capture, const Overlay& overlay = {}, bool capture_overlay = false);
  const std::vector<uint8_t>& last_overlay_capture(int& w, int& h) const {
    w = cap_w_;
    h = cap_h_;
    return capture_ui_;
  }
  // What Dear ImGui's Vulkan backend needs to draw the overlay.
  struct Handles {
    VkInstance instance;
    VkPhysicalDevice physical;
    VkDevice device;
    uint32_t family;
    VkQueue queue;
    VkRenderPass render_pass;
    VkDescriptorPool descriptors;
    uint32_t image_count;
  };
  Handles overlay_handles();
  void submit_once(const std::function<void(VkCommandBuffer)>& record);
  void wait_idle();
  // RGBA8 of the last captured frame, the swapchain's size.
  const std::vector<uint8_t>& last_capture(int& w, int& h) const {
    w = cap_w_;
    h = cap_h_;
    return capture_;
  }
  int validation_messages() const { return messages_.load(); }
  std::string device_name() const { return device_name_; }

 private:
  void choose_format();
  void create_swapchain();
  VkFramebuffer framebuffer(uint32_t index);
  void destroy_swapchain();
  void ensure_upload(int w, int h);
  // A host-visible, coherent, mapped buffer (replacing what b held), and its release.
  void make_host_buffer(VkDeviceSize size, VkBufferUsageFlags usage, VkBuffer& b, VkDeviceMemory& m, void*& map);
  void free_host_buffer(VkBuffer& b, VkDeviceMemory& m, void*& map);
  VkDeviceMemory allocate(VkMemoryRequirements req, VkMemoryPropertyFlags want);

  GLFWwindow* window_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkSurfaceKHR surface_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t family_ = 0;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cb_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkSemaphore acquired_ = VK_NULL_HANDLE;
  std::vector<VkSemaphore> drawn_;  // one per swapchain image: a present may still wait on the last one
  std::string device_name_;

  VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  VkColorSpaceKHR color_space_ = VK_COLOR_SPACE_SRGB_NONLINEAR_KHR;
  bool can_overlay_ = false;
  bool bgra_ = false;
  bool can_capture_ = false;
  VkExtent2D extent_{0, 0};
  std::vector<VkImage> images_;
  std::vector<VkImageView> views_;  // for the overlay's framebuffers, made on first use
  std::vector<VkFramebuffer> framebuffers_;
  VkRenderPass overlay_pass_ = VK_NULL_HANDLE, overlay_capture_pass_ = VK_NULL_HANDLE;
  VkDescriptorPool descriptors_ = VK_NULL_HANDLE;

  // The frame at the window's size, in a host-visible buffer copied into the swapchain image.
  int up_w_ = 0, up_h_ = 0;
  VkBuffer upload_ = VK_NULL_HANDLE;
  VkDeviceMemory upload_mem_ = VK_NULL_HANDLE;
  void* upload_map_ = nullptr;

  VkBuffer readback_ = VK_NULL_HANDLE;
  VkDeviceMemory readback_mem_ = VK_NULL_HANDLE;
  void* readback_map_ = nullptr;
  std::vector<uint8_t> capture_, capture_ui_;
  VkBuffer readback_ui_ = VK_NULL_HANDLE;
  VkDeviceMemory readback_ui_mem_ = VK_NULL_HANDLE;
  void* readback_ui_map_ = nullptr;
  int cap_w_ = 0, cap_h_ = 0;

  std::atomic<int> messages_{0};
  friend VkBool32 VKAPI_CALL presenter_message(VkDebugUtilsMessageSeverityFlagBitsEXT, VkDebugUtilsMessageTypeFlagsEXT,
                                               const VkDebugUtilsMessengerCallbackDataEXT*, void*);
};

}  // namespace bt::view
