// SPDX-License-Identifier: Apache-2.0
// LOD decided per brick before the frame (BrickPool::set_lod, RENDERING.md "LOD cut"): frames
// where no walk stops render without LOD, frames with a sure cut read the block table and skip
// blocks written with it; bit for bit the image and the requests of LOD's walks, every mode,
// culling on and off, over a sweep of lod_pixels that crosses the projected sizes of the
// forest's bricks, in complete and half-resident pools; with the coarse table forced, the same
// from the coarse table written with the cut (its stand-in records and cut masks).
#include <gtest/gtest.h>

#include <random>

#include "brick_pool.h"
#include "test_util.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

struct LodCase {
  SynthKind kind;
  Dims dims;
  uint32_t n;
  double threshold;
  DType type;
  bool coarse = false;  // the coarse table forced (RendererOptions::force_coarse_table)
};

void expect_lod_check_unchanged(const LodCase& c) {
  test::TempDir dir;
  vk::RendererOptions checked = test::vulkan_options(), walked = test::vulkan_options();
  walked.lod_check = false;
  checked.force_coarse_table = c.coarse;
  vk::VulkanRenderer on(checked), off(walked);
  auto o = test::quiet_options(c.n, 0, c.threshold);
  o.force = true;
  const Forest f = test::synth_forest(dir, c.kind, c.dims, c.type, 23, o);
  int no_stop = 0, cuts = 0;
  auto sweep = [&](const std::string& state) {
    for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
      for (float lod : {0.25f, 0.6f, 1.0f, 1.7f, 3.0f, 6.0f, 12.0f})
        for (bool culling : {true, false}) {
          Scene s = test::test_scene(f.meta(), 40, 32);
          s.params.culling = culling;
          s.params.mode = mode;
          s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
          s.params.shading.enabled = mode == RenderMode::Dvr;
          s.params.lod_pixels = lod;
          const std::string what = state + " " + mode_name(mode) + " lod " + std::to_string(lod) + (culling ? " culling" : "");
          EXPECT_TRUE(test::identical(on.render(s), off.render(s))) << what;
          EXPECT_EQ(on.requested(), off.requested()) << what;
          EXPECT_EQ(off.lod_state(), vk::LodState::Walked) << what;
          EXPECT_FALSE(off.read_block_table()) << what;
          const vk::LodState st = on.lod_state();
          no_stop += st == vk::LodState::NoStop;
          cuts += st == vk::LodState::Cut;
          if (st != vk::LodState::Walked) {
            EXPECT_TRUE(on.read_block_table()) << what;
            EXPECT_EQ(on.read_coarse_table(), c.coarse) << what;
          }
        }
  };
  for (vk::VulkanRenderer* r : {&on, &off}) r->load_forest(f);
  sweep("complete");
  for (vk::VulkanRenderer* r : {&on, &off}) test::open_half_resident(*r, f, 5);
  sweep("half resident");
  // The sweep crosses the bricks' sizes (else it checks one side only), and cuts are made.
  EXPECT_GT(no_stop, 0);
  EXPECT_GT(cuts, 0);
  EXPECT_EQ(on.context().validation_messages(), 0);
}

}  // namespace

TEST(LodCheck, NoStopChangesNothingLossless) {
  expect_lod_check_unchanged({SynthKind::Turbulence, {60, 52, 47}, 4, 0.0, DType::Float32});
}

TEST(LodCheck, NoStopChangesNothingSparseUint8) {
  expect_lod_check_unchanged({SynthKind::Sparse, {50, 44, 40}, 4, 0.0, DType::UInt8});
}

TEST(LodCheck, NoStopChangesNothingLossyN8) {
  expect_lod_check_unchanged({SynthKind::Turbulence, {70, 66, 50}, 8, 0.15, DType::Float32});
}

TEST(LodCheck, CoarseTableCutLossless) {
  expect_lod_check_unchanged({SynthKind::Turbulence, {60, 52, 47}, 4, 0.0, DType::Float32, true});
}

TEST(LodCheck, CoarseTableCutSparseUint8) {
  expect_lod_check_unchanged({SynthKind::Sparse, {50, 44, 40}, 4, 0.0, DType::UInt8, true});
}

TEST(LodCheck, CoarseTableCutLossyN8) {
  expect_lod_check_unchanged({SynthKind::Turbulence, {70, 66, 50}, 8, 0.15, DType::Float32, true});
}
