// SPDX-License-Identifier: Apache-2.0
// Stability where methods fail (issue 6): lossy collapse on a real volume, LOD seams, features
// on brick and tree borders, and degenerate settings (an opaque TF, a step longer than the
// volume). Each test reports its error figures as gtest properties (in the XML output).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "builder.h"
#include "dense_volume.h"
#include "image_compare.h"
#include "reference_renderer.h"
#include "test_util.h"
#include "tolerance.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

Scene scene_of(const ForestMeta& m, int px) { return test::test_scene(m, px, px); }

bool finite(const Image& img) {
  for (float x : img.rgba)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

// Over a sweep of collapse thresholds on a real volume, every voxel stays within the threshold
// (checked in lossy_test.cpp) and the image error against gold grows with the threshold:
// collapsed sets are nested, so each image is built from coarser cells than the one before.
// Errors of different cells can partly cancel in a pixel, so "grows" allows a 2% relative dip
// between neighbouring thresholds; over the sweep the error must grow by far more. The curve
// (RMSE per threshold, as a fraction of the value range) goes to the test's XML output.
void lossy_sweep(const std::string& path, const std::string& name) {
  const test::Volume v = test::load_raw(path);
  test::TempDir dir;
  auto o = test::quiet_options(4);
  o.force = true;
  build_forest(v.desc, dir / "f.btf", o);
  const Forest lossless = Forest::open(dir / "f.btf");
  Scene s = scene_of(lossless.meta(), 64);
  s.params.shading.enabled = false;  // the error of the values, not of their gradients
  const double range = lossless.meta().value_max - lossless.meta().value_min;
  // Semi-transparent over the lower half of the range, so that most of the volume is seen.
  s.tf.lo = float(lossless.meta().value_min);
  s.tf.hi = float(lossless.meta().value_min + 0.5 * range);
  s.tf.table = {{0, 0, 0, 0}, {0.3f, 0.5f, 0.9f, 0.02f}, {1, 0.8f, 0.3f, 0.1f}, {1, 0.3f, 0.1f, 0.4f}};
  const ref::DenseVolume dense = ref::load_dense(v.desc);
  const Image gold = ref::render_dense(dense, frame_of(lossless.meta()), ref::gold_scene(s));
  double prev = 0, first = -1;
  std::string curve;
  for (double frac : {0.0, 0.01, 0.03, 0.1, 0.3}) {
    o.threshold = frac * range;
    build_forest(v.desc, dir / "f.btf", o);
    const Forest f = Forest::open(dir / "f.btf");
    const double e = compare_images(ref::render_forest(ref::ForestData::load(f), s), gold, 0).rmse;
    curve += std::to_string(frac) + ":" + std::to_string(e) + " ";
    EXPECT_GE(e, 0.98 * prev) << name << ": threshold " << frac << " of the range";
    if (first < 0) first = e;
    prev = e;
  }
  ::testing::Test::RecordProperty("rmse_by_threshold_fraction_" + name, curve);
  EXPECT_GT(prev, 3 * first) << name << ": a threshold of 30% of the range must cost accuracy (" << curve << ")";
}

TEST(Stability, LossyImageErrorGrowsWithTheThreshold) {
  lossy_sweep(std::string(BT_ASSETS_DIR) + "/volumes/md_water_density_nachr.raw", "water");
  const std::string ct = test::shared_data("ct_head_invesalius");
  if (!ct.empty()) lossy_sweep(ct, "ct_head");
}

// Level of detail with neighbouring bricks at different levels (a camera close to one face of
// a dense volume: near bricks fine, far ones coarse): no pixel that gold sees as opaque turns
// to background, in both renderers; the seam error is bounded and reported.
TEST(Stability, LodSeamsLeaveNoHoles) {
  test::TempDir dir;
  auto o = test::quiet_options(4, 3);
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {64, 64, 64}, DType::Float32, 21, o);
  const ref::ForestData fd = ref::ForestData::load(f);
  Scene s = scene_of(f.meta(), 64);
  s.camera.center = {32, 32, 32};
  s.camera.eye = {32, 32, -6};  // close to the z = 0 face: projected brick sizes vary along rays
  s.camera.up = {0, 1, 0};
  for (auto& e : s.tf.table) e.a = std::max(e.a, 0.05f);  // every value visible
  const Image gold = ref::render_dense(ref::dense_from_forest(f), frame_of(f.meta()), ref::gold_scene(s));
  vk::VulkanRenderer r(test::vulkan_options());
  r.load_forest(f);
  double first = 0, last = 0;
  for (float lod : {2.0f, 32.0f, 64.0f}) {
    s.params.lod_pixels = lod;
    const Image cpu = ref::render_forest(fd, s), gpu = r.render(s);
    int holes = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x)
        if (gold.at(x, y).a > 0.5f) holes += (cpu.at(x, y).a < 0.25f) + (gpu.at(x, y).a < 0.25f);
    EXPECT_EQ(holes, 0) << "lod " << lod;
    const ImageDiff d = compare_images(cpu, gold, 0);
    RecordProperty("lod_" + std::to_string(int(lod)) + "_max_abs_alpha", std::to_string(d.max_abs[3]));
    RecordProperty("lod_" + std::to_string(int(lod)) + "_rmse", std::to_string(d.rmse));
    EXPECT_LT(d.max_abs[3], 0.5f) << "lod " << lod << ": seam error";
    if (lod == 2.0f) first = d.rmse;
    last = d.rmse;
    EXPECT_EQ(compare_images(gpu, cpu, test::kShaderTolerance).over_tolerance, 0u) << "lod " << lod;
  }
  EXPECT_GT(last, 2 * first) << "coarse LOD must actually stop at coarser bricks";
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// Features exactly on brick and tree borders (planes at x = kN - 1 and kN, a line along a tree
// edge, a voxel at a tree corner) render as the dense volume does, bit for bit, lossless, in
// both renderers and in every mode.
TEST(Stability, FeaturesOnBrickAndTreeBordersRenderAsDense) {
  test::TempDir dir;
  const Dims dims{50, 40, 33};
  std::vector<float> v(size_t(dims[0] * dims[1] * dims[2]), 0.0f);
  const auto at = [&](int64_t x, int64_t y, int64_t z) -> float& { return v[size_t((z * dims[1] + y) * dims[0] + x)]; };
  for (int64_t z = 0; z < dims[2]; ++z)
    for (int64_t y = 0; y < dims[1]; ++y) {
      at(15, y, z) = 1.0f, at(16, y, z) = 0.8f;  // the tree border x = 16 (N 4, D 2), and brick borders
      at(31, y, z) = 0.6f;
      if (y == 16) at(20, y, z) = 0.9f;  // a line on the tree border y = 16
    }
  at(16, 16, 16) = 1.0f;  // a tree corner
  at(32, 32, 32) = 1.0f;
  RawDesc d;
  d.path = dir / "borders.raw";
  d.dims = dims;
  d.dtype = DType::Float32;
  std::vector<std::byte> bytes(v.size() * 4);
  std::memcpy(bytes.data(), v.data(), bytes.size());
  test::write_all(d.path, bytes);
  build_forest(d, dir / "b.btf", test::quiet_options(4, 2));
  const Forest f = Forest::open(dir / "b.btf");
  const ref::ForestData fd = ref::ForestData::load(f);
  const ref::DenseVolume dense = ref::load_dense(d);
  vk::VulkanRenderer rf(test::vulkan_options()), rd(test::vulkan_options());
  rf.load_forest(f);
  rd.load_dense(dense.dims, dense.v, frame_of(f.meta()));
  for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
    for (bool shading : {true, false}) {
      Scene s = scene_of(f.meta(), 48);
      s.tf.lo = 0, s.tf.hi = 1;
      s.params.mode = mode;
      s.params.iso_value = 0.5f;
      s.params.shading.enabled = shading;
      const std::string what = std::string(mode_name(mode)) + (shading ? " shaded" : "");
      EXPECT_TRUE(test::identical(ref::render_forest(fd, s), ref::render_dense(dense, frame_of(f.meta()), s))) << what;
      EXPECT_TRUE(test::identical(rf.render(s), rd.render(s))) << what;
    }
  EXPECT_EQ(rf.context().validation_messages(), 0);
}

// Degenerate settings give stable, finite images that the shader and the reference agree on: an
// all-opaque TF (every ray ends at its first sample), a step longer than the volume (one sample
// per ray), and both at once.
TEST(Stability, OpaqueTfAndHugeStep) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {30, 26, 21}, DType::Float32, 2, test::quiet_options(4, 2));
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer r(test::vulkan_options());
  r.load_forest(f);
  // 0: opaque TF; 1: a step longer than the volume; 2: both; 3: an all-transparent TF.
  for (int c = 0; c < 4; ++c) {
    Scene s = scene_of(f.meta(), 32);
    if (c == 0 || c == 2) s.tf.table = {{0.3f, 0.6f, 0.9f, 1.0f}, {1, 0.5f, 0.2f, 1.0f}};
    if (c == 1 || c == 2) s.params.step = 100.0f;
    if (c == 3) {
      s.tf.table = {{0.3f, 0.6f, 0.9f, 0.0f}, {1, 0.5f, 0.2f, 0.0f}};
      s.params.background = {0.2f, 0.4f, 0.6f};  // not black: a blank image must not pass
    }
    const Image cpu = ref::render_forest(fd, s), gpu = r.render(s);
    EXPECT_TRUE(finite(cpu) && finite(gpu)) << "case " << c;
    EXPECT_EQ(compare_images(gpu, cpu, test::kShaderTolerance).over_tolerance, 0u) << "case " << c;
    if (c == 0) {
      EXPECT_EQ(cpu.at(16, 16).a, 1.0f) << "an opaque TF ends the ray at its first sample";
    }
    if (c == 3) {  // nothing but the background, in both renderers, every pixel
      for (const Image* img : {&cpu, &gpu})
        for (int y = 0; y < img->height; ++y)
          for (int x = 0; x < img->width; ++x) {
            const auto p = img->at(x, y);
            ASSERT_TRUE(p.a == 0.0f && p.r == s.params.background.r && p.g == s.params.background.g &&
                        p.b == s.params.background.b)
                << (img == &cpu ? "cpu" : "gpu") << " pixel " << x << "," << y;
          }
    }
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}
