// SPDX-License-Identifier: Apache-2.0
// The adaptive step (SEMANTICS.md "Options that trade accuracy for speed"): only every 2^m-th
// sample is taken where m is the class of the brick a sample's first corner comes from, the
// largest whose 2^m steps at the brick's most opaque value stay within the tolerance. The
// reference defines it; the shader must match it on every pixel in every pool state and fetch
// path, skip exactly as without culling, ask for the same bricks, and be the fixed step where the
// tolerance leaves every brick its step.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "image_compare.h"
#include "reference_renderer.h"
#include "render_math.h"
#include "step_class.h"
#include "test_util.h"
#include "tolerance.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

Scene scene_of(const Forest& f, bool shaded, float lod, bool level_step, float tolerance) {
  Scene s = test::test_scene(f.meta(), 44, 36);
  s.params.shading.enabled = shaded;
  s.params.lod_pixels = lod;
  s.params.level_step = level_step;
  s.params.adaptive = tolerance;
  return s;
}

void expect_matches_reference(SynthKind kind, const Dims& dims, uint32_t n, double threshold) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, kind, dims, DType::Float32, 31, test::quiet_options(n, 0, threshold));
  const ref::ForestData fd = ref::ForestData::load(f);
  test::FetchPaths paths;
  vk::VulkanRenderer &r = paths.table, &walked = paths.walks, &rc = paths.coarse;
  for (vk::VulkanRenderer* x : paths.all()) x->load_forest(f);
  ref::Residency res(fd, true);
  int differs = 0, tables = 0, coarse_tables = 0, fewer = 0, frames = 0;
  for (int pattern : {0, 1, 3}) {  // roots only, half, all resident
    if (pattern == 3) {
      for (vk::VulkanRenderer* x : paths.all()) x->load_forest(f);
      res = ref::Residency(fd, true);
    } else {
      for (vk::VulkanRenderer* x : paths.all()) test::set_random_residency(fd, res, *x, pattern, 100 * n + uint32_t(pattern));
    }
    for (bool shaded : {false, true})
      for (float lod : {0.0f, 4.0f})
        for (bool level : {false, true})
          for (float tol : {0.05f, 0.3f}) {
            const Scene s = scene_of(f, shaded, lod, level, tol);
            const std::string w = "N " + std::to_string(n) + " pattern " + std::to_string(pattern) + (shaded ? " shaded" : "") +
                                  " lod " + std::to_string(lod) + (level ? " level step" : "") + " tolerance " +
                                  std::to_string(tol);
            res.clear_requests();
            ref::RenderStats st, st_fixed;
            const Image want = ref::render_forest(fd, s, &res, &st);
            const auto want_req = test::reference_requests(fd, res);
            const Image got = walked.render(s);
            const ImageDiff d = compare_images(got, want, test::kShaderTolerance);
            EXPECT_EQ(d.over_tolerance, 0u) << w << ": max abs " << d.max_abs[0] << " " << d.max_abs[1] << " " << d.max_abs[2]
                                            << " " << d.max_abs[3] << " at " << d.worst_x << "," << d.worst_y;
            EXPECT_FALSE(walked.read_block_table()) << w;
            if (pattern == 0) {
              EXPECT_EQ(walked.requested(), want_req) << w << ": the walks ask for what the reference fetches";
            }
            EXPECT_TRUE(test::identical(r.render(s), got)) << w << " block table";
            EXPECT_EQ(r.requested(), walked.requested()) << w << " block table";
            EXPECT_TRUE(test::identical(rc.render(s), got)) << w << " coarse table";
            EXPECT_EQ(rc.requested(), walked.requested()) << w << " coarse table";
            tables += r.read_block_table() && !r.read_coarse_table();
            coarse_tables += rc.read_coarse_table();
            Scene nc = s;
            nc.params.culling = false;
            EXPECT_TRUE(test::identical(r.render(nc), got)) << w << " culling off";
            // The tolerance tells the option from its absence: a shader that ignored it fails.
            Scene fixed = s;
            fixed.params.adaptive = 0;
            differs +=
                compare_images(ref::render_forest(fd, fixed, &res, &st_fixed), want, test::kShaderTolerance).over_tolerance > 0;
            fewer += st.samples < st_fixed.samples;
            ++frames;
          }
  }
  EXPECT_GT(differs, frames / 4) << "the adaptive step changed few images: the test checks little";
  EXPECT_GT(fewer, frames / 4) << "the adaptive step saved samples in few frames";
  EXPECT_GT(tables, 0) << "no frame read the block table";
  EXPECT_GT(coarse_tables, 0) << "no frame read the coarse table";
  std::printf(
      "adaptive step, N %u: %d of %d frames differ from the fixed step, %d took fewer samples; %d block-table, %d coarse-table "
      "frames\n",
      n, differs, frames, fewer, tables, coarse_tables);
  for (vk::VulkanRenderer* x : paths.all()) EXPECT_EQ(x->context().validation_messages(), 0);
}

}  // namespace

TEST(AdaptiveStep, MatchesTheReferenceN4) { expect_matches_reference(SynthKind::Turbulence, {60, 52, 47}, 4, 0.0); }
TEST(AdaptiveStep, MatchesTheReferenceN2Lossy) { expect_matches_reference(SynthKind::Turbulence, {34, 30, 27}, 2, 0.1); }
TEST(AdaptiveStep, MatchesTheReferenceN8Sparse) { expect_matches_reference(SynthKind::Sparse, {70, 66, 50}, 8, 0.0); }
TEST(AdaptiveStep, MatchesTheReferenceN16) { expect_matches_reference(SynthKind::Turbulence, {90, 70, 65}, 16, 0.0); }

// Tolerance 0 is the fixed step. A tolerance below every brick's opacity bound leaves only
// transparent bricks a longer step, where every sample, taken or not, has opacity zero: with
// culling off (so that they are marched) the image is still the fixed step's, bit for bit, in
// both renderers. MIP and isosurfaces ignore the option.
TEST(AdaptiveStep, TinyToleranceIsTheFixedStepImage) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Sparse, {60, 52, 47}, DType::Float32, 31, test::quiet_options(4));
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer r(test::vulkan_options());
  r.load_forest(f);
  for (bool shaded : {false, true}) {
    Scene fixed = scene_of(f, shaded, 0.0f, false, 0.0f);
    fixed.params.culling = false;
    const Image want = r.render(fixed), want_ref = ref::render_forest(fd, fixed);
    for (float tol : {0.0f, 1e-9f}) {
      Scene s = fixed;
      s.params.adaptive = tol;
      ref::RenderStats st;
      EXPECT_TRUE(test::identical(r.render(s), want)) << tol << (shaded ? " shaded" : "");
      EXPECT_TRUE(test::identical(ref::render_forest(fd, s, nullptr, &st), want_ref)) << tol;
    }
    for (RenderMode mode : {RenderMode::Mip, RenderMode::Iso}) {
      Scene m = fixed, a = fixed;
      m.params.mode = a.params.mode = mode;
      m.params.iso_value = a.params.iso_value = 0.5f * (fixed.tf.lo + fixed.tf.hi);
      a.params.adaptive = 0.3f;
      EXPECT_TRUE(test::identical(r.render(a), r.render(m))) << mode_name(mode);
      EXPECT_TRUE(test::identical(ref::render_forest(fd, a), ref::render_forest(fd, m))) << mode_name(mode);
    }
  }
  // A larger tolerance does change the image and take fewer samples (the limit is not vacuous).
  Scene s = scene_of(f, false, 0.0f, false, 0.3f), fixed = scene_of(f, false, 0.0f, false, 0.0f);
  ref::RenderStats st, st_fixed;
  const Image a = ref::render_forest(fd, s, nullptr, &st), b = ref::render_forest(fd, fixed, nullptr, &st_fixed);
  EXPECT_LT(st.samples, st_fixed.samples);
  EXPECT_GT(compare_images(a, b, 0.0).over_tolerance, 0u);
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The bound: no lookup of a value in the range is more opaque, and it is what the lookups give
// where they peak (at a range's end or an entry inside it).
TEST(AdaptiveStep, OpacityBoundHoldsAndIsTight) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int t = 0; t < 200; ++t) {
    TransferFunction tf;
    tf.table.resize(size_t(2 + t % 40));
    for (auto& e : tf.table) e = glm::vec4(u(rng), u(rng), u(rng), u(rng) < 0.4f ? 0.0f : u(rng));
    tf.lo = -3.0f + u(rng);
    tf.hi = tf.lo + 0.5f + 4.0f * u(rng);
    const TfOpacityBound bound(tf);
    for (int r = 0; r < 50; ++r) {
      float lo = tf.lo - 1.0f + (tf.hi - tf.lo + 2.0f) * u(rng), hi = tf.lo - 1.0f + (tf.hi - tf.lo + 2.0f) * u(rng);
      if (lo > hi) std::swap(lo, hi);
      const float m = bound.max_opacity(lo, hi);
      float peak = 0.0f;
      for (int i = 0; i <= 256; ++i) peak = std::max(peak, rm::tf_lookup(tf, lo + (hi - lo) * float(i) / 256.0f).a);
      for (size_t e = 0; e < tf.table.size(); ++e) {
        const float v = tf.lo + (tf.hi - tf.lo) * float(e) / float(tf.table.size() - 1);
        if (v >= lo && v <= hi) peak = std::max(peak, tf.table[e].a);
      }
      ASSERT_GE(m, peak) << "[" << lo << ", " << hi << "]";
      ASSERT_LE(m, peak + 1e-4f + 0.02f * (hi - lo + 1e-3f)) << "[" << lo << ", " << hi << "]: a loose bound";
    }
  }
}

TEST(AdaptiveStep, StepClassIsTheLargestWithinTheTolerance) {
  EXPECT_EQ(step_class(0.0f, 0.5f, 0.0f), 0);  // off
  EXPECT_EQ(step_class(0.0f, 0.5f, 1e-9f), kMaxStepClass);
  EXPECT_EQ(step_class(1.0f, 0.5f, 0.5f), 0);
  for (float a : {0.001f, 0.01f, 0.05f, 0.2f})
    for (float tol : {0.003f, 0.01f, 0.05f, 0.3f}) {
      const int m = step_class(a, 0.5f, tol);
      if (m > 0) {
        EXPECT_LE(rm::correct_opacity(a, 0.5f * float(1 << m)), tol) << a << " " << tol;
      }
      if (m < kMaxStepClass) {
        EXPECT_GT(rm::correct_opacity(a, 0.5f * float(2 << m)), tol) << a << " " << tol;
      }
    }
}
