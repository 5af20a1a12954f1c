// SPDX-License-Identifier: Apache-2.0
// The level step (RENDERING.md "Level step"): where a sample's first corner reads a stand-in of
// 2^l voxels (a brick not resident, a LOD cut), only every 2^l-th sample index is taken, its
// opacity corrected for 2^l steps. The reference defines it; the shader must match it on every
// pixel, skip exactly as without culling, leave a complete pool's image bit for bit the
// fixed-step one, and stream to that image.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "image_compare.h"
#include "reference_renderer.h"
#include "test_util.h"
#include "tolerance.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

Scene scene_of(const Forest& f, RenderMode mode, bool shaded, float lod) {
  Scene s = test::test_scene(f.meta(), 44, 36);
  s.params.mode = mode;
  s.params.shading.enabled = shaded;
  s.params.lod_pixels = lod;
  s.params.level_step = true;
  return s;
}

std::string what(uint32_t n, int pattern, RenderMode mode, bool shaded, float lod) {
  return "N " + std::to_string(n) + " pattern " + std::to_string(pattern) + " " + mode_name(mode) + (shaded ? " shaded" : "") +
         " lod " + std::to_string(lod);
}

void expect_matches_reference(SynthKind kind, const Dims& dims, uint32_t n, double threshold) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, kind, dims, DType::Float32, 31, test::quiet_options(n, 0, threshold));
  const ref::ForestData fd = ref::ForestData::load(f);
  // The block table's and the coarse table's records (with a stand-in bit, or the missing
  // child) against the walks', bit for bit; the walks against the reference.
  test::FetchPaths paths;
  vk::VulkanRenderer &r = paths.table, &walked = paths.walks, &rc = paths.coarse;
  for (vk::VulkanRenderer* x : paths.all()) x->load_forest(f);
  ref::Residency res(fd, true);
  int differs = 0, tables = 0, coarse_tables = 0, cuts = 0, coarse_cuts = 0;
  for (int pattern : {0, 1, 2}) {
    test::set_random_residency(fd, res, r, pattern, 100 * n + uint32_t(pattern));
    test::set_random_residency(fd, res, walked, pattern, 100 * n + uint32_t(pattern));
    test::set_random_residency(fd, res, rc, pattern, 100 * n + uint32_t(pattern));
    for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip})
      for (bool shaded : {false, true}) {
        if (mode == RenderMode::Mip && shaded) continue;
        for (float lod : {0.0f, 4.0f}) {
          const Scene s = scene_of(f, mode, shaded, lod);
          const std::string w = what(n, pattern, mode, shaded, lod);
          const Image want = ref::render_forest(fd, s, &res);
          const Image got = walked.render(s);
          const ImageDiff d = compare_images(got, want, test::kShaderTolerance);
          EXPECT_EQ(d.over_tolerance, 0u) << w << ": max abs " << d.max_abs[0] << " " << d.max_abs[1] << " " << d.max_abs[2]
                                          << " " << d.max_abs[3] << " at " << d.worst_x << "," << d.worst_y;
          EXPECT_FALSE(walked.read_block_table()) << w;
          EXPECT_TRUE(test::identical(r.render(s), got)) << w << " block table";
          EXPECT_EQ(r.requested(), walked.requested()) << w << " block table";
          EXPECT_TRUE(test::identical(rc.render(s), got)) << w << " coarse table";
          EXPECT_EQ(rc.requested(), walked.requested()) << w << " coarse table";
          tables += r.read_block_table() && !r.read_coarse_table();
          coarse_tables += rc.read_coarse_table();
          cuts += r.lod_state() == vk::LodState::Cut;
          coarse_cuts += rc.read_coarse_table() && rc.lod_state() == vk::LodState::Cut;
          // Culling skips exactly the samples it would without (transparent, taken or not).
          Scene nc = s;
          nc.params.culling = false;
          EXPECT_TRUE(test::identical(r.render(nc), got)) << w << " culling off";
          // The tolerance tells the option from its absence: a shader that ignored it fails.
          Scene fixed = s;
          fixed.params.level_step = false;
          differs += compare_images(ref::render_forest(fd, fixed, &res), want, test::kShaderTolerance).over_tolerance > 0;
        }
      }
  }
  EXPECT_GT(differs, 0) << "the level step changed no image: the test checks nothing";
  EXPECT_GT(tables, 0) << "no frame read the block table";
  EXPECT_GT(coarse_tables, 0) << "no frame read the coarse table";
  std::printf("level step, N %u: %d block-table frames (%d LOD cuts), %d coarse-table frames (%d LOD cuts)\n", n, tables, cuts,
              coarse_tables, coarse_cuts);
  for (vk::VulkanRenderer* x : paths.all()) EXPECT_EQ(x->context().validation_messages(), 0);
}

}  // namespace

TEST(LevelStep, MatchesTheReferenceN4) { expect_matches_reference(SynthKind::Turbulence, {60, 52, 47}, 4, 0.0); }
TEST(LevelStep, MatchesTheReferenceN2Lossy) { expect_matches_reference(SynthKind::Turbulence, {34, 30, 27}, 2, 0.1); }
TEST(LevelStep, MatchesTheReferenceN8Sparse) { expect_matches_reference(SynthKind::Sparse, {70, 66, 50}, 8, 0.0); }
TEST(LevelStep, MatchesTheReferenceN16) { expect_matches_reference(SynthKind::Turbulence, {90, 70, 65}, 16, 0.0); }

// A complete pool without LOD has no stand-in: the option changes nothing, bit for bit, in both
// renderers; and a stream that starts from the roots converges to that image.
TEST(LevelStep, CompletePoolIsTheFixedStepImageAndStreamsToIt) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {60, 52, 47}, DType::Float32, 31, test::quiet_options(4));
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer r(test::vulkan_options());
  r.load_forest(f);
  for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip})
    for (bool shaded : {false, true}) {
      if (mode == RenderMode::Mip && shaded) continue;
      Scene s = scene_of(f, mode, shaded, 0.0f);
      Scene fixed = s;
      fixed.params.level_step = false;
      const std::string w = std::string(mode_name(mode)) + (shaded ? " shaded" : "");
      const Image want = r.render(fixed);
      EXPECT_TRUE(test::identical(r.render(s), want)) << w;
      EXPECT_TRUE(test::identical(ref::render_forest(fd, s), ref::render_forest(fd, fixed))) << w;
      ref::Residency none(fd, true);
      vk::VulkanRenderer streamed(test::vulkan_options());
      streamed.load_forest(f);
      test::set_random_residency(fd, none, streamed, 0, 1);
      Image last;
      int frames = 0;
      for (; frames < 20; ++frames) {
        last = streamed.render(s);
        const auto req = streamed.requested();
        if (req.empty()) break;
        for (const auto& [t, b] : req) streamed.set_resident(t, b, true);
      }
      EXPECT_GT(frames, 1) << w << ": the roots alone must ask for bricks";
      EXPECT_TRUE(test::identical(last, want)) << w << ": converged after " << frames << " frames";
    }
  EXPECT_EQ(r.context().validation_messages(), 0);
}
