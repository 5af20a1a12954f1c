// SPDX-License-Identifier: Apache-2.0
// bt-render's input (render_input.h).
#include "render_input.h"

#include <array>
#include <cmath>

#include "open_volume.h"

namespace bt::tool {

RenderInput open_render_input(const RenderCli& c, const std::function<vk::VulkanRenderer&()>& vulkan) {
  RenderInput in;
  in.is_forest = is_forest_folder(c.input);
  if (in.is_forest) {
    in.forest = Forest::open(c.input);
    in.frame = frame_of(in.forest->meta());
    in.data = in.forest->meta();
    if (c.gold) in.dense = ref::dense_from_forest(*in.forest);
    else if (c.cpu) in.fd = ref::ForestData::load(*in.forest);
    return in;
  }
  const auto reader = open_volume(c.input);
  const RawDesc& d = reader->desc();
  check_spacing_origin(d.spacing, d.origin, c.input);
  // The builder's rules and statistics: NaN/Inf refused (or replaced), and the histogram that a
  // lossless forest of this volume would carry, for the same default scene.
  const VolumeScan scan = scan_volume(*reader, c.nan_opt->count() ? std::optional<double>(c.nan_value) : std::nullopt);
  in.frame.dims = d.dims;
  in.frame.spacing = {float(d.spacing[0]), float(d.spacing[1]), float(d.spacing[2])};
  in.frame.origin = {float(d.origin[0]), float(d.origin[1]), float(d.origin[2])};
  in.data.histogram = scan.histogram;
  // The Vulkan dense baseline holds integer voxels as stored, read straight into its buffers;
  // floats (and the CPU reference) as float.
  in.dense_packed = !c.cpu && !c.gold && (d.dtype == DType::UInt8 || d.dtype == DType::UInt16 || d.dtype == DType::Int16);
  if (in.dense_packed) {
    vk::VulkanRenderer& vr = vulkan();
    vr.load_dense(*reader, in.frame);
    const std::array<float, 2> r = vr.dense_range();
    in.data.value_min = r[0], in.data.value_max = r[1];
  } else {
    in.dense = ref::load_dense(*reader);
    if (scan.replaced)
      for (float& v : in.dense.v)
        if (!std::isfinite(v)) v = float(c.nan_value);
    in.data.value_min = float(scan.value_min), in.data.value_max = float(scan.value_max);
  }
  return in;
}

}  // namespace bt::tool
