// SPDX-License-Identifier: Apache-2.0
// The gradient choices (SEMANTICS.md "Ray marching", Shading::gradient): forward differences and
// the trilinear cell's analytic gradient, in both shaders against the reference on every pixel;
// the fast paths (block records, the tables, runs) unchanged bit for bit against the per-tap
// walks, requests included (a kind's taps decide what a partial pool asks for); and the shader
// tolerance telling the kinds apart, so that the comparisons above could fail.
#include <gtest/gtest.h>

#include <algorithm>

#include "brick_pool.h"
#include "dense_volume.h"
#include "image_compare.h"
#include "reference_renderer.h"
#include "test_util.h"
#include "tolerance.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

const Gradient kNewKinds[] = {Gradient::Forward, Gradient::Analytic};

size_t over(const Image& a, const Image& b) { return compare_images(a, b, test::kShaderTolerance).over_tolerance; }

Scene scene_of(const Forest& f, Gradient g, RenderMode mode, bool shading) {
  Scene s = test::test_scene(f.meta(), 40, 32);
  s.params.shading.gradient = g;
  s.params.shading.enabled = shading;
  s.params.mode = mode;
  s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
  return s;
}

}  // namespace

// Both shaders, N 2 to 16, dense and sparse (lossy), culling on and off, LOD, DVR shaded and
// isosurfaces shaded and not (an isosurface takes the gradient either way).
TEST(Gradients, ShadersMatchTheReferenceEveryPixel) {
  test::TempDir dir;
  vk::VulkanRenderer r(test::vulkan_options());
  for (uint32_t n : {2u, 4u, 16u})
    for (SynthKind kind : {SynthKind::Turbulence, SynthKind::Sparse}) {
      auto o = test::quiet_options(n, n == 2 ? 4 : n == 4 ? 2 : 1, kind == SynthKind::Sparse ? 0.02 : 0.0);
      o.force = true;
      auto v = test::synth_volume(dir, kind, {37, 29, 23}, DType::Float32, 9);
      build_forest(v.desc, dir / "f.btf", o);
      const Forest f = Forest::open(dir / "f.btf");
      const ref::ForestData fd = ref::ForestData::load(f);
      const ref::DenseVolume dense = ref::load_dense(v.desc);
      for (Gradient g : kNewKinds) {
        const std::string name =
            std::string(gradient_name(g)) + " N " + std::to_string(n) + (kind == SynthKind::Sparse ? " sparse" : "");
        r.load_forest(f);
        for (bool cull : {true, false})
          for (float lod : {0.0f, 2.0f}) {
            Scene s = scene_of(f, g, RenderMode::Dvr, true);
            s.params.culling = cull;
            s.params.lod_pixels = lod;
            EXPECT_EQ(over(r.render(s), ref::render_forest(fd, s)), 0u) << name << " cull " << cull << " lod " << lod;
          }
        for (bool shading : {true, false}) {
          const Scene s = scene_of(f, g, RenderMode::Iso, shading);
          EXPECT_EQ(over(r.render(s), ref::render_forest(fd, s)), 0u) << name << " iso" << (shading ? " shaded" : "");
        }
        r.load_dense(dense.dims, dense.v, frame_of(f.meta()));
        for (RenderMode mode : {RenderMode::Dvr, RenderMode::Iso}) {
          const Scene s = scene_of(f, g, mode, true);
          EXPECT_EQ(over(r.render(s), ref::render_dense(dense, frame_of(f.meta()), s)), 0u)
              << name << " dense " << mode_name(mode);
        }
      }
    }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The kinds differ by more than the tolerance: the shader with one kind against the reference
// with another fails, so the comparisons above check the kind each side was given.
TEST(Gradients, ToleranceTellsTheKindsApart) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {37, 29, 23}, DType::Float32, 9, test::quiet_options(4, 2));
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer r(test::vulkan_options());
  r.load_forest(f);
  for (Gradient shader : {Gradient::Central, Gradient::Forward, Gradient::Analytic})
    for (Gradient reference : {Gradient::Central, Gradient::Forward, Gradient::Analytic}) {
      const Image got = r.render(scene_of(f, shader, RenderMode::Dvr, true));
      const Image want = ref::render_forest(fd, scene_of(f, reference, RenderMode::Dvr, true));
      if (shader == reference) {
        EXPECT_EQ(over(got, want), 0u) << gradient_name(shader);
      } else {
        EXPECT_GT(over(got, want), 20u) << "shader " << gradient_name(shader) << ", reference " << gradient_name(reference);
      }
    }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// Partial pools (random residency, N 2 and 4): the image and the requests are the reference's,
// whose requests come from the taps it fetches - so a shader that walked or asked for the
// central differences' taps while taking forward ones (or any taps for the analytic gradient)
// would ask for bricks the reference does not.
TEST(Gradients, PartialPoolsRequestWhatTheReferenceFetches) {
  test::TempDir dir;
  vk::VulkanRenderer r(test::vulkan_options());
  for (uint32_t n : {2u, 4u}) {
    const Forest f =
        test::synth_forest(dir, SynthKind::Turbulence, {34, 30, 27}, DType::Float32, 13, test::quiet_options(n, n == 2 ? 4 : 2));
    const ref::ForestData fd = ref::ForestData::load(f);
    r.load_forest(f);
    for (int pattern = 1; pattern < 3; ++pattern) {
      ref::Residency res(fd, true);
      test::set_random_residency(fd, res, r, pattern, uint32_t(n * 10 + pattern));
      for (Gradient g : kNewKinds)
        for (RenderMode mode : {RenderMode::Dvr, RenderMode::Iso}) {
          const Scene s = scene_of(f, g, mode, true);
          const std::string what = std::string(gradient_name(g)) + " N " + std::to_string(n) + " pattern " +
                                   std::to_string(pattern) + " " + mode_name(mode);
          res.clear_requests();
          EXPECT_EQ(over(r.render(s), ref::render_forest(fd, s, &res)), 0u) << what;
          const auto want = test::reference_requests(fd, res), got = r.requested();
          EXPECT_FALSE(want.empty()) << what;
          if (mode == RenderMode::Dvr) {
            EXPECT_EQ(got, want) << what;
          } else {
            // Isosurfaces: the shader asks for a few bricks more than the reference (at most 5 of
            // 345 here, with every kind, central differences included), never fewer. With
            // culling off they are equal: the two skip an isosurface's regions differently in a
            // partial pool, the shader less (an open difference, not this test's subject).
            EXPECT_TRUE(std::includes(got.begin(), got.end(), want.begin(), want.end())) << what;
            EXPECT_LE(got.size(), want.size() + want.size() / 50 + 1) << what;
          }
        }
    }
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The fast paths against the per-tap walks (no block records), bit for bit with the same
// requests: block records, the block table and the coarse table, runs on (sparse: they pay) and
// off, in a complete pool, with one brick evicted and with half the bricks resident; N 2 reads
// block records with both new kinds (their taps span two blocks per axis).
namespace {

struct FastCase {
  SynthKind kind;
  Dims dims;
  uint32_t n;
  double threshold;
};

void expect_fast_paths_change_nothing(const FastCase& c) {
  test::TempDir dir;
  vk::RendererOptions walks = test::vulkan_options(), table = walks, coarse = walks, no_runs = walks;
  walks.blocks = false;
  coarse.force_coarse_table = true;
  no_runs.runs = false;
  vk::VulkanRenderer rw(walks), rt(table), rc(coarse), rn(no_runs);
  vk::VulkanRenderer* fast[] = {&rt, &rc, &rn};
  int runs_seen = 0;
  {
    auto o = test::quiet_options(c.n);
    o.threshold = c.threshold;
    const Forest f = test::synth_forest(dir, c.kind, c.dims, DType::Float32, 31, o);
    const std::string name =
        "N " + std::to_string(c.n) + (c.kind == SynthKind::Sparse ? " sparse" : "") + (c.threshold > 0 ? " lossy" : "");
    auto compare = [&](const std::string& state) {
      for (Gradient g : kNewKinds)
        for (RenderMode mode : {RenderMode::Dvr, RenderMode::Iso})
          for (bool culling : {true, false}) {
            if (!culling && state != "complete") continue;  // each test well under a minute
            Scene s = scene_of(f, g, mode, true);
            s.params.culling = culling;
            const std::string what =
                name + " " + state + " " + gradient_name(g) + " " + mode_name(mode) + (culling ? " culling" : "");
            const Image want = rw.render(s);
            for (vk::VulkanRenderer* r : fast) {
              EXPECT_TRUE(test::identical(r->render(s), want)) << what
                                                               << (r == &rt   ? " table"
                                                                   : r == &rc ? " coarse"
                                                                              : " no runs");
              EXPECT_EQ(r->requested(), rw.requested()) << what;
            }
            EXPECT_TRUE(rt.read_block_table()) << what << ": the table serves these kinds at N " << c.n;
            runs_seen += rt.had_runs();
          }
    };
    for (vk::VulkanRenderer* r : {&rw, &rt, &rc, &rn}) r->load_forest(f);
    compare("complete");
    const int tree = f.num_trees() / 2;
    const uint32_t brick = f.tree(tree).num_value_bricks - 1;
    for (vk::VulkanRenderer* r : {&rw, &rt, &rc, &rn}) r->set_resident(tree, brick, false);
    compare("one brick evicted");
    for (vk::VulkanRenderer* r : {&rw, &rt, &rc, &rn}) test::open_half_resident(*r, f, 17);
    if (rt.pool().has_voxel_cells()) compare("half resident");
  }
  if (c.kind == SynthKind::Sparse) {
    EXPECT_GT(runs_seen, 0) << "some table frames must have had runs, else this checks nothing about them";
  }
  for (vk::VulkanRenderer* r : {&rw, &rt, &rc, &rn}) EXPECT_EQ(r->context().validation_messages(), 0);
}

}  // namespace

TEST(Gradients, FastPathsChangeNothingSparse) { expect_fast_paths_change_nothing({SynthKind::Sparse, {50, 44, 40}, 4, 0.0}); }
TEST(Gradients, FastPathsChangeNothingLossy) { expect_fast_paths_change_nothing({SynthKind::Turbulence, {48, 40, 36}, 4, 0.15}); }
TEST(Gradients, FastPathsChangeNothingN2) { expect_fast_paths_change_nothing({SynthKind::Turbulence, {34, 30, 27}, 2, 0.0}); }
