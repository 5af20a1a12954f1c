// SPDX-License-Identifier: Apache-2.0
#pragma once
// One compute pipeline over bindings 0..n-1 (BT_BINDING_IMAGE a storage image, the others
// storage buffers or uniform texel buffers), its descriptor set, and an on-disk
// VkPipelineCache so that a second start does not pay LLVM's shader compile again.
#include <vulkan/vulkan.h>

#include <string>
#include <vector>

#include "vk_buffer.h"
#include "vk_context.h"

namespace bt::vk {

class ComputePipeline {
 public:
  // spec[i] is the value of specialisation constant i (32 bits each; booleans as 0/1).
  // counts[b] is the number of descriptors at binding b (default 1: a plain buffer).
  // texel[b], where given and not VK_FORMAT_UNDEFINED, makes binding b a uniform texel buffer of
  // that format, read-only data the shader indexes per lane (the brick pool, the tables): on
  // lavapipe a texel fetch is a plain gather, a storage-buffer load a branchy loop over the lanes.
  ComputePipeline(Context& ctx, const uint32_t* spirv, size_t spirv_bytes, uint32_t bindings, const std::string& cache_path,
                  const std::vector<uint32_t>& spec = {}, const std::vector<uint32_t>& counts = {},
                  const std::vector<VkFormat>& texel = {});
  ~ComputePipeline();
  ComputePipeline(const ComputePipeline&) = delete;
  ComputePipeline& operator=(const ComputePipeline&) = delete;

  void bind(uint32_t binding, const Buffer& b, uint32_t element = 0);  // before dispatch
  void bind_image(uint32_t binding, VkImageView view);                 // a storage image in GENERAL layout
  VkDescriptorType descriptor_type(uint32_t binding) const;
  void dispatch(uint32_t gx, uint32_t gy);  // records, submits, waits

 private:
  Context& ctx_;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
  VkDescriptorSet set_ = VK_NULL_HANDLE;
  std::string cache_path_;
  uint32_t bindings_;
  std::vector<uint32_t> counts_;
  std::vector<std::vector<bool>> bound_;
  std::vector<VkFormat> formats_;
  std::vector<std::vector<VkBufferView>> views_;  // per texel binding and element, the view last bound
};

}  // namespace bt::vk
