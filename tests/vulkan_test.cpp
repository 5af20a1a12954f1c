// SPDX-License-Identifier: Apache-2.0
// The Vulkan renderer (lavapipe here) against the CPU reference, every pixel, with the validation
// layer on and required to stay silent.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <random>

#include "brick_pool.h"
#include "vk_image.h"
#include "dense_volume.h"
#include "errors.h"
#include "forest_walk.h"
#include "gpu_layout.h"
#include "image_compare.h"
#include "reference_renderer.h"
#include "test_util.h"
#include "tolerance.h"
#include "volume_reader.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

vk::RendererOptions test_options() { return test::vulkan_options(); }

Scene scene_for(const ForestMeta& m, int w, int h) { return test::test_scene(m, w, h); }

void expect_close(const Image& gpu, const Image& ref, const std::string& what) {
  const ImageDiff d = compare_images(gpu, ref, test::kShaderTolerance);
  EXPECT_EQ(d.over_tolerance, 0u) << what << ": max abs " << d.max_abs[0] << " " << d.max_abs[1] << " " << d.max_abs[2] << " "
                                  << d.max_abs[3] << " at " << d.worst_x << "," << d.worst_y;
}

class VulkanVsReference : public ::testing::TestWithParam<uint32_t> {};

TEST_P(VulkanVsReference, BricktreeAndDenseMatchEveryPixel) {
  const uint32_t n = GetParam();
  test::TempDir dir;
  vk::VulkanRenderer r(test_options());
  for (SynthKind kind : {SynthKind::Turbulence, SynthKind::Sparse}) {
    auto v = test::synth_volume(dir, kind, {37, 29, 23}, DType::Float32, 9);
    auto o = test::quiet_options(n, n == 2 ? 4 : n == 4 ? 2 : 1, kind == SynthKind::Sparse ? 0.02 : 0.0);
    o.force = true;
    build_forest(v.desc, dir / "f.btf", o);
    const Forest f = Forest::open(dir / "f.btf");
    const ref::ForestData fd = ref::ForestData::load(f);
    Scene s = scene_for(f.meta(), 40, 32);
    r.load_forest(f);
    for (bool reuse : {false, true})
      for (bool cull : {false, true})
        for (float lod : {0.0f, 2.0f}) {
          s.params.neighbour_reuse = reuse;
          s.params.culling = cull;
          s.params.lod_pixels = lod;
          expect_close(r.render(s), ref::render_forest(fd, s),
                       "N " + std::to_string(n) + " reuse " + std::to_string(reuse) + " cull " + std::to_string(cull) + " lod " +
                           std::to_string(lod));
        }
    const ref::DenseVolume dense = ref::load_dense(v.desc);
    r.load_dense(dense.dims, dense.v, frame_of(f.meta()));
    s.params.lod_pixels = 0;
    expect_close(r.render(s), ref::render_dense(dense, frame_of(f.meta()), s), "dense");
  }
  EXPECT_EQ(r.context().validation_messages(), 0) << "the validation layer must stay silent";
}

INSTANTIATE_TEST_SUITE_P(AllBrickSizes, VulkanVsReference, ::testing::Values(2u, 4u, 8u, 16u));

// On the shader itself: culling and neighbour reuse change nothing, bit for bit, and the
// bricktree shader over a lossless, fully resident forest equals the dense shader, bit for bit;
// for every stored type (the pool holds uint8/uint16/int16/float32 as they are on disk).
TEST(VulkanExactness, CullingReuseAndDenseEqualBitForBit) {
  test::TempDir dir;
  vk::VulkanRenderer r(test_options());
  for (DType type : {DType::UInt8, DType::UInt16, DType::Int16, DType::Float32})
    for (uint32_t n : {4u, 16u}) {
      auto v = test::synth_volume(dir, SynthKind::Sparse, {41, 35, 30}, type, 5);
      auto o = test::quiet_options(n, n == 4 ? 2 : 1);
      o.force = true;
      build_forest(v.desc, dir / "f.btf", o);
      const Forest f = Forest::open(dir / "f.btf");
      r.load_forest(f);
      const ref::DenseVolume dense = ref::load_dense(v.desc);
      vk::VulkanRenderer d(test_options());
      d.load_dense(dense.dims, dense.v, frame_of(f.meta()));
      // The dense baseline as it holds integer volumes: packed as stored, read from the file.
      std::optional<vk::VulkanRenderer> packed;
      if (type != DType::Float32) {
        packed.emplace(test_options());
        packed->load_dense(*open_raw(v.desc), frame_of(f.meta()));
      }
      for (bool shading : {true, false}) {
        Scene s = scene_for(f.meta(), 40, 36);
        s.params.shading.enabled = shading;
        s.params.culling = false;
        s.params.neighbour_reuse = false;
        const Image plain = r.render(s);
        s.params.culling = true;
        EXPECT_TRUE(test::identical(r.render(s), plain)) << "culling, N " << n;
        s.params.neighbour_reuse = true;
        const Image both = r.render(s);
        EXPECT_TRUE(test::identical(both, plain)) << "culling + reuse, N " << n;
        s.params.culling = false;
        EXPECT_TRUE(test::identical(r.render(s), plain)) << "reuse, N " << n;
        EXPECT_TRUE(test::identical(d.render(s), plain)) << "dense shader vs bricktree shader, N " << n;
        if (packed) {
          EXPECT_TRUE(test::identical(packed->render(s), plain)) << "packed dense shader vs bricktree shader, N " << n;
        }
        // The pool keeps the forest's type; the shader widens to float exactly as the reference.
        expect_close(both, ref::render_forest(ref::ForestData::load(f), s),
                     std::string("vs reference, ") + std::string(dtype_name(type)));
      }
      EXPECT_EQ(d.context().validation_messages(), 0);
      if (packed) {
        EXPECT_EQ(packed->context().validation_messages(), 0);
      }
    }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// A partially resident pool: missing bricks fall back to their parent's cell and are requested;
// the image and the set of requests match the reference given the same residency.
TEST(VulkanResidency, PartialPoolMatchesTheReferenceAndRequestsTheSameBricks) {
  test::TempDir dir;
  vk::VulkanRenderer r(test_options());
  for (uint32_t n : {2u, 4u}) {
    auto v = test::synth_volume(dir, SynthKind::Turbulence, {34, 30, 27}, DType::Float32, 13);
    auto o = test::quiet_options(n, n == 2 ? 4 : 2);
    o.force = true;
    build_forest(v.desc, dir / "f.btf", o);
    const Forest f = Forest::open(dir / "f.btf");
    const ref::ForestData fd = ref::ForestData::load(f);
    r.load_forest(f);
    for (int pattern = 0; pattern < 3; ++pattern) {
      ref::Residency res(fd, true);
      test::set_random_residency(fd, res, r, pattern, uint32_t(n * 10 + pattern));
      for (bool lod : {false, true}) {
        Scene s = scene_for(f.meta(), 40, 36);
        s.params.lod_pixels = lod ? 3.0f : 0.0f;
        res.clear_requests();
        const Image want = ref::render_forest(fd, s, &res);
        const Image got = r.render(s);
        expect_close(got, want, "N " + std::to_string(n) + " pattern " + std::to_string(pattern));
        const std::vector<std::pair<int, uint32_t>> want_req = test::reference_requests(fd, res);
        EXPECT_EQ(r.requested(), want_req) << "N " << n << " pattern " << pattern << " lod " << lod;
        EXPECT_FALSE(want_req.empty()) << "a pool missing bricks must request some";
      }
    }
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// Formerly a known bug: on these sparse volumes (one tree of 256^3, N = 4, D = 4) at low
// resolution, about 9-15 pixels of the shaded bricktree image differed from the reference by up
// to 0.25 in alpha, while C++ ports of the shader's fetch and sample path agreed. The cause was
// lavapipe's shared loop-iteration limit (see VulkanVsReferenceLongRays); these scenes stay.
TEST(VulkanVsReferenceShadedSparse, FormerlyFailingScenes) {
  vk::VulkanRenderer r(test_options());
  for (int64_t size : {170, 200}) {
    test::TempDir dir;
    const Forest f = test::synth_forest(dir, SynthKind::Sparse, {size, size, size}, DType::Float32, 1, test::quiet_options(4));
    const ref::ForestData fd = ref::ForestData::load(f);
    r.load_forest(f);
    for (int px : {96, 128}) {
      Scene s;
      s.camera = default_camera(frame_of(f.meta()), px, px);
      s.tf = default_transfer_function(f.meta());
      expect_close(r.render(s), ref::render_forest(fd, s), "sparse " + std::to_string(size) + "^3 at " + std::to_string(px));
    }
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

TEST(VulkanVsReferenceCamera, OrthographicInsideAndRealVolume) {
  const auto v = test::load_raw(std::string(BT_ASSETS_DIR) + "/volumes/md_water_density_nachr.raw");
  test::TempDir dir;
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
  const Forest f = Forest::open(dir / "f.btf");
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer r(test_options());
  r.load_forest(f);
  Scene s = scene_for(f.meta(), 48, 48);
  s.tf = load_transfer_function(std::string(BT_ASSETS_DIR) + "/tf/water_density.json");
  expect_close(r.render(s), ref::render_forest(fd, s), "perspective");
  s.camera.orthographic = true;
  expect_close(r.render(s), ref::render_forest(fd, s), "orthographic");
  s.camera.orthographic = false;
  s.camera.eye = {20, 21, 30};
  expect_close(r.render(s), ref::render_forest(fd, s), "inside");
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The form of the mutation test: the shader's copy of one brick is wrong, the reference's
// is not.
TEST(VulkanVsReferenceMutation, OneWrongBrickOnTheShaderSideIsCaught) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {32, 32, 32}, DType::Float32, 2, test::quiet_options(4, 2));
  const ref::ForestData fd = ref::ForestData::load(f);
  Scene s = scene_for(f.meta(), 48, 48);
  const Image want = ref::render_forest(fd, s);
  for (size_t seg : {size_t(0), size_t(32) << 10}) {  // one pool segment, and several
    vk::RendererOptions o = test_options();
    o.pool_segment_bytes = seg;
    vk::VulkanRenderer r(o);
    r.load_forest(f);
    expect_close(r.render(s), want, "intact");
    const int tree = f.tree_of_voxel(16, 16, 16);
    const TreeData& t = fd.trees[size_t(tree)];
    const uint32_t b = uint32_t(t.num_value_bricks() / 2);
    std::vector<float> vals(64);
    std::memcpy(vals.data(), t.values.data() + size_t(b) * 64 * 4, 64 * 4);
    for (float& x : vals) x += 0.1f * float(f.meta().value_max - f.meta().value_min);
    r.write_brick(tree, b, reinterpret_cast<const std::byte*>(vals.data()));
    const ImageDiff d = compare_images(r.render(s), want, test::kShaderTolerance);
    EXPECT_GT(d.over_tolerance, 0u) << "one wrong Valuebrick in the pool must fail the comparison";
    EXPECT_EQ(r.context().validation_messages(), 0);
  }
}

TEST(VulkanVsReferenceMutation, OneWrongBrickIsCaught) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {32, 32, 32}, DType::Float32, 2, test::quiet_options(4, 2));
  ref::ForestData fd = ref::ForestData::load(f);
  Scene s = scene_for(f.meta(), 48, 48);
  vk::VulkanRenderer r(test_options());
  r.load_forest(f);
  const Image gpu = r.render(s);
  expect_close(gpu, ref::render_forest(fd, s), "intact");
  TreeData& t = fd.trees[size_t(f.tree_of_voxel(16, 16, 16))];
  const uint32_t b = uint32_t(t.num_value_bricks() / 2);
  float* vals = reinterpret_cast<float*>(t.values.data()) + size_t(b) * 64;
  for (int i = 0; i < 64; ++i) vals[i] += 0.1f * float(f.meta().value_max - f.meta().value_min);
  fd.refresh_values();
  const ImageDiff d = compare_images(gpu, ref::render_forest(fd, s), test::kShaderTolerance);
  EXPECT_GT(d.over_tolerance, 0u) << "one wrong Valuebrick must fail the comparison";
}

TEST(VulkanPipelineCache, WrittenOnFirstStartAndReused) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {12, 12, 12}, DType::Float32, 7, test::quiet_options(4));
  vk::RendererOptions o = test_options();
  o.pipeline_cache_dir = dir / "cache";
  Image first;
  {
    vk::VulkanRenderer r(o);
    r.load_forest(f);
    first = r.render(scene_for(f.meta(), 16, 16));
  }
  size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "cache")) {
    EXPECT_GT(std::filesystem::file_size(e.path()), 0u);
    ++files;
  }
  EXPECT_EQ(files, 1u);         // one pipeline variant used: bricktree, shading on, LOD off
  vk::VulkanRenderer again(o);  // starts from the cache
  again.load_forest(f);
  const Image second = again.render(scene_for(f.meta(), 16, 16));
  EXPECT_EQ(compare_images(first, second, 0).over_tolerance, 0u);
  EXPECT_EQ(again.context().validation_messages(), 0);
}

// A pool in several segments (forced small) renders exactly as a pool in one.
TEST(VulkanPool, SegmentedPoolRendersTheSameImage) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {30, 26, 22}, DType::Float32, 8, test::quiet_options(4, 2));
  const uint64_t value_bytes = f.meta().num_value_bricks * 64 * 4;
  Scene s = scene_for(f.meta(), 40, 40);
  vk::VulkanRenderer one(test_options());
  one.load_forest(f);
  const Image whole = one.render(s);
  vk::RendererOptions o = test_options();
  o.pool_segment_bytes = 16 << 10;  // 16 KiB segments
  ASSERT_GT(value_bytes, 4u * o.pool_segment_bytes) << "the test forest must span several segments";
  ASSERT_LE(value_bytes, 8u * o.pool_segment_bytes);
  vk::VulkanRenderer seg(o);
  seg.load_forest(f);
  // The whole pool is read one word to a texel, the segmented one four (BrickPool::texel_words);
  // forced, one segment two or four: the same image, from the block table and walked (LOD).
  EXPECT_EQ(one.pool().texel_words(), 1u);
  EXPECT_EQ(seg.pool().texel_words(), 4u);
  EXPECT_TRUE(test::identical(seg.render(s), whole));
  Scene lod = s;
  lod.params.lod_pixels = 2.0f;
  const Image whole_lod = one.render(lod);
  for (uint32_t words : {2u, 4u}) {
    vk::RendererOptions w = test_options();
    w.debug_texel_words = words;
    vk::VulkanRenderer forced(w);
    forced.load_forest(f);
    EXPECT_EQ(forced.pool().texel_words(), words);
    EXPECT_EQ(forced.pool().segments().size(), 1u);
    EXPECT_TRUE(test::identical(forced.render(s), whole)) << words << " words a texel";
    EXPECT_TRUE(forced.read_block_table());
    EXPECT_TRUE(test::identical(forced.render(lod), whole_lod)) << words << " words a texel, LOD";
    EXPECT_EQ(forced.context().validation_messages(), 0);
  }
  expect_close(seg.render(s), ref::render_forest(ref::ForestData::load(f), s), "segmented pool");
  o.pool_segment_bytes = 4 << 10;  // would need more than 8 segments
  vk::VulkanRenderer too_small(o);
  try {
    too_small.load_forest(f);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pool segments"), std::string::npos) << e.what();
  }
  EXPECT_EQ(seg.context().validation_messages(), 0);
}

TEST(VulkanDevice, UnknownDeviceListsTheDevices) {
  vk::RendererOptions o;
  o.context.device = "no-such-gpu";
  try {
    vk::VulkanRenderer r(o);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no device matches 'no-such-gpu'; devices: 0: "), std::string::npos) << e.what();
  }
}

// The render target is a storage image: one beyond the device's limit is refused with the limit
// named, before anything is dispatched.
TEST(VulkanImage, TargetBeyondTheDeviceLimitIsAClearError) {
  vk::VulkanRenderer r(test_options());
  const uint32_t max = r.context().properties().limits.maxImageDimension2D;
  try {
    vk::StorageImage too_wide(r.context(), max + 1, 4);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds maxImageDimension2D (" + std::to_string(max) + ")"), std::string::npos)
        << e.what();
  }
  vk::StorageImage fits(r.context(), 4, 3);
  EXPECT_EQ(fits.width(), 4u);
  EXPECT_EQ(fits.height(), 3u);
}

}  // namespace

// The shader's walk on its own, every voxel of volumes large enough for several hundred
// thousand bricks: fetch must return the voxel exactly (lossless), and the sample at voxel + 0.25
// must match the reference's sample.
TEST(VulkanProbe, FetchReturnsEveryVoxelExactly) {
  for (int64_t edge : {64, 128}) {
    test::TempDir dir;
    auto v = test::synth_volume(dir, SynthKind::Turbulence, {edge, edge, edge}, DType::Float32, 3);
    build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
    const Forest f = Forest::open(dir / "f.btf");
    const ref::ForestData fd = ref::ForestData::load(f);
    const ref::ForestSampler sampler(fd, nullptr, ref::Lod{}, true);
    vk::VulkanRenderer r(test_options());
    r.load_forest(f);
    const auto got = r.probe(scene_for(f.meta(), 8, 8));
    const auto raw = test::read_all(v.desc.path);
    const float* want = reinterpret_cast<const float*>(raw.data());
    size_t bad_fetch = 0, bad_sample = 0, first_bad = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      const int64_t x = int64_t(i) % edge, y = int64_t(i) / edge % edge, z = int64_t(i) / (edge * edge);
      if (got[i].x != want[i] && bad_fetch++ == 0) first_bad = i;
      const glm::vec3 vx = glm::vec3(float(x), float(y), float(z));
      const float s = sampler.sample(vx + glm::vec3(0.25f)), s2 = sampler.sample(vx + glm::vec3(0.25f, -0.75f, 1.25f));
      if (std::fabs(got[i].y - s) > 1e-5f * std::max(1.0f, std::fabs(s))) ++bad_sample;
      if (std::fabs(got[i].z - s2) > 1e-5f * std::max(1.0f, std::fabs(s2))) ++bad_sample;
    }
    EXPECT_EQ(bad_fetch, 0u) << edge << "^3: first wrong voxel " << first_bad << " got " << got[first_bad].x << " want "
                             << want[first_bad];
    EXPECT_EQ(bad_sample, 0u) << edge << "^3";
    EXPECT_EQ(r.context().validation_messages(), 0);
  }
}

// Long rays: lavapipe ends all loops of an invocation after 65535 iterations in total, which
// rays of a few hundred shaded steps through a tree exceed; the shader marches in passes
// (shaders/march.glsl). Before that, these scenes differed in 72-258 of 4096 pixels.
TEST(VulkanVsReferenceLongRays, ShadedTurbulence128MatchesWithAndWithoutReuse) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {128, 128, 128}, DType::Float32, 1, test::quiet_options(4));
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer r(test_options());
  r.load_forest(f);
  Scene s;
  s.camera = default_camera(frame_of(f.meta()), 64, 64);
  s.tf = default_transfer_function(f.meta());
  for (bool reuse : {true, false}) {
    s.params.neighbour_reuse = reuse;
    expect_close(r.render(s), ref::render_forest(fd, s), std::string("reuse ") + (reuse ? "on" : "off"));
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The dense baseline's macrocell skipping: exact (culling on == off, bit for bit), and it must
// actually skip: with every macrocell marked (a test switch), an opaque TF shows only the
// background.
TEST(VulkanExactness, DenseMacrocellSkippingIsExact) {
  test::TempDir dir;
  vk::VulkanRenderer d(test_options());
  for (const Dims& dims : {Dims{41, 35, 30}, Dims{70, 33, 57}}) {
    auto v = test::synth_volume(dir, SynthKind::Sparse, dims, DType::Float32, 9);
    const ref::DenseVolume dense = ref::load_dense(v.desc);
    VolumeFrame fr;
    fr.dims = dims;
    d.load_dense(dense.dims, dense.v, fr);
    ForestMeta m;
    m.dims = dims;
    m.value_min = *std::min_element(dense.v.begin(), dense.v.end());
    m.value_max = *std::max_element(dense.v.begin(), dense.v.end());
    for (bool shading : {true, false}) {
      Scene s = scene_for(m, 44, 38);
      s.tf = default_transfer_function(m);
      s.params.shading.enabled = shading;
      s.params.culling = false;
      const Image plain = d.render(s);
      s.params.culling = true;
      EXPECT_TRUE(test::identical(d.render(s), plain)) << "dims " << dims[0] << (shading ? " shaded" : "");
      expect_close(plain, ref::render_dense(dense, fr, s), "dense shader vs reference");
    }
    // Every macrocell marked: an opaque TF must show only the background, so the marks are read.
    vk::RendererOptions all = test_options();
    all.debug_cull_everything = true;
    vk::VulkanRenderer skipper(all);
    skipper.load_dense(dense.dims, dense.v, fr);
    Scene s = scene_for(m, 20, 20);
    s.tf = default_transfer_function(m);
    for (auto& e : s.tf.table) e.a = 1.0f;
    s.params.background = glm::vec3(0.25f, 0.5f, 0.75f);
    EXPECT_FALSE(test::identical(skipper.render(s), d.render(s)));
    const Image bg = skipper.render(s);
    for (int y = 0; y < bg.height; ++y)
      for (int x = 0; x < bg.width; ++x) ASSERT_EQ(bg.at(x, y), glm::vec4(0.25f, 0.5f, 0.75f, 0.0f)) << x << "," << y;
    EXPECT_EQ(skipper.context().validation_messages(), 0);
  }
  EXPECT_EQ(d.context().validation_messages(), 0);
}

// Renders each case with default options (with specialise_on false: the request and run code
// kept for full pools too) and with `off` (one optimisation switched off), over roots-only, a
// random half and a full pool, shading on and off, LOD off and on: the images must be identical
// bit for bit and the requested bricks the same.
struct ExactCase {
  Dims dims;
  uint32_t n, depth;
  double threshold;
  int w;
};
static void expect_unchanged_by(const vk::RendererOptions& off, const std::vector<ExactCase>& cases, uint64_t seed,
                                unsigned rng_seed, bool isosurface = false, bool iso_requests = true, bool specialise_on = true) {
  test::TempDir dir;
  vk::RendererOptions on = test_options();
  on.specialise = specialise_on;
  vk::VulkanRenderer with(on), without(off);
  for (const ExactCase& c : cases) {
    auto o = test::quiet_options(c.n, c.depth);
    o.threshold = c.threshold;
    o.force = true;
    const Forest f = test::synth_forest(dir, SynthKind::Turbulence, c.dims, DType::Float32, seed, o);
    for (int pattern = 0; pattern < 3; ++pattern) {
      for (vk::VulkanRenderer* r : {&with, &without}) {
        if (pattern == 2) {
          r->load_forest(f);
          continue;
        }
        r->open_forest(f, 0);
        std::mt19937 rng(rng_seed);
        if (pattern == 1)
          for (int t = 0; t < f.num_trees(); ++t)
            for (uint32_t b = 1; b < f.tree(t).num_value_bricks; ++b)
              if (rng() % 2) r->set_resident(t, b, true);
      }
      for (bool shading : {true, false})
        for (bool lod : {false, true}) {
          Scene s = scene_for(f.meta(), c.w, c.w - 4);
          s.params.shading.enabled = shading;
          s.params.lod_pixels = lod ? 2.0f : 0.0f;
          const std::string what = "N " + std::to_string(c.n) + " dims " + std::to_string(c.dims[0]) + " trees " +
                                   std::to_string(f.num_trees()) + " pattern " + std::to_string(pattern) +
                                   (shading ? " shaded" : "") + (lod ? " lod" : "");
          EXPECT_TRUE(test::identical(with.render(s), without.render(s))) << what;
          EXPECT_EQ(with.requested(), without.requested()) << what;
        }
      if (!isosurface) continue;
      // An isosurface takes a gradient even with shading off.
      Scene iso = scene_for(f.meta(), c.w, c.w - 4);
      iso.params.shading.enabled = false;
      iso.params.mode = RenderMode::Iso;
      iso.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
      const std::string what = "N " + std::to_string(c.n) + " pattern " + std::to_string(pattern) + " isosurface";
      EXPECT_TRUE(test::identical(with.render(iso), without.render(iso))) << what;
      if (iso_requests) {
        EXPECT_EQ(with.requested(), without.requested()) << what;
      }
    }
  }
  EXPECT_EQ(with.context().validation_messages(), 0);
  EXPECT_EQ(without.context().validation_messages(), 0);
}

// Runs (march.glsl): samples inside one final cell composited without fetching must give the
// image of the full path bit for bit, and ask for the same bricks. Coarse cells are where runs
// happen: roots only, a random half of the pool, a lossy forest (collapsed cells that are not
// constant), LOD, shading on and off, and rays long enough for several passes; full pools with
// the run code kept (the renderer leaves it out where runs would be rare).
TEST(VulkanExactness, RunsChangeNothingN2) {
  vk::RendererOptions off = test_options();
  off.runs = false;
  // Isosurfaces: the image only. A ray samples the first step of every skipped region (a crossing
  // may lie between it and the step before), and where a run ends decides which step that is,
  // so the bricks it asks for can differ; the converged image cannot (RENDERING.md "Runs").
  expect_unchanged_by(off, {{{34, 30, 27}, 2, 0, 0.0, 40}}, 3, 7, true, false, false);
}
// One forest per test, each of these well under a minute on a busy 2-core machine (the three
// in one test took 157 s there).
TEST(VulkanExactness, RunsChangeNothingLossyN4) {
  vk::RendererOptions off = test_options();
  off.runs = false;
  expect_unchanged_by(off, {{{60, 52, 47}, 4, 0, 0.15, 36}}, 3, 7, true, false, false);
}
TEST(VulkanExactness, RunsChangeNothingLongRays) {
  vk::RendererOptions off = test_options();
  off.runs = false;
  expect_unchanged_by(off, {{{128, 128, 128}, 4, 0, 0.0, 24}}, 3, 7, true, false, false);
}

// Block records (bricktree.comp): one walk per N-aligned block of a sample's taps must give the
// image of one walk per tap bit for bit, and ask for the same bricks - for every brick size it
// applies to (N 2 unshaded only), a lossy forest, many trees (blocks that meet at tree borders)
// and long rays.
// One forest per test, so that each stays well under a minute on a busy 2-core machine (three
// to a test took 233-330 s there).
static void expect_blocks_change_nothing(const ExactCase& c) {
  vk::RendererOptions off = test_options();
  off.blocks = false;
  expect_unchanged_by(off, {c}, 5, 11, true);
}
TEST(VulkanExactness, BlockRecordsChangeNothingN2) { expect_blocks_change_nothing({{34, 30, 27}, 2, 0, 0.0, 32}); }
TEST(VulkanExactness, BlockRecordsChangeNothingLossyN4) { expect_blocks_change_nothing({{60, 52, 47}, 4, 0, 0.15, 32}); }
TEST(VulkanExactness, BlockRecordsChangeNothingDepth2Trees) { expect_blocks_change_nothing({{61, 45, 38}, 4, 2, 0.0, 32}); }
TEST(VulkanExactness, BlockRecordsChangeNothingN8) { expect_blocks_change_nothing({{70, 66, 50}, 8, 0, 0.0, 28}); }
TEST(VulkanExactness, BlockRecordsChangeNothingN16) { expect_blocks_change_nothing({{90, 70, 65}, 16, 0, 0.0, 28}); }
TEST(VulkanExactness, BlockRecordsChangeNothingLongRays) { expect_blocks_change_nothing({{128, 128, 128}, 4, 0, 0.0, 20}); }

// The block table (BrickPool::update_block_table, BT_VARIANT_BLOCKS 3): a complete pool's
// records read from the table must give the walked records' images bit for bit - every mode,
// shaded and not, culling on and off; brick sizes 2 (unshaded only) to 16, several trees, uint8,
// lossy and sparse forests (collapsed cells: the table's cell entries), with runs in both where
// they pay (sparse, lossy: a run's cell from the table's cell sizes) and with runs off in both.
// Partial pools read it too, and ask for what the walks would: a random half of the bricks
// resident, a brick evicted (the table rewritten without it) and returned. LOD always walks.
struct BlockTableCase {
  SynthKind kind;
  Dims dims;
  uint32_t n, depth;
  double threshold;
  DType type;
};

// The complete pool (two TF changes, every mode, LOD) or the partial ones (a brick evicted and
// returned, half resident): one test each, so that each stays under a minute on a busy machine.
enum class Pools { Complete, Partial };
static void expect_block_table_unchanged(const std::vector<BlockTableCase>& cases, Pools pools, bool runs = false,
                                         bool coarse = false) {
  test::TempDir dir;
  vk::RendererOptions table = test_options(), walked = test_options();
  table.runs = walked.runs = runs;
  table.force_coarse_table = coarse;
  walked.block_table = false;
  vk::VulkanRenderer on(table), off(walked);
  int runs_seen = 0, cuts_in_table = 0;
  size_t aprons_seen = 0;  // blocks of partial pools whose box skips one voxel past its far faces
  for (const BlockTableCase& c : cases) {
    auto o = test::quiet_options(c.n, c.depth);
    o.threshold = c.threshold;
    o.force = true;
    const Forest f = test::synth_forest(dir, c.kind, c.dims, c.type, 31, o);
    for (vk::VulkanRenderer* r : {&on, &off}) r->load_forest(f);
    const std::string name = "N " + std::to_string(c.n) + " trees " + std::to_string(f.num_trees()) + " threshold " +
                             std::to_string(c.threshold) + (c.kind == SynthKind::Sparse ? " sparse" : "") +
                             (c.type == DType::UInt8 ? " uint8" : "");
    // A block skipped as a box of its own (skip level 1 + depth - 1, update_skip_blocks) is one
    // whose walks find no child missing (the block table's miss entries after its records and
    // cell bytes): skipping it must lose no request.
    auto no_lost_request = [&](const std::string& what) {
      const size_t blocks = on.pool().block_table_entries();
      const auto* skip = static_cast<const uint8_t*>(on.pool().skip_blocks().data());
      const auto* miss = static_cast<const int32_t*>(on.pool().block_table().data()) + blocks + (blocks + 3) / 4;
      size_t lost = 0;
      for (size_t b = 0; b < blocks; ++b) {
        lost += (skip[b] & (BT_SKIP_APRON - 1)) == f.meta().depth && miss[b] >= 0;
        aprons_seen += pools == Pools::Partial && on.pool().can_miss() && skip[b] >= BT_SKIP_APRON;
      }
      EXPECT_EQ(lost, 0u) << what;
    };
    auto compare = [&](const std::string& state, bool expect_table) {
      for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
        for (bool shading : {true, false})
          for (bool culling : {true, false}) {
            Scene s = scene_for(f.meta(), 28, 24);
            s.params.mode = mode;
            s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
            s.params.shading.enabled = shading;
            s.params.culling = culling;
            const std::string what =
                name + " " + state + " " + mode_name(mode) + (shading ? " shaded" : "") + (culling ? " culling" : "");
            EXPECT_TRUE(test::identical(on.render(s), off.render(s))) << what;
            // Block records (and so the table) need two blocks per axis to hold a gradient's taps.
            const bool records = c.n >= 4 || (!shading && mode != RenderMode::Iso);
            EXPECT_EQ(on.read_block_table(), expect_table && records) << what;
            EXPECT_EQ(on.read_coarse_table(), coarse && on.read_block_table()) << what;
            EXPECT_FALSE(off.read_block_table()) << what;
            EXPECT_EQ(on.requested(), off.requested()) << what;
            EXPECT_EQ(on.had_runs(), off.had_runs()) << what;
            if (runs && expect_table) runs_seen += on.had_runs() && on.read_block_table();
            if (culling && mode != RenderMode::Mip && on.read_block_table() && !on.read_coarse_table()) no_lost_request(what);
          }
      // A narrow TF: stand-in cells (means) of bricks that are not culled map to zero opacity,
      // which the skip blocks' one-block boxes may skip only where no walk would ask for a child.
      for (bool shading : {false, true}) {
        Scene narrow = scene_for(f.meta(), 28, 24);
        narrow.tf.lo = float(f.meta().value_min + 0.55 * (f.meta().value_max - f.meta().value_min));
        narrow.params.shading.enabled = shading;
        const std::string what = name + " " + state + " narrow TF" + (shading ? " shaded" : "");
        EXPECT_TRUE(test::identical(on.render(narrow), off.render(narrow))) << what;
        EXPECT_EQ(on.requested(), off.requested()) << what;
      }
    };
    if (pools == Pools::Partial) {
      const int tree = f.num_trees() / 2;
      const uint32_t brick = f.tree(tree).num_value_bricks - 1;
      for (vk::VulkanRenderer* r : {&on, &off}) r->set_resident(tree, brick, false);
      compare("one brick evicted", true);
      for (vk::VulkanRenderer* r : {&on, &off}) r->set_resident(tree, brick, true);
      compare("the brick back", true);
      for (vk::VulkanRenderer* r : {&on, &off}) test::open_half_resident(*r, f, 17);
      // The table serves pools whose finest cells are at most N voxels wide: with voxel cells,
      // or down to the level above them (else both walk the variant of roots-only pools).
      const auto coarse_enough = [&] {
        return on.pool().has_voxel_cells() || on.pool().finest_level() + 2 >= int(f.meta().depth);
      };
      compare("half resident", coarse_enough());
      // Every brick of voxel cells out: the table's records are all coarse cells, and what the
      // walks ask for is the finest level.
      const ref::ForestData fd = ref::ForestData::load(f);
      for (int t = 0; t < f.num_trees(); ++t)
        test::walk_bricks(fd.trees[size_t(t)], [&](const test::BrickVisit& v) {
          if (v.cell_size == 1 && v.level > 0)
            for (vk::VulkanRenderer* r : {&on, &off}) r->set_resident(t, v.brick, false);
        });
      ASSERT_FALSE(on.pool().has_voxel_cells()) << name;
      compare("no voxel cells", coarse_enough());
      // A LOD cut there is written into the block table under the same rule (cells at most N
      // wide), else walked: the same image and requests either way.
      for (float px : {1.0f, 16.0f}) {
        Scene lod = scene_for(f.meta(), 28, 24);
        lod.params.lod_pixels = px;
        const std::string what = name + " no voxel cells, lod " + std::to_string(px);
        EXPECT_TRUE(test::identical(on.render(lod), off.render(lod))) << what;
        EXPECT_EQ(on.requested(), off.requested()) << what;
        const bool table_read = on.lod_state() != vk::LodState::Walked && coarse_enough() && c.n >= 4;
        EXPECT_EQ(on.read_block_table(), table_read) << what;
        cuts_in_table += table_read && on.lod_state() == vk::LodState::Cut && !coarse;
      }
      continue;
    }
    // Another transfer function (iso-value), then a wider one: the skip blocks follow the
    // culling bits (left as they were, the narrower one's would skip what the first shows).
    for (RenderMode mode : {RenderMode::Dvr, RenderMode::Iso}) {
      Scene narrow = scene_for(f.meta(), 28, 24), wide = narrow;
      narrow.params.mode = wide.params.mode = mode;
      narrow.tf.lo = float(f.meta().value_min + 0.55 * (f.meta().value_max - f.meta().value_min));
      narrow.params.iso_value = float(0.8 * f.meta().value_max + 0.2 * f.meta().value_min);
      wide.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
      for (const Scene* sc : {&narrow, &wide})
        EXPECT_TRUE(test::identical(on.render(*sc), off.render(*sc)))
            << name << (sc == &narrow ? " narrower" : " wider") << " TF " << mode_name(mode);
    }
    compare("complete", true);
    Scene lod = scene_for(f.meta(), 28, 24);
    lod.params.lod_pixels = 2.0f;
    EXPECT_TRUE(test::identical(on.render(lod), off.render(lod))) << name << " lod";
    // LOD reads the table where the pool decided it (no brick stops, or a sure cut: lod_cut.cpp).
    EXPECT_EQ(on.read_block_table(), on.lod_state() != vk::LodState::Walked) << name << " lod";
  }
  // The float32 N 4 forests' pools without voxel cells cut at 16 px (else the above would check
  // only frames where LOD stops nothing).
  if (pools == Pools::Partial && !coarse && cases[0].n == 4 && cases[0].type == DType::Float32) {
    EXPECT_GT(cuts_in_table, 0);
  }
  // Lossless sparse pools that miss bricks have boxes that skip past their far faces
  // (skip_aprons.h), so the images and requests above check them.
  if (pools == Pools::Partial && !coarse && cases[0].kind == SynthKind::Sparse && cases[0].threshold == 0) {
    EXPECT_GT(aprons_seen, 0u);
  }
  // Where runs were asked for, some table frames had them (else this checks nothing about them).
  if (runs) {
    EXPECT_GT(runs_seen, 0);
  }
  EXPECT_EQ(on.context().validation_messages(), 0);
  EXPECT_EQ(off.context().validation_messages(), 0);
}

// One forest per test, so that each stays well under a minute on a busy 2-core machine.
static const BlockTableCase kTurbN4{SynthKind::Turbulence, {60, 52, 47}, 4, 0, 0.0, DType::Float32};
static const BlockTableCase kTurbN4Lossy{SynthKind::Turbulence, {60, 52, 47}, 4, 0, 0.15, DType::Float32};
static const BlockTableCase kTurbN4Uint8Depth2{SynthKind::Turbulence, {61, 45, 38}, 4, 2, 0.0, DType::UInt8};
static const BlockTableCase kSparseN4{SynthKind::Sparse, {50, 44, 40}, 4, 0, 0.0, DType::Float32};
static const BlockTableCase kTurbN2{SynthKind::Turbulence, {34, 30, 27}, 2, 0, 0.0, DType::Float32};
static const BlockTableCase kTurbN8{SynthKind::Turbulence, {70, 66, 50}, 8, 0, 0.0, DType::Float32};
static const BlockTableCase kTurbN16{SynthKind::Turbulence, {90, 70, 65}, 16, 0, 0.0, DType::Float32};
static const BlockTableCase kSparseN16Uint8{SynthKind::Sparse, {90, 70, 65}, 16, 0, 0.0, DType::UInt8};

TEST(VulkanExactness, BlockTableChangesNothingLosslessComplete) { expect_block_table_unchanged({kTurbN4}, Pools::Complete); }
TEST(VulkanExactness, BlockTableChangesNothingLosslessPartial) { expect_block_table_unchanged({kTurbN4}, Pools::Partial); }
TEST(VulkanExactness, BlockTableChangesNothingLossyComplete) { expect_block_table_unchanged({kTurbN4Lossy}, Pools::Complete); }
TEST(VulkanExactness, BlockTableChangesNothingLossyPartial) { expect_block_table_unchanged({kTurbN4Lossy}, Pools::Partial); }
TEST(VulkanExactness, BlockTableChangesNothingUint8Complete) {
  expect_block_table_unchanged({kTurbN4Uint8Depth2}, Pools::Complete);
}
TEST(VulkanExactness, BlockTableChangesNothingUint8Partial) {
  expect_block_table_unchanged({kTurbN4Uint8Depth2}, Pools::Partial);
}
TEST(VulkanExactness, BlockTableChangesNothingSparseComplete) { expect_block_table_unchanged({kSparseN4}, Pools::Complete); }
TEST(VulkanExactness, BlockTableChangesNothingSparsePartial) { expect_block_table_unchanged({kSparseN4}, Pools::Partial); }
TEST(VulkanExactness, BlockTableChangesNothingN2Complete) { expect_block_table_unchanged({kTurbN2}, Pools::Complete); }
TEST(VulkanExactness, BlockTableChangesNothingN2Partial) { expect_block_table_unchanged({kTurbN2}, Pools::Partial); }
TEST(VulkanExactness, BlockTableChangesNothingN8Complete) { expect_block_table_unchanged({kTurbN8}, Pools::Complete); }
TEST(VulkanExactness, BlockTableChangesNothingN8Partial) { expect_block_table_unchanged({kTurbN8}, Pools::Partial); }
TEST(VulkanExactness, BlockTableChangesNothingN16Complete) { expect_block_table_unchanged({kTurbN16}, Pools::Complete); }
TEST(VulkanExactness, BlockTableChangesNothingN16Partial) { expect_block_table_unchanged({kTurbN16}, Pools::Partial); }

// With runs: a sparse forest (most of it collapsed), a lossy one, and N 16 sparse.
TEST(VulkanExactness, BlockTableWithRunsChangesNothingSparseComplete) {
  expect_block_table_unchanged({kSparseN4}, Pools::Complete, true);
}
TEST(VulkanExactness, BlockTableWithRunsChangesNothingSparsePartial) {
  expect_block_table_unchanged({kSparseN4}, Pools::Partial, true);
}
TEST(VulkanExactness, BlockTableWithRunsChangesNothingLossyComplete) {
  expect_block_table_unchanged({kTurbN4Lossy}, Pools::Complete, true);
}
TEST(VulkanExactness, BlockTableWithRunsChangesNothingLossyPartial) {
  expect_block_table_unchanged({kTurbN4Lossy}, Pools::Partial, true);
}
TEST(VulkanExactness, BlockTableWithRunsChangesNothingN16SparseComplete) {
  expect_block_table_unchanged({kSparseN16Uint8}, Pools::Complete, true);
}
TEST(VulkanExactness, BlockTableWithRunsChangesNothingN16SparsePartial) {
  expect_block_table_unchanged({kSparseN16Uint8}, Pools::Partial, true);
}

// The coarse table (BrickPool::coarse_table, BT_VARIANT_BLOCKS 4), forced where the block table
// would fit too: the same images and requests as the walks, with the block table's cases -
// complete, half-resident, a brick evicted and returned, culling, every mode - and runs.
TEST(VulkanExactness, CoarseTableWithRunsChangesNothingSparseComplete) {
  expect_block_table_unchanged({kSparseN4}, Pools::Complete, true, true);
}
TEST(VulkanExactness, CoarseTableWithRunsChangesNothingSparsePartial) {
  expect_block_table_unchanged({kSparseN4}, Pools::Partial, true, true);
}
TEST(VulkanExactness, CoarseTableWithRunsChangesNothingLossyComplete) {
  expect_block_table_unchanged({kTurbN4Lossy}, Pools::Complete, true, true);
}
TEST(VulkanExactness, CoarseTableWithRunsChangesNothingLossyPartial) {
  expect_block_table_unchanged({kTurbN4Lossy}, Pools::Partial, true, true);
}
TEST(VulkanExactness, CoarseTableChangesNothingN8Complete) {
  expect_block_table_unchanged({kTurbN8}, Pools::Complete, false, true);
}
TEST(VulkanExactness, CoarseTableChangesNothingN8Partial) {
  expect_block_table_unchanged({kTurbN8}, Pools::Partial, false, true);
}
TEST(VulkanExactness, CoarseTableChangesNothingN16SparseComplete) {
  expect_block_table_unchanged({kSparseN16Uint8}, Pools::Complete, false, true);
}
TEST(VulkanExactness, CoarseTableChangesNothingN16SparsePartial) {
  expect_block_table_unchanged({kSparseN16Uint8}, Pools::Partial, false, true);
}
TEST(VulkanExactness, CoarseTableChangesNothingUint8Complete) {
  expect_block_table_unchanged({kTurbN4Uint8Depth2}, Pools::Complete, false, true);
}
TEST(VulkanExactness, CoarseTableChangesNothingUint8Partial) {
  expect_block_table_unchanged({kTurbN4Uint8Depth2}, Pools::Partial, false, true);
}

// Where the block table does not fit its share (a sparse 224^3 uint8 forest: few value bricks
// for 175616 blocks, with the floor at 1 MiB, as before session 28: at 16 MiB the forest would
// have to be 480^3), the renderer reads the coarse table by itself, and skips from the skip
// blocks beside it, with the images of walks that skip by walking too.
TEST(VulkanExactness, CoarseTableWhereTheBlockTableDoesNotFit) {
  test::TempDir dir;
  vk::RendererOptions table = test_options(), walked = test_options();
  table.table_floor = size_t(1) << 20;
  walked.block_table = false;
  walked.skip_table = false;
  vk::VulkanRenderer on(table), off(walked);
  auto o = test::quiet_options(4, 0);
  o.force = true;
  const Forest f = test::synth_forest(dir, SynthKind::Sparse, {224, 224, 224}, DType::UInt8, 41, o);
  for (vk::VulkanRenderer* r : {&on, &off}) r->load_forest(f);
  for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
    for (bool shading : {true, false}) {
      Scene s = scene_for(f.meta(), 28, 24);
      s.params.mode = mode;
      s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
      s.params.shading.enabled = shading;
      const std::string what = std::string(mode_name(mode)) + (shading ? " shaded" : "");
      for (bool culling : {true, false}) {
        s.params.culling = culling;
        EXPECT_TRUE(test::identical(on.render(s), off.render(s))) << what << (culling ? " culling" : "");
        EXPECT_TRUE(on.read_coarse_table()) << what;
        EXPECT_EQ(on.read_skip_blocks(), culling && mode != RenderMode::Mip) << what;
        EXPECT_FALSE(off.read_block_table()) << what;
        EXPECT_FALSE(off.read_skip_blocks()) << what;
      }
    }
  EXPECT_FALSE(on.pool().block_table_fits());
  EXPECT_TRUE(on.pool().coarse_table_fits());
  EXPECT_EQ(on.context().validation_messages(), 0);
}

// The block table four records to a texel (BrickPool::block_quads): the same images as the
// table read a record at a time, every mode, shaded and not, at grids whose last blocks clamp
// their +x/+y neighbours (dimensions not multiples of N); a sparse 160^3 uint8 forest (its empty
// space collapsed: few value slots for its blocks), whose quads would not fit the table's share
// where the table does, reads the table.
TEST(VulkanExactness, BlockQuadsChangeNothing) {
  test::TempDir dir;
  vk::RendererOptions quads = test_options(), single = test_options();
  quads.runs = single.runs = false;
  single.block_quads = false;
  quads.table_floor = single.table_floor = size_t(1) << 20;  // so that the quads of the 160^3 forest do not fit
  vk::VulkanRenderer on(quads), off(single);
  struct Case {
    SynthKind kind;
    Dims dims;
    uint32_t n;
    DType type;
    bool fit;
  };
  const Case cases[] = {{SynthKind::Turbulence, {61, 53, 47}, 4, DType::Float32, true},
                        {SynthKind::Sparse, {50, 44, 42}, 4, DType::Float32, true},
                        {SynthKind::Turbulence, {90, 70, 65}, 16, DType::Float32, true},
                        {SynthKind::Sparse, {160, 160, 160}, 4, DType::UInt8, false}};
  for (const Case& c : cases) {
    auto o = test::quiet_options(c.n, 0);
    o.force = true;
    const Forest f = test::synth_forest(dir, c.kind, c.dims, c.type, 37, o);
    for (vk::VulkanRenderer* r : {&on, &off}) r->load_forest(f);
    const std::string name = "N " + std::to_string(c.n) + " " + std::to_string(c.dims[0]) + "x" + std::to_string(c.dims[1]) +
                             "x" + std::to_string(c.dims[2]);
    for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
      for (bool shading : {true, false}) {
        Scene s = scene_for(f.meta(), 28, 24);
        s.params.mode = mode;
        s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
        s.params.shading.enabled = shading;
        const std::string what = name + " " + mode_name(mode) + (shading ? " shaded" : "");
        EXPECT_TRUE(test::identical(on.render(s), off.render(s))) << what;
        EXPECT_TRUE(on.read_block_table() && off.read_block_table()) << what;
        EXPECT_EQ(on.read_block_quads(), c.fit) << what;
        EXPECT_FALSE(off.read_block_quads()) << what;
      }
  }
  EXPECT_EQ(on.context().validation_messages(), 0);
}

// Skips read from the skip blocks (BrickPool::update_skip_blocks) in any pool state without LOD:
// the walked skips' images and requests bit for bit, in roots-only, half-resident and complete
// pools (walks and block table), DVR and isosurfaces, shaded and not, a sparse and a lossy
// forest, with a window that makes much of the volume skippable. (LOD walks its skips.)
struct SkipCase {
  SynthKind kind;
  Dims dims;
  uint32_t n;
  double threshold;
};
// One forest per test (two to a test took 74 s on a busy machine).
static void expect_skip_table_unchanged(const SkipCase& c) {
  test::TempDir dir;
  vk::RendererOptions walked = test_options();
  walked.skip_table = false;
  vk::VulkanRenderer on(test_options()), off(walked);
  {
    auto o = test::quiet_options(c.n, 0);
    o.threshold = c.threshold;
    o.force = true;
    const Forest f = test::synth_forest(dir, c.kind, c.dims, DType::Float32, 41, o);
    for (int pattern = 0; pattern < 3; ++pattern) {
      for (vk::VulkanRenderer* r : {&on, &off}) {
        if (pattern == 2) {
          r->load_forest(f);
          continue;
        }
        r->open_forest(f, 0);
        std::mt19937 rng(3);
        if (pattern == 1)
          for (int t = 0; t < f.num_trees(); ++t)
            for (uint32_t b = 1; b < f.tree(t).num_value_bricks; ++b)
              if (rng() % 2) r->set_resident(t, b, true);
      }
      for (RenderMode mode : {RenderMode::Dvr, RenderMode::Iso})
        for (bool shading : {true, false}) {
          Scene s = scene_for(f.meta(), 28, 24);
          s.tf.lo = float(f.meta().value_min + 0.4 * (f.meta().value_max - f.meta().value_min));
          s.params.mode = mode;
          s.params.iso_value = float(0.7 * f.meta().value_max + 0.3 * f.meta().value_min);
          s.params.shading.enabled = shading;
          const std::string what = "N " + std::to_string(c.n) + (c.kind == SynthKind::Sparse ? " sparse" : "") + " threshold " +
                                   std::to_string(c.threshold) + " pattern " + std::to_string(pattern) + " " + mode_name(mode) +
                                   (shading ? " shaded" : "");
          EXPECT_TRUE(test::identical(on.render(s), off.render(s))) << what;
          EXPECT_EQ(on.requested(), off.requested()) << what;
        }
    }
  }
  EXPECT_EQ(on.context().validation_messages(), 0);
  EXPECT_EQ(off.context().validation_messages(), 0);
}
TEST(VulkanExactness, SkipTableChangesNothingSparse) { expect_skip_table_unchanged({SynthKind::Sparse, {50, 44, 40}, 4, 0.0}); }
TEST(VulkanExactness, SkipTableChangesNothingLossyN8) {
  expect_skip_table_unchanged({SynthKind::Turbulence, {70, 66, 50}, 8, 0.1});
}

// Passes (march.glsl): a frame marched in passes of a few iterations, with DVR runs cut after a
// few steps, must give the one-pass image bit for bit and ask for the same bricks - coarse cells
// (roots only, half resident, lossy) are where runs are long, shaded and not, isosurfaces too.
// One forest per test (three to a test took 104 s on a busy machine).
static void expect_passes_change_nothing(const ExactCase& c) {
  vk::RendererOptions small = test_options();
  small.debug_pass_iterations = 5;
  small.debug_run_steps = 3;
  expect_unchanged_by(small, {c}, 7, 13, true);
}
TEST(VulkanExactness, PassesChangeNothingLossyN4) { expect_passes_change_nothing({{60, 52, 47}, 4, 0, 0.15, 28}); }
TEST(VulkanExactness, PassesChangeNothingDepth2Trees) { expect_passes_change_nothing({{61, 45, 38}, 4, 2, 0.0, 24}); }
TEST(VulkanExactness, PassesChangeNothingN2) { expect_passes_change_nothing({{34, 30, 27}, 2, 0, 0.0, 24}); }

// Where a skip or a run ends is searched from a guess (march.glsl, last_in_box): a guess too far,
// too short or none at all must change nothing, bit for bit, requests included: roots only, half
// resident and full pools, lossy, shaded and not, LOD, isosurfaces.
// One guess per test (three to a test took 76 s on a busy machine).
static void expect_guess_changes_nothing(int guess) {
  SCOPED_TRACE("guess offset " + std::to_string(guess));
  vk::RendererOptions off = test_options();
  off.debug_search_guess = guess;
  expect_unchanged_by(off, {{{60, 52, 47}, 4, 0, 0.15, 24}}, 7, 13, true);
}
TEST(VulkanExactness, SearchGuessTooFarChangesNothing) { expect_guess_changes_nothing(1); }
TEST(VulkanExactness, SearchGuessTooShortChangesNothing) { expect_guess_changes_nothing(-2); }
TEST(VulkanExactness, SearchWithoutGuessChangesNothing) { expect_guess_changes_nothing(-(1 << 20)); }

// The pool's counts of what a walk can meet (BrickPool::can_miss, has_coarse_cells), which decide
// whether a frame is rendered without its request and run code, against a scan of the pool:
// roots only, full, and through a random sequence of evictions and returns.
TEST(VulkanPool, KnowsWhetherAWalkCanMeetAMissingBrickOrACoarseCell) {
  test::TempDir dense_dir, sparse_dir;
  const Forest dense =
      test::synth_forest(dense_dir, SynthKind::Turbulence, {40, 36, 30}, DType::Float32, 3, test::quiet_options(4, 2));
  const Forest sparse =
      test::synth_forest(sparse_dir, SynthKind::Sparse, {40, 36, 30}, DType::Float32, 3, test::quiet_options(4, 2));
  vk::VulkanRenderer r(test_options());
  auto scan_misses = [&](const Forest& f) {
    for (int t = 0; t < f.num_trees(); ++t)
      if (!r.pool().missing_children(t).empty()) return true;
    return false;
  };
  r.open_forest(dense, 0);
  EXPECT_TRUE(r.pool().can_miss());
  EXPECT_TRUE(r.pool().has_coarse_cells());
  r.load_forest(dense);
  EXPECT_FALSE(r.pool().can_miss());
  EXPECT_FALSE(r.pool().has_coarse_cells()) << "turbulence, lossless: every walk ends in a voxel";
  std::mt19937 rng(17);
  for (int step = 0; step < 60; ++step) {
    const int t = int(rng() % uint32_t(dense.num_trees()));
    const uint32_t b = 1 + rng() % (dense.tree(t).num_value_bricks - 1);
    r.set_resident(t, b, rng() % 3 == 0);
    ASSERT_EQ(r.pool().can_miss(), scan_misses(dense)) << "step " << step;
    ASSERT_EQ(r.pool().has_coarse_cells(), r.pool().can_miss()) << "step " << step;
  }
  r.load_forest(sparse);
  EXPECT_FALSE(r.pool().can_miss());
  EXPECT_TRUE(r.pool().has_coarse_cells()) << "sparse: collapsed cells";
  // Its zero background is collapsed: enough samples could be runs for the renderer to keep them.
  EXPECT_GT(r.pool().run_fraction(), 0.1);
  int tree = 0;
  while (sparse.tree(tree).num_value_bricks < 2) ++tree;
  const uint64_t g = r.pool().generation();
  r.set_resident(tree, 1, false);
  EXPECT_NE(r.pool().generation(), g);
  EXPECT_TRUE(r.pool().can_miss());
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// A pool where no walk can meet a missing brick is rendered without the request code, and one
// where every walk ends in a voxel also without the run code: the same image and requests as
// with both left in, bit for bit (the full pools of these cases are where it applies: lossless
// turbulence leaves out both, the lossy forest only the requests).
// One forest per test (three to a test took 60 s on a busy machine).
static void expect_specialising_changes_nothing(const ExactCase& c) {
  vk::RendererOptions off = test_options();
  off.specialise = false;
  expect_unchanged_by(off, {c}, 9, 19, true);
}
TEST(VulkanExactness, SpecialisingCompletePoolsChangesNothingLossless) {
  expect_specialising_changes_nothing({{40, 36, 30}, 4, 2, 0.0, 28});
}
TEST(VulkanExactness, SpecialisingCompletePoolsChangesNothingLossy) {
  expect_specialising_changes_nothing({{60, 52, 47}, 4, 0, 0.15, 28});
}
TEST(VulkanExactness, SpecialisingCompletePoolsChangesNothingN16) {
  expect_specialising_changes_nothing({{90, 70, 65}, 16, 0, 0.0, 24});
}

// Pools with no brick of voxel-sized cells (roots only, or coarse levels only: the first frames
// of a stream) are rendered with each block's value read once by its walk (BT_VARIANT_BLOCKS 2),
// in blocks as wide as the finest resident level's cells (roots only at depth 4: 64 voxels,
// where N is 4): the same images and requests as the general code, bit for bit, in every mode,
// shaded or not, LOD on and off, lossless and lossy; the pool's count of bricks per level
// follows commits and evictions; and one brick of the finest level turns the general code back
// on (were it left off, that brick's voxels would read as one value, which the last comparison
// catches). Blocks wider than the finest cells would straddle two cells' values: caught by the
// roots-only and coarse-level patterns.
TEST(VulkanExactness, PoolsWithoutVoxelCellsChangeNothing) {
  test::TempDir dir;
  vk::RendererOptions general = test_options();
  general.specialise = false;
  vk::VulkanRenderer on(test_options()), off(general);
  struct Case {
    uint32_t depth;
    double threshold;
    Dims dims;
  };
  for (const Case& c : {Case{3, 0.0, {70, 60, 50}}, Case{3, 0.15, {70, 60, 50}}, Case{4, 0.0, {90, 72, 66}}}) {
    auto o = test::quiet_options(4, c.depth);
    o.threshold = c.threshold;
    o.force = true;
    const Forest f = test::synth_forest(dir, SynthKind::Turbulence, c.dims, DType::Float32, 23, o);
    const ref::ForestData fd = ref::ForestData::load(f);
    std::vector<std::pair<int, uint32_t>> coarse, wide, finest;  // wide: cells wider than N
    std::map<std::pair<int, uint32_t>, int> level_of;
    for (int t = 0; t < f.num_trees(); ++t)
      test::walk_bricks(fd.trees[size_t(t)], [&](const test::BrickVisit& v) {
        level_of[{t, v.brick}] = int(v.level);
        if (v.brick == 0) return;
        (v.cell_size == 1 ? finest : coarse).emplace_back(t, v.brick);
        if (v.cell_size > 4) wide.emplace_back(t, v.brick);
      });
    ASSERT_FALSE(coarse.empty());
    ASSERT_FALSE(finest.empty());
    ASSERT_EQ(wide.empty(), c.depth == 3);
    for (vk::VulkanRenderer* r : {&on, &off}) r->open_forest(f, 0);
    EXPECT_FALSE(on.pool().has_voxel_cells());
    EXPECT_EQ(on.pool().finest_level(), 0);
    std::mt19937 rng(5);
    for (int pattern = 0; pattern < 4; ++pattern) {
      if (pattern == 1) {  // the levels whose cells are wider than N only (depth 4)
        if (wide.empty()) continue;
        for (const auto& [t, b] : wide)
          if (rng() % 2)
            for (vk::VulkanRenderer* r : {&on, &off}) r->set_resident(t, b, true);
        ASSERT_EQ(on.pool().finest_level(), 1);
      }
      if (pattern == 2) {
        for (const auto& [t, b] : coarse)
          if (rng() % 2)
            for (vk::VulkanRenderer* r : {&on, &off}) r->set_resident(t, b, true);
        ASSERT_EQ(on.pool().finest_level(), int(c.depth) - 2);
      }
      if (pattern == 3) {
        for (const auto& [t, b] : coarse)
          for (vk::VulkanRenderer* r : {&on, &off}) r->set_resident(t, b, true);
        ASSERT_FALSE(on.pool().has_voxel_cells());
        const auto [t, b] = finest[finest.size() / 2];
        for (vk::VulkanRenderer* r : {&on, &off}) r->set_resident(t, b, true);
        ASSERT_TRUE(on.pool().has_voxel_cells());
        ASSERT_EQ(on.pool().finest_level(), int(c.depth) - 1);
      }
      for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
        for (bool shading : {true, false})
          for (bool lod : {false, true}) {
            Scene s = scene_for(f.meta(), 24, 20);
            s.params.mode = mode;
            s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
            s.params.shading.enabled = shading;
            s.params.lod_pixels = lod ? 2.0f : 0.0f;
            const std::string what = "depth " + std::to_string(c.depth) + " threshold " + std::to_string(c.threshold) +
                                     " pattern " + std::to_string(pattern) + " " + mode_name(mode) + (shading ? " shaded" : "") +
                                     (lod ? " lod" : "");
            EXPECT_TRUE(test::identical(on.render(s), off.render(s))) << what;
            EXPECT_EQ(on.requested(), off.requested()) << what;
          }
    }
    // The counts against the pool's contents through random evictions and returns, of bricks of
    // every level.
    for (int step = 0; step < 60; ++step) {
      const auto& [t, b] = step % 2 ? finest[rng() % finest.size()] : coarse[rng() % coarse.size()];
      on.set_resident(t, b, rng() % 2 == 0);
      bool any = false;
      int finest_resident = 0;
      for (const auto& [key, level] : level_of)
        if (on.pool().resident(vk::NodeKey{key.first, key.second})) {
          finest_resident = std::max(finest_resident, level);
          any = any || level == int(c.depth) - 1;
        }
      ASSERT_EQ(on.pool().has_voxel_cells(), any) << "step " << step;
      ASSERT_EQ(on.pool().finest_level(), finest_resident) << "step " << step;
    }
  }
  EXPECT_EQ(on.context().validation_messages(), 0);
  EXPECT_EQ(off.context().validation_messages(), 0);
}

// The skip table's "sealed" bit (BrickPool::set_cull_bit), which ends a skip walk: a sealed
// brick has no skippable brick at or below it among the resident ones, through commits, random
// evictions and returns, and transfer-function changes (which recompute every bit); and some
// bricks are sealed, so that the walk's early end is exercised (the requests it must not change
// are checked against the reference by Streaming.LoadsExactlyTheBricksTheRaysReach and
// VulkanResidency.PartialPoolMatchesTheReferenceAndRequestsTheSameBricks).
TEST(VulkanPool, SealedBricksHaveNothingSkippableBelow) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {40, 36, 30}, DType::Float32, 3, test::quiet_options(4, 3));
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer r(test_options());
  r.open_forest(f, 0);
  Scene s = scene_for(f.meta(), 8, 8);
  const auto check = [&](const std::string& what) {
    vk::BrickPool& pool = r.pool();
    int sealed = 0;
    for (int t = 0; t < f.num_trees(); ++t) {
      // Per brick of the tree: is it or a resident brick below it (through resident parents) skippable?
      std::function<bool(uint32_t, bool)> visit = [&](uint32_t b, bool reached) -> bool {
        const vk::NodeKey k{t, b};
        const bool res = reached && pool.resident(k);
        bool below = false;
        const TreeData& td = fd.trees[size_t(t)];
        if (const int32_t ib = td.index_brick_of[b]; ib >= 0)
          for (uint32_t c = 0; c < td.n * td.n * td.n; ++c)
            if (const int32_t ch = td.index_bricks[size_t(ib) * td.n * td.n * td.n + c]; ch >= 0)
              below = visit(uint32_t(ch), res) || below;
        if (!res) return false;
        const int32_t slot = pool.value_slot(k);
        const bool any = pool.skippable(slot) || below;
        if (pool.sealed(slot)) {
          ++sealed;
          EXPECT_FALSE(any) << what << ": tree " << t << " brick " << b << " is sealed";
        }
        return any;
      };
      visit(0, true);
    }
    return sealed;
  };
  r.render(s);  // the first frame sets the table up for its TF
  EXPECT_GT(check("roots"), 0);
  std::mt19937 rng(29);
  for (int step = 0; step < 80; ++step) {
    const int t = int(rng() % uint32_t(f.num_trees()));
    const uint32_t b = 1 + rng() % uint32_t(f.tree(t).num_value_bricks - 1);
    r.set_resident(t, b, rng() % 3 != 0);
    if (step % 20 == 19) {
      // Another TF: a window over the upper part of the range, the rest transparent.
      const float lo = float(f.meta().value_min + (f.meta().value_max - f.meta().value_min) * (0.3 + 0.1 * (step / 20)));
      s.tf.table = {{0, 0, 0, 0}, {0, 0, 0, 0}, {1, 1, 1, 0.5f}};
      s.tf.lo = lo;
      s.tf.hi = float(f.meta().value_max);
      r.render(s);
    }
    check("step " + std::to_string(step));
  }
  r.load_forest(f);
  r.render(s);
  EXPECT_GT(check("all resident"), 0);
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// A cancel flag ends a multi-pass frame between passes, and the renderer stays usable: the
// next frame equals one from a fresh renderer.
TEST(VulkanRenderer, CancelledFrameLeavesTheRendererUsable) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {128, 128, 128}, DType::Float32, 2, test::quiet_options(4));
  Scene s;
  s.camera = default_camera(frame_of(f.meta()), 24, 20);
  s.tf = default_transfer_function(f.meta());
  vk::RendererOptions o = test_options();
  o.debug_pass_iterations = 50;  // several passes whatever the code of the frame costs
  vk::VulkanRenderer r(o), fresh(o);
  r.load_forest(f);
  fresh.load_forest(f);
  std::atomic<bool> cancel{true};
  r.set_cancel_flag(&cancel);
  EXPECT_THROW(r.render(s), vk::FrameCancelled);
  cancel = false;
  EXPECT_TRUE(test::identical(r.render(s), fresh.render(s)));
  r.set_cancel_flag(nullptr);
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The child table in several segments (forced small), with the pool's values in one: the same
// image, bit for bit, preloaded and streamed.
TEST(VulkanPool, SegmentedChildTableRendersTheSameImage) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {40, 36, 30}, DType::Float32, 4, test::quiet_options(2, 4));
  const Scene s = scene_for(f.meta(), 40, 40);
  vk::VulkanRenderer one(test_options());
  one.load_forest(f);
  const Image whole = one.render(s);
  vk::RendererOptions o = test_options();
  // 8 cells x 8 bytes per index slot: a segment of a quarter of the table, rounded to 2^k.
  size_t seg = 64;
  while (seg * 4 < f.meta().num_index_bricks * 64) seg *= 2;
  o.child_segment_bytes = seg;
  vk::VulkanRenderer r(o);
  r.load_forest(f);
  ASSERT_GE(r.pool().children().size(), 3u) << "the child table must span several segments";
  ASSERT_LE(r.pool().children().size(), size_t(BT_CHILD_SEGMENTS));
  EXPECT_TRUE(test::identical(r.render(s), whole));
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// The dense baseline holding integer voxels as stored (packed into 16-byte texels, segments of
// whole z-slices) renders what it renders from floats, bit for bit, in every mode and however it
// is segmented; a segment smaller than a slice, too many segments, or a float input are clear
// errors.
TEST(VulkanPool, PackedDenseVolumeEqualsTheFloatOneInEveryModeAndSegmenting) {
  test::TempDir dir;
  for (DType type : {DType::UInt8, DType::UInt16, DType::Int16}) {
    auto v = test::synth_volume(dir, SynthKind::Turbulence, {30, 26, 22}, type, 4);
    const std::unique_ptr<VolumeReader> reader = open_raw(v.desc);
    const ref::DenseVolume dv = ref::load_dense(*reader);
    ForestMeta meta;
    meta.dims = v.desc.dims;
    meta.value_min = *std::min_element(dv.v.begin(), dv.v.end());
    meta.value_max = *std::max_element(dv.v.begin(), dv.v.end());
    VolumeFrame fr;
    fr.dims = v.desc.dims;
    vk::VulkanRenderer floats(test_options());
    floats.load_dense(dv.dims, dv.v, fr);
    vk::RendererOptions o = test_options();
    o.pool_segment_bytes = 4096;                            // 4 slices of 30x26 bytes a segment: 6 segments
    if (type != DType::UInt8) o.pool_segment_bytes = 8192;  // as many of 2-byte voxels
    // One segment of one-word texels (the default here), one of four-word texels (a segment
    // size given: VulkanRenderer::load_dense), and six segments.
    vk::RendererOptions o4 = test_options();
    o4.pool_segment_bytes = size_t(1) << 20;
    vk::VulkanRenderer one(test_options()), four(o4), seg(o);
    one.load_dense(*reader, fr);
    four.load_dense(*reader, fr);
    seg.load_dense(*reader, fr);
    const std::array<float, 2> range = one.dense_range();
    EXPECT_EQ(range[0], meta.value_min);
    EXPECT_EQ(range[1], meta.value_max);
    for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso}) {
      Scene s = scene_for(meta, 40, 36);
      s.params.mode = mode;
      s.params.iso_value = 0.5f * (meta.value_min + meta.value_max);
      const Image want = floats.render(s);
      const std::string what = std::string(dtype_name(type)) + " mode " + std::to_string(int(mode));
      EXPECT_TRUE(test::identical(one.render(s), want)) << what;
      EXPECT_TRUE(test::identical(four.render(s), want)) << what << ", four words a texel";
      EXPECT_TRUE(test::identical(seg.render(s), want)) << what << ", segmented";
    }
    EXPECT_EQ(one.context().validation_messages(), 0);
    EXPECT_EQ(four.context().validation_messages(), 0);
    EXPECT_EQ(seg.context().validation_messages(), 0);
    const auto error_of = [&](size_t segment_bytes) {
      vk::RendererOptions so = test_options();
      so.pool_segment_bytes = segment_bytes;
      vk::VulkanRenderer r(so);
      try {
        r.load_dense(*reader, fr);
      } catch (const Error& e) {
        return std::string(e.what());
      }
      return std::string("no error");
    };
    const size_t slice = size_t(30 * 26) * dtype_size(type);
    EXPECT_NE(error_of(slice - 1).find("z-slice"), std::string::npos) << error_of(slice - 1);
    EXPECT_NE(error_of(slice * 2).find("segments"), std::string::npos) << error_of(slice * 2);  // 11 of 2 slices
  }
  auto f = test::synth_volume(dir, SynthKind::Turbulence, {8, 8, 8}, DType::Float32, 4);
  vk::VulkanRenderer r(test_options());
  try {
    r.load_dense(*open_raw(f.desc), VolumeFrame{});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("float32"), std::string::npos) << e.what();
  }
}

// The dense baseline in several segments (forced small): the same image, bit for bit; too many
// segments is a clear error.
TEST(VulkanPool, SegmentedDenseVolumeRendersTheSameImage) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {30, 26, 22}, DType::Float32, 8, test::quiet_options(4, 2));
  const ref::DenseVolume dv = ref::dense_from_forest(f);
  const Scene s = scene_for(f.meta(), 40, 40);
  vk::VulkanRenderer one(test_options());
  one.load_dense(dv.dims, dv.v, frame_of(f.meta()));
  const Image whole = one.render(s);
  vk::RendererOptions o = test_options();
  o.pool_segment_bytes = 16 << 10;  // 17160 floats: 5 segments of 4096
  vk::VulkanRenderer seg(o);
  seg.load_dense(dv.dims, dv.v, frame_of(f.meta()));
  EXPECT_TRUE(test::identical(seg.render(s), whole));
  o.pool_segment_bytes = 4 << 10;  // would need 17
  vk::VulkanRenderer too_small(o);
  try {
    too_small.load_dense(dv.dims, dv.v, frame_of(f.meta()));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("segments"), std::string::npos) << e.what();
  }
  EXPECT_EQ(seg.context().validation_messages(), 0);
}
