// SPDX-License-Identifier: Apache-2.0
#include "presenter.h"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "errors.h"
#include "vk_check.h"

namespace bt::view {

VkBool32 VKAPI_CALL presenter_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
                                      const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    static_cast<Presenter*>(user)->messages_++;
    std::fprintf(stderr, "vulkan validation (viewer): %s\n", data->pMessage);
  }
  return VK_FALSE;
}

namespace {

void barrier(VkCommandBuffer cb, VkImage img, VkImageLayout from, VkImageLayout to, VkAccessFlags src, VkAccessFlags dst,
             VkPipelineStageFlags src_stage = VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT,
             VkPipelineStageFlags dst_stage = VK_PIPELINE_STAGE_TRANSFER_BIT) {
  VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
  b.oldLayout = from;
  b.newLayout = to;
  b.srcAccessMask = src;
  b.dstAccessMask = dst;
  b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.image = img;
  b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  vkCmdPipelineBarrier(cb, src_stage, dst_stage, 0, 0, nullptr, 0, nullptr, 1, &b);
}

}  // namespace

Presenter::Presenter(GLFWwindow* window, const std::string& device, bool validation) : window_(window) {
  if (!glfwVulkanSupported()) throw Error("bt-view: GLFW finds no Vulkan loader");
  uint32_t next = 0;
  const char** wsi = glfwGetRequiredInstanceExtensions(&next);
  if (!wsi) throw Error("bt-view: this window system offers no Vulkan surface");
  std::vector<const char*> exts(wsi, wsi + next);
  const char* layer = "VK_LAYER_KHRONOS_validation";
  if (validation) exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "bt-view";
  app.apiVersion = VK_API_VERSION_1_1;
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  ci.enabledExtensionCount = uint32_t(exts.size());
  ci.ppEnabledExtensionNames = exts.data();
  if (validation) {
    ci.enabledLayerCount = 1;
    ci.ppEnabledLayerNames = &layer;
  }
  BT_VK(vkCreateInstance(&ci, nullptr, &instance_));
  try {
    if (validation) {
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
      if (!create) throw Error("Vulkan: vkCreateDebugUtilsMessengerEXT is missing");
      VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
      mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
      mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
      mi.pfnUserCallback = presenter_message;
      mi.pUserData = this;
      BT_VK(create(instance_, &mi, nullptr, &messenger_));
    }
    BT_VK(glfwCreateWindowSurface(instance_, window_, nullptr, &surface_));
    uint32_t n = 0;
    BT_VK(vkEnumeratePhysicalDevices(instance_, &n, nullptr));
    std::vector<VkPhysicalDevice> devs(n);
    BT_VK(vkEnumeratePhysicalDevices(instance_, &n, devs.data()));
    // As the renderer picks (host/vk_context.cpp): a CPU device unless told otherwise, and it
    // must be able to present to this window from a queue that can blit.
    std::string names;
    int pick = -1, fallback = -1;
    for (uint32_t i = 0; i < n; ++i) {
      VkPhysicalDeviceProperties p;
      vkGetPhysicalDeviceProperties(devs[i], &p);
      names += (i ? ", " : "") + std::to_string(i) + ": " + p.deviceName;
      const bool named = device.empty() || (device.find_first_not_of("0123456789") == std::string::npos
                                                ? std::to_string(i) == device
                                                : std::string(p.deviceName).find(device) != std::string::npos);
      if (!named) continue;
      uint32_t nq = 0;
      vkGetPhysicalDeviceQueueFamilyProperties(devs[i], &nq, nullptr);
      std::vector<VkQueueFamilyProperties> qf(nq);
      vkGetPhysicalDeviceQueueFamilyProperties(devs[i], &nq, qf.data());
      for (uint32_t q = 0; q < nq; ++q) {
        VkBool32 present = VK_FALSE;
        BT_VK(vkGetPhysicalDeviceSurfaceSupportKHR(devs[i], q, surface_, &present));
        if (!present || !(qf[q].queueFlags & VK_QUEUE_GRAPHICS_BIT)) continue;
        if (device.empty() && p.deviceType != VK_PHYSICAL_DEVICE_TYPE_CPU) {
          if (fallback < 0) fallback = int(i);
          break;
        }
        pick = int(i);
        family_ = q;
        break;
      }
      if (pick >= 0) break;
    }
    if (pick < 0 && fallback >= 0) {
      pick = fallback;
      uint32_t nq = 0;
      vkGetPhysicalDeviceQueueFamilyProperties(devs[size_t(pick)], &nq, nullptr);
      std::vector<VkQueueFamilyProperties> qf(nq);
      vkGetPhysicalDeviceQueueFamilyProperties(devs[size_t(pick)], &nq, qf.data());
      for (uint32_t q = 0; q < nq; ++q) {
        VkBool32 present = VK_FALSE;
        BT_VK(vkGetPhysicalDeviceSurfaceSupportKHR(devs[size_t(pick)], q, surface_, &present));
        if (present && (qf[q].queueFlags & VK_QUEUE_GRAPHICS_BIT)) {
          family_ = q;
          break;
        }
      }
    }
    if (pick < 0)
      throw Error("bt-view: no Vulkan device " + (device.empty() ? std::string() : "matching '" + device + "' ") +
                  "can present to this window; devices: " + (names.empty() ? "none" : names));
    physical_ = devs[size_t(pick)];
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(physical_, &props);
    device_name_ = props.deviceName;
    const float prio = 1.0f;
    VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qi.queueFamilyIndex = family_;
    qi.queueCount = 1;
    qi.pQueuePriorities = &prio;
    const char* swap_ext = VK_KHR_SWAPCHAIN_EXTENSION_NAME;
    VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    di.queueCreateInfoCount = 1;
    di.pQueueCreateInfos = &qi;
    di.enabledExtensionCount = 1;
    di.ppEnabledExtensionNames = &swap_ext;
    BT_VK(vkCreateDevice(physical_, &di, nullptr, &device_));
    // Lavapipe's graphics path (the panels) keeps process-wide state that it never frees; when
    // the loader unloads the driver at exit, LeakSanitizer sees that state as leaked. Keeping
    // the driver mapped until the process ends keeps it reachable (and changes nothing else).
    if (void* lvp = dlopen("libvulkan_lvp.so", RTLD_LAZY | RTLD_NOLOAD | RTLD_NODELETE)) dlclose(lvp);
    vkGetDeviceQueue(device_, family_, 0, &queue_);
    VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pi.queueFamilyIndex = family_;
    BT_VK(vkCreateCommandPool(device_, &pi, nullptr, &pool_));
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = pool_;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    BT_VK(vkAllocateCommandBuffers(device_, &ai, &cb_));
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    BT_VK(vkCreateFence(device_, &fi, nullptr, &fence_));
    VkSemaphoreCreateInfo si{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    BT_VK(vkCreateSemaphore(device_, &si, nullptr, &acquired_));
    create_swapchain();
  } catch (...) {
    this->~Presenter();
    throw;
  }
}

Presenter::~Presenter() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    free_host_buffer(upload_, upload_mem_, upload_map_);
    destroy_swapchain();
    free_host_buffer(readback_, readback_mem_, readback_map_);
    free_host_buffer(readback_ui_, readback_ui_mem_, readback_ui_map_);
    if (overlay_pass_) vkDestroyRenderPass(device_, overlay_pass_, nullptr);
    if (overlay_capture_pass_) vkDestroyRenderPass(device_, overlay_capture_pass_, nullptr);
    if (descriptors_) vkDestroyDescriptorPool(device_, descriptors_, nullptr);
    if (acquired_) vkDestroySemaphore(device_, acquired_, nullptr);
    if (fence_) vkDestroyFence(device_, fence_, nullptr);
    if (pool_) vkDestroyCommandPool(device_, pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
    device_ = VK_NULL_HANDLE;
  }
  if (surface_) vkDestroySurfaceKHR(instance_, surface_, nullptr);
  surface_ = VK_NULL_HANDLE;
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
    messenger_ = VK_NULL_HANDLE;
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
  instance_ = VK_NULL_HANDLE;
}

VkDeviceMemory Presenter::allocate(VkMemoryRequirements req, VkMemoryPropertyFlags want) {
  VkPhysicalDeviceMemoryProperties mp;
  vkGetPhysicalDeviceMemoryProperties(physical_, &mp);
  for (uint32_t i = 0; i < mp.memoryTypeCount; ++i)
    if ((req.memoryTypeBits & (1u << i)) && (mp.memoryTypes[i].propertyFlags & want) == want) {
      VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
      ai.allocationSize = req.size;
      ai.memoryTypeIndex = i;
      VkDeviceMemory m;
      BT_VK(vkAllocateMemory(device_, &ai, nullptr, &m));
      return m;
    }
  throw Error("bt-view: " + device_name_ + " has no memory type for the frame upload");
}

void Presenter::choose_format() {
  uint32_t nf = 0;
  BT_VK(vkGetPhysicalDeviceSurfaceFormatsKHR(physical_, surface_, &nf, nullptr));
  std::vector<VkSurfaceFormatKHR> formats(nf);
  BT_VK(vkGetPhysicalDeviceSurfaceFormatsKHR(physical_, surface_, &nf, formats.data()));
  // The bytes are already sRGB-encoded: a UNORM image passes them through untouched.
  VkSurfaceFormatKHR chosen =
      formats.empty() ? VkSurfaceFormatKHR{VK_FORMAT_B8G8R8A8_UNORM, VK_COLOR_SPACE_SRGB_NONLINEAR_KHR} : formats[0];
  for (const auto& f : formats)
    if ((f.format == VK_FORMAT_B8G8R8A8_UNORM || f.format == VK_FORMAT_R8G8B8A8_UNORM) &&
        f.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR) {
      chosen = f;
      break;
    }
  if (chosen.format != VK_FORMAT_B8G8R8A8_UNORM && chosen.format != VK_FORMAT_R8G8B8A8_UNORM &&
      chosen.format != VK_FORMAT_B8G8R8A8_SRGB && chosen.format != VK_FORMAT_R8G8B8A8_SRGB)
    throw Error("bt-view: the window offers no 8-bit RGBA swapchain format");
  format_ = chosen.format;
  color_space_ = chosen.colorSpace;
  bgra_ = format_ == VK_FORMAT_B8G8R8A8_UNORM || format_ == VK_FORMAT_B8G8R8A8_SRGB;
}

void Presenter::create_swapchain() {
  VkSurfaceCapabilitiesKHR caps;
  BT_VK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(physical_, surface_, &caps));
  int fw = 0, fh = 0;
  glfwGetFramebufferSize(window_, &fw, &fh);
  if (caps.currentExtent.width != UINT32_MAX) {
    extent_ = caps.currentExtent;
  } else {
    extent_.width = std::clamp(uint32_t(std::max(fw, 0)), caps.minImageExtent.width, caps.maxImageExtent.width);
    extent_.height = std::clamp(uint32_t(std::max(fh, 0)), caps.minImageExtent.height, caps.maxImageExtent.height);
  }
  if (extent_.width == 0 || extent_.height == 0) return;  // minimised: nothing to show
  if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
    throw Error("bt-view: the swapchain of " + device_name_ + " cannot be a copy target");
  can_capture_ = (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT) != 0;
  if (format_ == VK_FORMAT_UNDEFINED) choose_format();
  uint32_t nm = 0;
  BT_VK(vkGetPhysicalDeviceSurfacePresentModesKHR(physical_, surface_, &nm, nullptr));
  std::vector<VkPresentModeKHR> modes(nm);
  BT_VK(vkGetPhysicalDeviceSurfacePresentModesKHR(physical_, surface_, &nm, modes.data()));
  // A frame takes longer than a refresh here: waiting for vertical blank would only add latency.
  VkPresentModeKHR mode = VK_PRESENT_MODE_FIFO_KHR;
  for (auto m : modes)
    if (m == VK_PRESENT_MODE_MAILBOX_KHR || (m == VK_PRESENT_MODE_IMMEDIATE_KHR && mode == VK_PRESENT_MODE_FIFO_KHR)) mode = m;
  VkSwapchainCreateInfoKHR si{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
  si.surface = surface_;
  si.minImageCount = std::max(caps.minImageCount, 2u);
  if (caps.maxImageCount) si.minImageCount = std::min(si.minImageCount, caps.maxImageCount);
  si.imageFormat = format_;
  si.imageColorSpace = color_space_;
  si.imageExtent = extent_;
  si.imageArrayLayers = 1;
  si.imageUsage = VK_IMAGE_USAGE_TRANSFER_DST_BIT | (can_capture_ ? VK_IMAGE_USAGE_TRANSFER_SRC_BIT : 0) |
                  (caps.supportedUsageFlags & VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT);
  can_overlay_ = (caps.supportedUsageFlags & VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT) != 0;
  si.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  si.preTransform = caps.currentTransform;
  si.compositeAlpha = (caps.supportedCompositeAlpha & VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR)
                          ? VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR
                          : VkCompositeAlphaFlagBitsKHR(caps.supportedCompositeAlpha & -caps.supportedCompositeAlpha);
  si.presentMode = mode;
  si.clipped = VK_TRUE;
  BT_VK(vkCreateSwapchainKHR(device_, &si, nullptr, &swapchain_));
  uint32_t ni = 0;
  BT_VK(vkGetSwapchainImagesKHR(device_, swapchain_, &ni, nullptr));
  images_.resize(ni);
  BT_VK(vkGetSwapchainImagesKHR(device_, swapchain_, &ni, images_.data()));
  drawn_.assign(ni, VK_NULL_HANDLE);
  views_.assign(ni, VK_NULL_HANDLE);
  framebuffers_.assign(ni, VK_NULL_HANDLE);
  VkSemaphoreCreateInfo sc{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
  for (auto& d : drawn_) BT_VK(vkCreateSemaphore(device_, &sc, nullptr, &d));
}

void Presenter::destroy_swapchain() {
  for (auto f : framebuffers_)
    if (f) vkDestroyFramebuffer(device_, f, nullptr);
  for (auto v : views_)
    if (v) vkDestroyImageView(device_, v, nullptr);
  framebuffers_.clear();
  views_.clear();
  if (swapchain_) vkDestroySwapchainKHR(device_, swapchain_, nullptr);
  swapchain_ = VK_NULL_HANDLE;
  images_.clear();
  for (auto d : drawn_) vkDestroySemaphore(device_, d, nullptr);
  drawn_.clear();
}

void Presenter::make_host_buffer(VkDeviceSize size, VkBufferUsageFlags usage, VkBuffer& b, VkDeviceMemory& m, void*& map) {
  free_host_buffer(b, m, map);
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = size;
  bi.usage = usage;
  BT_VK(vkCreateBuffer(device_, &bi, nullptr, &b));
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_, b, &req);
  m = allocate(req, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
  BT_VK(vkBindBufferMemory(device_, b, m, 0));
  BT_VK(vkMapMemory(device_, m, 0, VK_WHOLE_SIZE, 0, &map));
}

void Presenter::free_host_buffer(VkBuffer& b, VkDeviceMemory& m, void*& map) {
  if (map) vkUnmapMemory(device_, m);
  if (b) vkDestroyBuffer(device_, b, nullptr);
  if (m) vkFreeMemory(device_, m, nullptr);
  b = VK_NULL_HANDLE;
  m = VK_NULL_HANDLE;
  map = nullptr;
}

void Presenter::ensure_upload(int w, int h) {
  if (w == up_w_ && h == up_h_ && upload_) return;
  make_host_buffer(VkDeviceSize(w) * VkDeviceSize(h) * 4, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, upload_, upload_mem_, upload_map_);
  up_w_ = w;
  up_h_ = h;
}

Presenter::Handles Presenter::overlay_handles() {
  if (format_ == VK_FORMAT_UNDEFINED) choose_format();
  if (!overlay_pass_) {
    // Two passes that differ only in the final layout (so one framebuffer serves both): the
    // image goes to the presentation engine, or first to a copy for the capture with panels.
    for (VkImageLayout final_layout : {VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL}) {
      VkAttachmentDescription at{};
      at.format = format_;
      at.samples = VK_SAMPLE_COUNT_1_BIT;
      at.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;  // the frame is already there
      at.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
      at.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
      at.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
      at.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
      at.finalLayout = final_layout;
      VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
      VkSubpassDescription sub{};
      sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
      sub.colorAttachmentCount = 1;
      sub.pColorAttachments = &ref;
      VkSubpassDependency dep{};
      dep.srcSubpass = VK_SUBPASS_EXTERNAL;
      dep.dstSubpass = 0;
      dep.srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
      dep.dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
      dep.srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
      dep.dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
      VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
      rp.attachmentCount = 1;
      rp.pAttachments = &at;
      rp.subpassCount = 1;
      rp.pSubpasses = &sub;
      rp.dependencyCount = 1;
      rp.pDependencies = &dep;
      BT_VK(vkCreateRenderPass(device_, &rp, nullptr,
                               final_layout == VK_IMAGE_LAYOUT_PRESENT_SRC_KHR ? &overlay_pass_ : &overlay_capture_pass_));
    }
    VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 8}};
    VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dp.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    dp.maxSets = 8;
    dp.poolSizeCount = 1;
    dp.pPoolSizes = sizes;
    BT_VK(vkCreateDescriptorPool(device_, &dp, nullptr, &descriptors_));
  }
  return {instance_, physical_,     device_,      family_,
          queue_,    overlay_pass_, descriptors_, uint32_t(std::max<size_t>(images_.size(), 3))};
}

VkFramebuffer Presenter::framebuffer(uint32_t index) {
  if (!framebuffers_[index]) {
    VkImageViewCreateInfo vi{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vi.image = images_[index];
    vi.viewType = VK_IMAGE_VIEW_TYPE_2D;
    vi.format = format_;
    vi.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    BT_VK(vkCreateImageView(device_, &vi, nullptr, &views_[index]));
    VkFramebufferCreateInfo fi{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
    fi.renderPass = overlay_pass_;
    fi.attachmentCount = 1;
    fi.pAttachments = &views_[index];
    fi.width = extent_.width;
    fi.height = extent_.height;
    fi.layers = 1;
    BT_VK(vkCreateFramebuffer(device_, &fi, nullptr, &framebuffers_[index]));
  }
  return framebuffers_[index];
}

void Presenter::submit_once(const std::function<void(VkCommandBuffer)>& record) {
  BT_VK(vkResetCommandBuffer(cb_, 0));
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  BT_VK(vkBeginCommandBuffer(cb_, &begin));
  record(cb_);
  BT_VK(vkEndCommandBuffer(cb_));
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb_;
  BT_VK(vkResetFences(device_, 1, &fence_));
  BT_VK(vkQueueSubmit(queue_, 1, &si, fence_));
  BT_VK(vkWaitForFences(device_, 1, &fence_, VK_TRUE, UINT64_MAX));
}

void Presenter::wait_idle() {
  if (device_) BT_VK(vkDeviceWaitIdle(device_));
}

bool Presenter::present(const uint8_t* rgba, int w, int h, bool capture, const Overlay& overlay, bool capture_overlay) {
  if (!swapchain_) {
    create_swapchain();
    if (!swapchain_) return false;
  }
  uint32_t index = 0;
  VkResult r = vkAcquireNextImageKHR(device_, swapchain_, UINT64_MAX, acquired_, VK_NULL_HANDLE, &index);
  if (r == VK_ERROR_OUT_OF_DATE_KHR) {
    BT_VK(vkDeviceWaitIdle(device_));
    destroy_swapchain();
    return false;  // the next call recreates it at the new size
  }
  if (r != VK_SUBOPTIMAL_KHR) BT_VK(r);
  // Scaled on the host, bilinear, into an upload of the window's size that is copied straight
  // into the swapchain image: no intermediate image and no blit (lavapipe leaked memory for every
  // scaled blit, seen under LeakSanitizer).
  const int ew = int(extent_.width), eh = int(extent_.height);
  ensure_upload(ew, eh);
  uint8_t* dst = static_cast<uint8_t*>(upload_map_);
  const int ri = bgra_ ? 2 : 0, bi = bgra_ ? 0 : 2;
  if (w == ew && h == eh) {
    for (size_t i = 0; i < size_t(w) * size_t(h); ++i) {
      dst[4 * i + 0] = rgba[4 * i + ri];
      dst[4 * i + 1] = rgba[4 * i + 1];
      dst[4 * i + 2] = rgba[4 * i + bi];
      dst[4 * i + 3] = 255;
    }
  } else {
    for (int y = 0; y < eh; ++y) {
      const float fy = std::clamp((float(y) + 0.5f) * float(h) / float(eh) - 0.5f, 0.0f, float(h - 1));
      const int y0 = int(fy), y1 = std::min(y0 + 1, h - 1);
      const float ty = fy - float(y0);
      for (int x = 0; x < ew; ++x) {
        const float fx = std::clamp((float(x) + 0.5f) * float(w) / float(ew) - 0.5f, 0.0f, float(w - 1));
        const int x0 = int(fx), x1 = std::min(x0 + 1, w - 1);
        const float tx = fx - float(x0);
        uint8_t* o = dst + 4 * (size_t(y) * size_t(ew) + size_t(x));
        for (int c = 0; c < 3; ++c) {
          const auto at = [&](int xx, int yy) { return float(rgba[4 * (size_t(yy) * size_t(w) + size_t(xx)) + size_t(c)]); };
          const float v = (at(x0, y0) * (1 - tx) + at(x1, y0) * tx) * (1 - ty) + (at(x0, y1) * (1 - tx) + at(x1, y1) * tx) * ty;
          o[c == 0 ? ri : c == 2 ? bi : 1] = uint8_t(std::lround(v));
        }
        o[3] = 255;
      }
    }
  }
  capture = capture && can_capture_;
  if (capture && (cap_w_ != int(extent_.width) || cap_h_ != int(extent_.height) || !readback_)) {
    make_host_buffer(VkDeviceSize(extent_.width) * extent_.height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT, readback_, readback_mem_,
                     readback_map_);
    cap_w_ = int(extent_.width);
    cap_h_ = int(extent_.height);
  }

  BT_VK(vkResetCommandBuffer(cb_, 0));
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  BT_VK(vkBeginCommandBuffer(cb_, &begin));
  const VkImage target = images_[index];
  barrier(cb_, target, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 0, VK_ACCESS_TRANSFER_WRITE_BIT);
  VkBufferImageCopy copy{};
  copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  copy.imageExtent = {extent_.width, extent_.height, 1};
  vkCmdCopyBufferToImage(cb_, upload_, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &copy);
  VkBufferImageCopy back{};
  back.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  back.imageExtent = {extent_.width, extent_.height, 1};
  VkImageLayout layout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
  VkAccessFlags access = VK_ACCESS_TRANSFER_WRITE_BIT;
  if (capture) {  // the renderer's image, before any overlay
    barrier(cb_, target, layout, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, access, VK_ACCESS_TRANSFER_READ_BIT);
    vkCmdCopyImageToBuffer(cb_, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_, 1, &back);
    layout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
    access = VK_ACCESS_TRANSFER_READ_BIT;
  }
  const bool draw_overlay = overlay && can_overlay_ && overlay_pass_;
  capture_overlay = capture_overlay && draw_overlay && can_capture_;
  if (draw_overlay) {
    barrier(cb_, target, layout, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, access,
            VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
            VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT);
    VkRenderPassBeginInfo rb{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
    rb.renderPass = capture_overlay ? overlay_capture_pass_ : overlay_pass_;
    rb.framebuffer = framebuffer(index);
    rb.renderArea = {{0, 0}, extent_};
    vkCmdBeginRenderPass(cb_, &rb, VK_SUBPASS_CONTENTS_INLINE);
    overlay(cb_);
    vkCmdEndRenderPass(cb_);
    if (capture_overlay) {
      if (!readback_ui_ || capture_ui_.size() != size_t(extent_.width) * extent_.height * 4)
        make_host_buffer(VkDeviceSize(extent_.width) * extent_.height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT, readback_ui_,
                         readback_ui_mem_, readback_ui_map_);
      barrier(cb_, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
              VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT, VK_ACCESS_TRANSFER_READ_BIT, VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
              VK_PIPELINE_STAGE_TRANSFER_BIT);
      vkCmdCopyImageToBuffer(cb_, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_ui_, 1, &back);
      barrier(cb_, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_ACCESS_TRANSFER_READ_BIT, 0);
    }
  } else {
    barrier(cb_, target, layout, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, access, 0);
  }
  BT_VK(vkEndCommandBuffer(cb_));
  const VkPipelineStageFlags wait_stage = VK_PIPELINE_STAGE_TRANSFER_BIT;
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.waitSemaphoreCount = 1;
  si.pWaitSemaphores = &acquired_;
  si.pWaitDstStageMask = &wait_stage;
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb_;
  si.signalSemaphoreCount = 1;
  si.pSignalSemaphores = &drawn_[index];
  BT_VK(vkResetFences(device_, 1, &fence_));
  BT_VK(vkQueueSubmit(queue_, 1, &si, fence_));
  // One frame in flight: the upload buffer and the readback are reused by the next call.
  BT_VK(vkWaitForFences(device_, 1, &fence_, VK_TRUE, UINT64_MAX));
  if (capture) {
    capture_.resize(size_t(cap_w_) * size_t(cap_h_) * 4);
    const uint8_t* src = static_cast<const uint8_t*>(readback_map_);
    for (size_t i = 0; i < size_t(cap_w_) * size_t(cap_h_); ++i) {
      capture_[4 * i + 0] = src[4 * i + (bgra_ ? 2 : 0)];
      capture_[4 * i + 1] = src[4 * i + 1];
      capture_[4 * i + 2] = src[4 * i + (bgra_ ? 0 : 2)];
      capture_[4 * i + 3] = 255;
    }
  }
  if (capture_overlay) {
    capture_ui_.resize(size_t(extent_.width) * extent_.height * 4);
    const uint8_t* src = static_cast<const uint8_t*>(readback_ui_map_);
    for (size_t i = 0; i < capture_ui_.size() / 4; ++i) {
      capture_ui_[4 * i + 0] = src[4 * i + (bgra_ ? 2 : 0)];
      capture_ui_[4 * i + 1] = src[4 * i + 1];
      capture_ui_[4 * i + 2] = src[4 * i + (bgra_ ? 0 : 2)];
      capture_ui_[4 * i + 3] = 255;
    }
  }
  VkPresentInfoKHR pi{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
  pi.waitSemaphoreCount = 1;
  pi.pWaitSemaphores = &drawn_[index];
  pi.swapchainCount = 1;
  pi.pSwapchains = &swapchain_;
  pi.pImageIndices = &index;
  r = vkQueuePresentKHR(queue_, &pi);
  if (r == VK_ERROR_OUT_OF_DATE_KHR || r == VK_SUBOPTIMAL_KHR) {
    BT_VK(vkDeviceWaitIdle(device_));
    destroy_swapchain();
  } else {
    BT_VK(r);
  }
  return true;
}

}  // namespace bt::view
