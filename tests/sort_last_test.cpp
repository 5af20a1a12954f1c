// SPDX-License-Identifier: Apache-2.0
// Sort-last rendering (core/sort_last.h, VulkanRenderer::set_owned_trees): partial images of
// slabs of trees, blended front to back in each ray's slab order, give the one-process image.
#include <gtest/gtest.h>

#include <random>

#include "errors.h"
#include "image_compare.h"
#include "sort_last.h"
#include "test_util.h"
#include "tolerance.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

// Cameras where the slabs' order along the rays changes: outside on either side of the slab
// axis, and inside the volume looking along it (rays on both sides of the eye's slab).
std::vector<Scene> cameras(const ForestMeta& m, int w, int h) {
  std::vector<Scene> out;
  const Scene base = test::test_scene(m, w, h);
  const glm::vec3 c = base.camera.center, size = glm::vec3(float(m.dims[0]), float(m.dims[1]), float(m.dims[2]));
  for (float side : {1.0f, -1.0f}) {
    Scene s = base;
    s.camera.eye = c + glm::vec3(0.35f, -0.45f, 1.4f * side) * glm::length(size);
    out.push_back(s);
  }
  Scene inside = base;
  inside.camera.eye = c + glm::vec3(0.1f, 0.05f, 0.05f) * size;
  inside.camera.center = c + glm::vec3(0.2f, 0.1f, -0.3f) * size;
  inside.camera.fov_y = 100.0f;
  out.push_back(inside);
  return out;
}

Image render_split(vk::VulkanRenderer& r, const Forest& f, const Scene& s, int k) {
  const SlabSplit split = split_slabs(f.meta(), k);
  std::vector<Image> partials;
  Scene black = s;
  black.params.background = glm::vec3(0.0f);
  for (int i = 0; i < k; ++i) {
    r.set_owned_trees(split.owned(f.meta(), i));
    partials.push_back(r.render(black));
  }
  r.set_owned_trees({});
  return composite_slabs(partials, split, s.camera, frame_of(f.meta()), s.params.background, s.params.termination);
}

}  // namespace

TEST(SortLast, SlabsOfTreesCompositeToTheOneProcessImage) {
  test::TempDir dir;
  // 70 x 60 x 90 at N 4, D 2: a 5 x 4 x 6 grid of trees, split along z.
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {70, 60, 90}, DType::Float32, 3, test::quiet_options(4, 2));
  vk::VulkanRenderer r(test::vulkan_options());
  for (int pattern = 0; pattern < 2; ++pattern) {
    if (pattern == 0) {
      r.load_forest(f);
    } else {  // a random half of the pool, as while streaming: the same bricks for both
      r.open_forest(f, 0);
      std::mt19937 rng(5);
      for (int t = 0; t < f.num_trees(); ++t)
        for (uint32_t b = 1; b < f.tree(t).num_value_bricks; ++b)
          if (rng() % 2) r.set_resident(t, b, true);
    }
    int cam = 0;
    for (Scene s : cameras(f.meta(), 48, 40)) {
      s.params.background = glm::vec3(0.2f, 0.4f, 0.6f);
      for (bool shading : {true, false}) {
        s.params.shading.enabled = shading;
        // Without early termination the blend is the march's own sum in another order.
        s.params.termination = 1.0f;
        const Image one = r.render(s);
        for (int k : {2, 3, 6}) {
          const std::string what = "pattern " + std::to_string(pattern) + " camera " + std::to_string(cam) + " k " +
                                   std::to_string(k) + (shading ? " shaded" : "");
          const ImageDiff d = compare_images(render_split(r, f, s, k), one, test::kShaderTolerance);
          EXPECT_EQ(d.over_tolerance, 0u) << what << ": max abs " << d.max_abs[0] << " at " << d.worst_x << "," << d.worst_y;
        }
        // With it, a slab behind an opaque one adds what the march would have left out: at most
        // the 1 - 0.99 of light the one-process ray had not yet absorbed.
        s.params.termination = 0.99f;
        const ImageDiff d = compare_images(render_split(r, f, s, 3), r.render(s), 0.01f + test::kShaderTolerance);
        EXPECT_EQ(d.over_tolerance, 0u) << "termination on, camera " << cam;
      }
      ++cam;
    }
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The blend order matters for these cameras (so the test above would catch a wrong one), and a
// partial image of one slab is not the whole image.
TEST(SortLast, TheOrderAlongTheRayMattersAndSlabsArePartial) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {70, 60, 90}, DType::Float32, 3, test::quiet_options(4, 2));
  vk::VulkanRenderer r(test::vulkan_options());
  r.load_forest(f);
  const SlabSplit split = split_slabs(f.meta(), 3);
  EXPECT_EQ(split.axis, 2);
  EXPECT_EQ(split.first, (std::vector<int64_t>{0, 2, 4, 6}));
  Scene s = cameras(f.meta(), 48, 40)[0];
  s.params.termination = 1.0f;
  std::vector<Image> partials;
  for (int i = 0; i < 3; ++i) {
    r.set_owned_trees(split.owned(f.meta(), i));
    partials.push_back(r.render(s));
  }
  r.set_owned_trees({});
  const Image one = r.render(s);
  EXPECT_GT(compare_images(partials[1], one, 0.05f).over_tolerance, 100u);
  std::vector<Image> reversed(partials.rbegin(), partials.rend());
  EXPECT_GT(
      compare_images(composite_slabs(reversed, split, s.camera, frame_of(f.meta()), glm::vec3(0)), one, 0.05f).over_tolerance,
      100u);
  EXPECT_THROW(split_slabs(f.meta(), 7), Error);  // 6 layers of trees along z
  EXPECT_EQ(r.context().validation_messages(), 0);
}
