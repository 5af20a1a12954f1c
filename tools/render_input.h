// SPDX-License-Identifier: Apache-2.0
#pragma once
// What bt-render renders, opened from its input: a forest (metadata only until a renderer loads
// it; the CPU reference's copy, or the gold's dense volume, where those render it), or a raw
// volume, scanned by the builder's rules and held as float, or as stored in the Vulkan dense
// baseline's buffers.
#include <functional>
#include <optional>

#include "dense_volume.h"
#include "forest.h"
#include "reference_renderer.h"
#include "render_cli.h"
#include "scene.h"
#include "volume_scan.h"
#include "vulkan_renderer.h"

namespace bt::tool {

struct RenderInput {
  bool is_forest = false;
  VolumeFrame frame;
  std::optional<Forest> forest;
  ref::ForestData fd;         // --cpu on a forest
  ref::DenseVolume dense;     // --gold, or a raw volume held as float
  bool dense_packed = false;  // a raw integer volume, read as stored into the Vulkan renderer
  ForestMeta data;            // the forest's metadata, or the raw volume's range and histogram (scene defaults)
};

// `vulkan` gives the renderer a raw integer volume is read into (made on first use).
RenderInput open_render_input(const RenderCli& c, const std::function<vk::VulkanRenderer&()>& vulkan);

}  // namespace bt::tool
