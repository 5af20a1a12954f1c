// SPDX-License-Identifier: Apache-2.0
#pragma once
// Every Vulkan call is checked, in every build type: a failure becomes bt::Error naming the call.
#include <vulkan/vulkan.h>

#include <string>

#include "errors.h"

namespace bt::vk {

const char* result_name(VkResult r);

inline void check(VkResult r, const char* what) {
  if (r != VK_SUCCESS) throw Error(std::string("Vulkan: ") + what + " failed: " + result_name(r));
}

}  // namespace bt::vk

#define BT_VK(call) ::bt::vk::check((call), #call)
