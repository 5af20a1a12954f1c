// SPDX-License-Identifier: Apache-2.0
#include "compute_pipeline.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "gpu_layout.h"
#include "trace.h"
#include "vk_check.h"

namespace bt::vk {

// The frame's parameters stay a storage buffer, read once per invocation into registers
// (common.glsl load_frame). As a uniform buffer they were cheap to read, but lavapipe (Mesa 22.3)
// inlines the uniform values its branches depend on and compiles a shader variant for each new
// set: a compile per frame and per pass (the viewer fell from 35 to 3 frames/s at 160x120).
VkDescriptorType ComputePipeline::descriptor_type(uint32_t binding) const {
  if (binding == BT_BINDING_IMAGE) return VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
  if (formats_[binding] != VK_FORMAT_UNDEFINED) return VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
  return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
}

ComputePipeline::ComputePipeline(Context& ctx, const uint32_t* spirv, size_t spirv_bytes, uint32_t bindings,
                                 const std::string& cache_path, const std::vector<uint32_t>& spec,
                                 const std::vector<uint32_t>& counts, const std::vector<VkFormat>& texel)
    : ctx_(ctx), cache_path_(cache_path), bindings_(bindings), counts_(bindings, 1), formats_(bindings, VK_FORMAT_UNDEFINED) {
  for (size_t i = 0; i < counts.size() && i < bindings; ++i) counts_[i] = counts[i];
  for (size_t i = 0; i < texel.size() && i < bindings; ++i) formats_[i] = texel[i];
  for (uint32_t c : counts_) bound_.emplace_back(c, false);
  for (uint32_t c : counts_) views_.emplace_back(c);
  VkDevice dev = ctx.device();
  try {
    VkShaderModuleCreateInfo si{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    si.codeSize = spirv_bytes;
    si.pCode = spirv;
    BT_VK(vkCreateShaderModule(dev, &si, nullptr, &module_));
    std::vector<VkDescriptorSetLayoutBinding> b(bindings);
    for (uint32_t i = 0; i < bindings; ++i) b[i] = {i, descriptor_type(i), counts_[i], VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    li.bindingCount = bindings;
    li.pBindings = b.data();
    BT_VK(vkCreateDescriptorSetLayout(dev, &li, nullptr, &set_layout_));
    VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pli.setLayoutCount = 1;
    pli.pSetLayouts = &set_layout_;
    BT_VK(vkCreatePipelineLayout(dev, &pli, nullptr, &layout_));

    std::vector<char> blob;
    if (!cache_path_.empty() && std::filesystem::exists(cache_path_)) {
      std::ifstream in(cache_path_, std::ios::binary);
      blob.assign(std::istreambuf_iterator<char>(in), {});
    }
    VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
    ci.initialDataSize = blob.size();  // a stale or foreign blob is ignored by the driver
    ci.pInitialData = blob.empty() ? nullptr : blob.data();
    BT_VK(vkCreatePipelineCache(dev, &ci, nullptr, &cache_));

    std::vector<VkSpecializationMapEntry> entries;
    for (uint32_t i = 0; i < spec.size(); ++i) entries.push_back({i, i * 4, 4});
    VkSpecializationInfo spi{uint32_t(entries.size()), entries.data(), spec.size() * 4, spec.data()};
    VkComputePipelineCreateInfo pi{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    pi.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                nullptr,
                0,
                VK_SHADER_STAGE_COMPUTE_BIT,
                module_,
                "main",
                spec.empty() ? nullptr : &spi};
    pi.layout = layout_;
    bt::trace("pipeline: cache read");
    BT_VK(vkCreateComputePipelines(dev, cache_, 1, &pi, nullptr, &pipeline_));
    bt::trace("pipeline: created");
    if (!cache_path_.empty()) {
      size_t n = 0;
      BT_VK(vkGetPipelineCacheData(dev, cache_, &n, nullptr));
      std::vector<char> out(n);
      BT_VK(vkGetPipelineCacheData(dev, cache_, &n, out.data()));
      std::error_code ec;
      std::filesystem::create_directories(std::filesystem::path(cache_path_).parent_path(), ec);
      const std::string tmp = cache_path_ + ".partial";
      std::ofstream(tmp, std::ios::binary).write(out.data(), std::streamsize(n));
      std::filesystem::rename(tmp, cache_path_, ec);  // a cache that cannot be saved costs time only
    }

    VkDescriptorPoolSize ps[3] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 0},
                                  {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, 0},
                                  {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 0}};
    for (uint32_t i = 0; i < bindings; ++i)
      for (VkDescriptorPoolSize& p : ps)
        if (p.type == descriptor_type(i)) p.descriptorCount += counts_[i];
    for (VkDescriptorPoolSize& p : ps) p.descriptorCount = std::max(p.descriptorCount, 1u);
    VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dpi.maxSets = 1;
    dpi.poolSizeCount = 3;
    dpi.pPoolSizes = ps;
    BT_VK(vkCreateDescriptorPool(dev, &dpi, nullptr, &pool_));
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = pool_;
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &set_layout_;
    BT_VK(vkAllocateDescriptorSets(dev, &ai, &set_));
  } catch (...) {
    this->~ComputePipeline();
    throw;
  }
}

ComputePipeline::~ComputePipeline() {
  VkDevice dev = ctx_.device();
  for (auto& per : views_)
    for (VkBufferView v : per)
      if (v) vkDestroyBufferView(dev, v, nullptr);
  views_.clear();
  if (pool_) vkDestroyDescriptorPool(dev, pool_, nullptr);
  if (pipeline_) vkDestroyPipeline(dev, pipeline_, nullptr);
  if (cache_) vkDestroyPipelineCache(dev, cache_, nullptr);
  if (layout_) vkDestroyPipelineLayout(dev, layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
  if (module_) vkDestroyShaderModule(dev, module_, nullptr);
  pool_ = VK_NULL_HANDLE, pipeline_ = VK_NULL_HANDLE, cache_ = VK_NULL_HANDLE;
  layout_ = VK_NULL_HANDLE, set_layout_ = VK_NULL_HANDLE, module_ = VK_NULL_HANDLE;
}

void ComputePipeline::bind(uint32_t binding, const Buffer& b, uint32_t element) {
  VkDescriptorBufferInfo info{b.handle(), 0, VK_WHOLE_SIZE};
  VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
  w.dstSet = set_;
  w.dstBinding = binding;
  w.dstArrayElement = element;
  w.descriptorCount = 1;
  w.descriptorType = descriptor_type(binding);
  w.pBufferInfo = &info;
  if (w.descriptorType == VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER) {
    // A new view on every bind: a buffer made after another was destroyed can have its handle,
    // so a view kept by handle could still point at the old memory (it did: the TF table is a new
    // buffer each frame, and accumulated frames read garbage). dispatch() waits for its work, so
    // no view is in use here.
    VkBufferView& v = views_.at(binding).at(element);
    if (v) vkDestroyBufferView(ctx_.device(), v, nullptr);
    v = VK_NULL_HANDLE;
    VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    vi.buffer = b.handle();
    vi.format = formats_[binding];
    vi.offset = 0;
    vi.range = VK_WHOLE_SIZE;
    BT_VK(vkCreateBufferView(ctx_.device(), &vi, nullptr, &v));
    w.pBufferInfo = nullptr;
    w.pTexelBufferView = &v;
  }
  vkUpdateDescriptorSets(ctx_.device(), 1, &w, 0, nullptr);
  bound_.at(binding).at(element) = true;
}

void ComputePipeline::bind_image(uint32_t binding, VkImageView view) {
  if (descriptor_type(binding) != VK_DESCRIPTOR_TYPE_STORAGE_IMAGE)
    throw Error("Vulkan: binding " + std::to_string(binding) + " is not an image");
  VkDescriptorImageInfo info{VK_NULL_HANDLE, view, VK_IMAGE_LAYOUT_GENERAL};
  VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
  w.dstSet = set_;
  w.dstBinding = binding;
  w.descriptorCount = 1;
  w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
  w.pImageInfo = &info;
  vkUpdateDescriptorSets(ctx_.device(), 1, &w, 0, nullptr);
  bound_.at(binding).at(0) = true;
}

void ComputePipeline::dispatch(uint32_t gx, uint32_t gy) {
  for (uint32_t i = 0; i < bindings_; ++i)
    for (uint32_t e = 0; e < counts_[i]; ++e)
      if (!bound_[i][e]) throw Error("Vulkan: binding " + std::to_string(i) + "[" + std::to_string(e) + "] has no buffer");
  ctx_.run_once([&](VkCommandBuffer cb) {
    vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_);
    vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, layout_, 0, 1, &set_, 0, nullptr);
    vkCmdDispatch(cb, gx, gy, 1);
    // The shader's writes (request bits, the image, ray state) made visible to the host, to the
    // next pass's dispatch and to the image's copy.
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    mb.dstAccessMask =
        VK_ACCESS_HOST_READ_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT;
    vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1,
                         &mb, 0, nullptr, 0, nullptr);
  });
}

}  // namespace bt::vk
