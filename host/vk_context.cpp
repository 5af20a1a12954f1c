// SPDX-License-Identifier: Apache-2.0
#include "vk_context.h"

#if defined(__SANITIZE_ADDRESS__)
#include <dlfcn.h>
#endif

#include <cstdio>
#include <cstring>

#include "vk_check.h"

namespace bt::vk {

const char* result_name(VkResult r) {
  switch (r) {
    // clang-format off
#define BT_CASE(x) case x: return #x;
    BT_CASE(VK_SUCCESS) BT_CASE(VK_NOT_READY) BT_CASE(VK_TIMEOUT) BT_CASE(VK_INCOMPLETE)
    BT_CASE(VK_ERROR_OUT_OF_HOST_MEMORY) BT_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY) BT_CASE(VK_ERROR_INITIALIZATION_FAILED)
    BT_CASE(VK_ERROR_DEVICE_LOST) BT_CASE(VK_ERROR_MEMORY_MAP_FAILED) BT_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    BT_CASE(VK_ERROR_EXTENSION_NOT_PRESENT) BT_CASE(VK_ERROR_FEATURE_NOT_PRESENT) BT_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    BT_CASE(VK_ERROR_TOO_MANY_OBJECTS) BT_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED) BT_CASE(VK_ERROR_UNKNOWN)
#undef BT_CASE
    default: return "VkResult(other)";
    // clang-format on
  }
}

VkBool32 VKAPI_CALL on_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
                                          const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    static_cast<Context*>(user)->messages_++;
    std::fprintf(stderr, "vulkan validation: %s\n", data->pMessage);
  }
  return VK_FALSE;
}

namespace {
bool layer_available(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

// Debian 12's lavapipe since its security update (mesa 22.3.6-1+deb12u2) keeps a realloc'd block
// in a global. The Vulkan loader unloads the driver at vkDestroyInstance, after which
// LeakSanitizer sees the block referenced by nothing and reports a leak from an unknown module in
// every process that made a device. Under AddressSanitizer the driver stays loaded, so the block
// stays reachable, as it would in a process that had not unloaded it.
void keep_driver_loaded() {
#if defined(__SANITIZE_ADDRESS__)
  static void* const pinned = ::dlopen("libvulkan_lvp.so", RTLD_LAZY | RTLD_NODELETE);
  (void)pinned;
#endif
}

VkInstance make_instance(bool validation) {
  keep_driver_loaded();
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "bricktree";
  app.apiVersion = VK_API_VERSION_1_1;
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  const char* layer = "VK_LAYER_KHRONOS_validation";
  const char* ext = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
  if (validation) {
    ci.enabledLayerCount = 1;
    ci.ppEnabledLayerNames = &layer;
    ci.enabledExtensionCount = 1;
    ci.ppEnabledExtensionNames = &ext;
  }
  VkInstance inst;
  BT_VK(vkCreateInstance(&ci, nullptr, &inst));
  return inst;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance inst) {
  uint32_t n = 0;
  BT_VK(vkEnumeratePhysicalDevices(inst, &n, nullptr));
  std::vector<VkPhysicalDevice> d(n);
  BT_VK(vkEnumeratePhysicalDevices(inst, &n, d.data()));
  return d;
}

std::string describe(const std::vector<VkPhysicalDevice>& devs) {
  std::string s;
  for (size_t i = 0; i < devs.size(); ++i) {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(devs[i], &p);
    s += (i ? ", " : "") + std::to_string(i) + ": " + p.deviceName;
  }
  return s.empty() ? "none" : s;
}
}  // namespace

std::vector<std::string> Context::list_devices() {
  VkInstance inst = make_instance(false);
  std::vector<std::string> out;
  for (auto d : physical_devices(inst)) {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(d, &p);
    out.push_back(p.deviceName);
  }
  vkDestroyInstance(inst, nullptr);
  return out;
}

Context::Context(const ContextOptions& o) {
  const bool validation = o.validation && layer_available("VK_LAYER_KHRONOS_validation");
  if (o.validation && !validation) throw Error("Vulkan: the validation layer VK_LAYER_KHRONOS_validation is not installed");
  instance_ = make_instance(validation);
  try {
    if (validation) {
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
      if (!create) throw Error("Vulkan: vkCreateDebugUtilsMessengerEXT is missing");
      VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
      mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
      mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
      mi.pfnUserCallback = on_validation_message;
      mi.pUserData = this;
      BT_VK(create(instance_, &mi, nullptr, &messenger_));
    }
    const auto devs = physical_devices(instance_);
    if (devs.empty()) throw Error("Vulkan: no device (is mesa-vulkan-drivers installed?)");
    int pick = -1;
    if (o.device.empty()) {
      // lavapipe is the default here: prefer a CPU device, else the first one.
      for (size_t i = 0; i < devs.size() && pick < 0; ++i) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(devs[i], &p);
        if (p.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU) pick = int(i);
      }
      if (pick < 0) pick = 0;
    } else if (o.device.find_first_not_of("0123456789") == std::string::npos) {
      pick = std::stoi(o.device);
      if (pick >= int(devs.size())) pick = -1;
    } else {
      for (size_t i = 0; i < devs.size() && pick < 0; ++i) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(devs[i], &p);
        if (std::string(p.deviceName).find(o.device) != std::string::npos) pick = int(i);
      }
    }
    if (pick < 0) throw Error("Vulkan: no device matches '" + o.device + "'; devices: " + describe(devs));
    physical_ = devs[size_t(pick)];
    vkGetPhysicalDeviceProperties(physical_, &props_);
    VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
    VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
    m3.pNext = &sg;
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    p2.pNext = &m3;
    vkGetPhysicalDeviceProperties2(physical_, &p2);
    max_allocation_ = size_t(m3.maxMemoryAllocationSize);
    // Every march leaves its sample loop when any lane of the subgroup meets a skip or a run
    // (subgroupAny, march.glsl); Vulkan 1.1 makes only the basic subgroup operations mandatory.
    if (!(sg.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) || !(sg.supportedOperations & VK_SUBGROUP_FEATURE_VOTE_BIT))
      throw Error(std::string("Vulkan: ") + props_.deviceName +
                  " has no subgroup vote operations in compute shaders (the ray march needs them); devices: " + describe(devs));
    vkGetPhysicalDeviceMemoryProperties(physical_, &mem_);
    uint32_t nq = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nq, nullptr);
    std::vector<VkQueueFamilyProperties> qf(nq);
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nq, qf.data());
    family_ = UINT32_MAX;
    for (uint32_t i = 0; i < nq && family_ == UINT32_MAX; ++i)
      if (qf[i].queueFlags & VK_QUEUE_COMPUTE_BIT) family_ = i;
    if (family_ == UINT32_MAX) throw Error(std::string("Vulkan: ") + props_.deviceName + " has no compute queue");
    const float prio = 1.0f;
    VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qi.queueFamilyIndex = family_;
    qi.queueCount = 1;
    qi.pQueuePriorities = &prio;
    VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    di.queueCreateInfoCount = 1;
    di.pQueueCreateInfos = &qi;
    BT_VK(vkCreateDevice(physical_, &di, nullptr, &device_));
    vkGetDeviceQueue(device_, family_, 0, &queue_);
    VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pi.queueFamilyIndex = family_;
    BT_VK(vkCreateCommandPool(device_, &pi, nullptr, &pool_));
  } catch (...) {
    this->~Context();
    throw;
  }
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    if (pool_) vkDestroyCommandPool(device_, pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
    device_ = VK_NULL_HANDLE;
    pool_ = VK_NULL_HANDLE;
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
    messenger_ = VK_NULL_HANDLE;
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
  instance_ = VK_NULL_HANDLE;
}

uint32_t Context::memory_type(uint32_t bits, VkMemoryPropertyFlags want) const {
  for (uint32_t i = 0; i < mem_.memoryTypeCount; ++i)
    if ((bits & (1u << i)) && (mem_.memoryTypes[i].propertyFlags & want) == want) return i;
  throw Error(std::string("Vulkan: ") + props_.deviceName + " has no memory type with the needed properties");
}

VkCommandBuffer Context::begin_commands() {
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cb;
  BT_VK(vkAllocateCommandBuffers(device_, &ai, &cb));
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  BT_VK(vkBeginCommandBuffer(cb, &bi));
  return cb;
}

void Context::submit_and_wait(VkCommandBuffer cb) {
  BT_VK(vkEndCommandBuffer(cb));
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence;
  BT_VK(vkCreateFence(device_, &fi, nullptr, &fence));
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb;
  VkResult r = vkQueueSubmit(queue_, 1, &si, fence);
  if (r == VK_SUCCESS) r = vkWaitForFences(device_, 1, &fence, VK_TRUE, UINT64_MAX);
  vkDestroyFence(device_, fence, nullptr);
  vkFreeCommandBuffers(device_, pool_, 1, &cb);
  check(r, "vkQueueSubmit/vkWaitForFences");
}

}  // namespace bt::vk
