// SPDX-License-Identifier: Apache-2.0
// Render modes (RENDERING.md "Render modes"): maximum intensity projection and isosurface in
// both renderers. Analytic cases (one bright voxel; a sphere's distance field, also with
// anisotropic spacing), the shader against the reference on every pixel, and skipping, runs and
// the dense shader changing nothing, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <random>

#include "builder.h"
#include "dense_volume.h"
#include "forest_walk.h"
#include "image_compare.h"
#include "reference_renderer.h"
#include "test_util.h"
#include "tolerance.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

// A float32 volume from a function of the voxel index, as raw + forest.
struct Built {
  RawDesc desc;
  ref::DenseVolume dense;
};

Built write_volume(test::TempDir& dir, const std::string& name, Dims dims, glm::vec3 spacing,
                   const std::function<float(int64_t, int64_t, int64_t)>& f) {
  Built b;
  b.desc.path = dir / (name + ".raw");
  b.desc.dims = dims;
  b.desc.dtype = DType::Float32;
  b.desc.spacing = {spacing.x, spacing.y, spacing.z};
  std::vector<float> v(size_t(dims[0] * dims[1] * dims[2]));
  for (int64_t z = 0; z < dims[2]; ++z)
    for (int64_t y = 0; y < dims[1]; ++y)
      for (int64_t x = 0; x < dims[0]; ++x) v[size_t((z * dims[1] + y) * dims[0] + x)] = f(x, y, z);
  std::vector<std::byte> bytes(v.size() * 4);
  std::memcpy(bytes.data(), v.data(), bytes.size());
  test::write_all(b.desc.path, bytes);
  b.dense = ref::load_dense(b.desc);
  return b;
}

Forest build(test::TempDir& dir, const Built& b, const std::string& name, uint32_t n) {
  auto o = test::quiet_options(n);
  o.force = true;
  build_forest(b.desc, dir / name, o);
  return Forest::open(dir / name);
}

// An orthographic camera looking along -axis `a` at the world point c, covering `height` world
// units; image x follows world axis (a + 1) % 3 unless told.
Camera ortho_camera(glm::vec3 c, int a, float height, int px, glm::vec3 up) {
  Camera cam;
  glm::vec3 dir(0.0f);
  dir[a] = 1.0f;
  cam.center = c;
  cam.eye = c + dir * 100.0f;
  cam.up = up;
  cam.orthographic = true;
  cam.ortho_height = height;
  cam.width = cam.height = px;
  return cam;
}

// A turbulence forest (N 4, lossless), its reference data and residency, and r opened on it,
// both with the roots only.
BuildOptions forced(uint32_t depth) {
  auto o = test::quiet_options(4, depth);
  o.force = true;
  return o;
}
struct RootsOnly {
  Forest forest;
  ref::ForestData data;
  ref::Residency res;
  RootsOnly(test::TempDir& dir, vk::VulkanRenderer& r, Dims dims, uint32_t depth, uint64_t seed)
      : forest(test::synth_forest(dir, SynthKind::Turbulence, dims, DType::Float32, seed, forced(depth))),
        data(ref::ForestData::load(forest)),
        res(data, false) {
    r.open_forest(forest, 0);
  }
};

void expect_close(const Image& gpu, const Image& ref, const std::string& what) {
  const ImageDiff d = compare_images(gpu, ref, test::kShaderTolerance);
  EXPECT_EQ(d.over_tolerance, 0u) << what << ": max abs " << d.max_abs[0] << " " << d.max_abs[1] << " " << d.max_abs[2] << " "
                                  << d.max_abs[3] << " at " << d.worst_x << "," << d.worst_y;
}

float tent(float u) { return std::max(0.0f, 1.0f - std::fabs(u)); }

}  // namespace

// MIP of a single bright voxel, seen along z with pixel centres on an eighth-voxel grid: a
// sample lands on the voxel's plane, so every pixel's maximum is the bilinear tent of its
// distance to the voxel; with rgb = a = value, the pixel is value^2 over black.
TEST(RenderModes, MipOfOneBrightVoxel) {
  test::TempDir dir;
  const Built b = write_volume(dir, "dot", {9, 9, 9}, {1, 1, 1},
                               [](int64_t x, int64_t y, int64_t z) { return x == 4 && y == 4 && z == 4 ? 1.0f : 0.0f; });
  const Forest f = build(dir, b, "dot.btf", 4);
  Scene s;
  s.camera = ortho_camera({4, 4, 4}, 2, 8.0f, 64, {0, 1, 0});
  s.tf.lo = 0, s.tf.hi = 1;
  s.tf.table = {{0, 0, 0, 0}, {1, 1, 1, 1}};
  s.params.mode = RenderMode::Mip;
  s.params.shading.enabled = false;
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer vf(test::vulkan_options()), vd(test::vulkan_options());
  vf.load_forest(f);
  vd.load_dense(b.dense.dims, b.dense.v, frame_of(f.meta()));
  const Image imgs[] = {ref::render_dense(b.dense, frame_of(f.meta()), s), ref::render_forest(fd, s), vf.render(s), vd.render(s)};
  const char* names[] = {"reference dense", "reference forest", "shader bricktree", "shader dense"};
  for (int i = 0; i < 4; ++i) {
    int lit = 0;
    for (int py = 0; py < 64; ++py)
      for (int px = 0; px < 64; ++px) {
        const float x = (float(px) + 0.5f) / 8.0f, y = 8.0f - (float(py) + 0.5f) / 8.0f;
        const float m = tent(x - 4.0f) * tent(y - 4.0f);
        const glm::vec4 got = imgs[i].at(px, py);
        ASSERT_NEAR(got.r, m * m, 1e-5f) << names[i] << " at " << px << "," << py;
        ASSERT_NEAR(got.a, m, 1e-5f) << names[i] << " at " << px << "," << py;
        lit += m > 0;
      }
    EXPECT_EQ(lit, 16 * 16) << names[i] << ": the voxel's footprint is two voxels wide";
  }
  EXPECT_EQ(vf.context().validation_messages(), 0);
}

// A ball of radius 10 world units as a signed distance field (positive inside), sampled with
// spacing (1, 1, 3). Seen from the side (z runs up the image), each mode's silhouette is the
// circle of radius 10, not an ellipse: isosurface at 0, MIP and DVR with a TF that is
// transparent below 0. Pixels more than 0.6 world units inside are covered, those more than 0.6
// outside are background (trilinear sampling of the field with 3-unit steps along z).
TEST(RenderModes, AnisotropicSphereIsRoundInEveryMode) {
  test::TempDir dir;
  const glm::vec3 sp(1, 1, 3), c(16, 16, 15);
  const Built b = write_volume(dir, "ball", {33, 33, 11}, sp, [&](int64_t x, int64_t y, int64_t z) {
    const glm::vec3 w = glm::vec3(float(x), float(y), float(z)) * sp - c;
    return 10.0f - std::sqrt(w.x * w.x + w.y * w.y + w.z * w.z);
  });
  const Forest f = build(dir, b, "ball.btf", 4);
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::VulkanRenderer vf(test::vulkan_options());
  vf.load_forest(f);
  Scene s;
  s.camera = ortho_camera(c, 1, 32.0f, 64, {0, 0, 1});  // looking along -y: image x = world -x... checked below
  s.tf.lo = -1, s.tf.hi = 1;
  s.tf.table = {{0, 0, 0, 0}, {1, 1, 1, 0}, {1, 1, 1, 1}};  // transparent below 0, white at 0
  s.params.step = 0.25f;
  for (RenderMode mode : {RenderMode::Iso, RenderMode::Mip, RenderMode::Dvr}) {
    s.params.mode = mode;
    s.params.iso_value = 0;
    const Image imgs[] = {ref::render_forest(fd, s), vf.render(s)};
    for (int i = 0; i < 2; ++i) {
      int inside = 0, outside = 0;
      for (int py = 0; py < 64; ++py)
        for (int px = 0; px < 64; ++px) {
          // Pixel centre in world units from the image centre: 0.5 world units per pixel.
          const float u = (float(px) + 0.5f - 32.0f) * 0.5f, v = (32.0f - float(py) - 0.5f) * 0.5f;
          const float r = std::sqrt(u * u + v * v);
          const float a = imgs[i].at(px, py).a;
          const std::string what = std::string(mode_name(mode)) + (i ? " shader" : " reference") + " at " + std::to_string(px) +
                                   "," + std::to_string(py) + " r " + std::to_string(r);
          if (r < 9.4f) {
            EXPECT_GT(a, 0.5f) << what;
            ++inside;
            // The isosurface is lit as a sphere in world space: its normal faces the viewer by
            // sqrt(1 - r^2 / R^2) (headlight Blinn-Phong of the default shading).
            if (mode == RenderMode::Iso && r < 8.0f) {
              const Shading& sh = s.params.shading;
              const float ndl = std::sqrt(1.0f - r * r / 100.0f);
              EXPECT_NEAR(imgs[i].at(px, py).r, sh.ambient + sh.diffuse * ndl + sh.specular * std::pow(ndl, sh.shininess), 0.06f)
                  << what << ": shading";
            }
          } else if (r > 10.6f) {
            EXPECT_EQ(a, 0.0f) << what;
            ++outside;
          }
        }
      EXPECT_GT(inside, 1000);
      EXPECT_GT(outside, 2000);
    }
  }
  EXPECT_EQ(vf.context().validation_messages(), 0);
}

// The shader against the reference, every pixel, in MIP and isosurface mode: N = 4 and 16,
// uint8 and float32, dense and sparse data, LOD, shading, culling, and a half-resident pool.
class ModesVsReference : public ::testing::TestWithParam<RenderMode> {};

TEST_P(ModesVsReference, EveryPixel) {
  const RenderMode mode = GetParam();
  test::TempDir dir;
  vk::VulkanRenderer r(test::vulkan_options());
  for (SynthKind kind : {SynthKind::Turbulence, SynthKind::Sparse})
    for (DType type : {DType::UInt8, DType::Float32})
      for (uint32_t n : {4u, 16u}) {
        auto o = test::quiet_options(n, n == 4 ? 2 : 1);
        o.force = true;
        const Forest f = test::synth_forest(dir, kind, {37, 29, 23}, type, 11, o);
        const ref::ForestData fd = ref::ForestData::load(f);
        Scene s = test::test_scene(f.meta(), 40, 32);
        s.params.mode = mode;
        s.params.iso_value = float(0.4 * f.meta().value_min + 0.6 * f.meta().value_max);
        for (int pattern = 0; pattern < 2; ++pattern) {
          r.open_forest(f, 0);
          ref::Residency res(fd, pattern == 0);
          std::mt19937 rng(5);
          for (int t = 0; t < f.num_trees(); ++t)
            for (uint32_t br = 1; br < f.tree(t).num_value_bricks; ++br) {
              const bool keep = pattern == 0 || rng() % 2;
              res.set_resident(t, br, keep);
              r.set_resident(t, br, keep);
            }
          for (bool shading : {true, false})
            for (bool cull : {true, false})
              for (float lod : {0.0f, 2.0f}) {
                s.params.shading.enabled = shading;
                s.params.culling = cull;
                s.params.lod_pixels = lod;
                expect_close(r.render(s), ref::render_forest(fd, s, &res),
                             std::string(mode_name(mode)) + " " + std::string(dtype_name(type)) + " N " + std::to_string(n) +
                                 (kind == SynthKind::Sparse ? " sparse" : " dense") + " pattern " + std::to_string(pattern) +
                                 (shading ? " shaded" : "") + (cull ? " cull" : "") + (lod > 0 ? " lod" : ""));
              }
        }
      }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

INSTANTIATE_TEST_SUITE_P(MipAndIso, ModesVsReference, ::testing::Values(RenderMode::Mip, RenderMode::Iso),
                         [](const auto& info) { return std::string(mode_name(info.param)); });

// Skipping (bricks and dense macrocells), runs and neighbour reuse change nothing, bit for bit,
// in either mode; the bricktree shader over a lossless resident forest equals the dense shader;
// and the reference's own skipping changes nothing either.
TEST(RenderModes, SkippingRunsAndDenseChangeNothing) {
  test::TempDir dir;
  vk::RendererOptions no_runs = test::vulkan_options();
  no_runs.runs = false;
  vk::VulkanRenderer with(test::vulkan_options()), without(no_runs), dense(test::vulkan_options());
  for (SynthKind kind : {SynthKind::Sparse, SynthKind::Turbulence}) {
    auto o = test::quiet_options(4, 2);
    o.force = true;
    const Forest f = test::synth_forest(dir, kind, {41, 35, 30}, DType::Float32, 5, o);
    const ref::ForestData fd = ref::ForestData::load(f);
    with.load_forest(f);
    without.load_forest(f);
    const ref::DenseVolume dv = ref::dense_from_forest(f);
    dense.load_dense(dv.dims, dv.v, frame_of(f.meta()));
    for (RenderMode mode : {RenderMode::Mip, RenderMode::Iso})
      for (bool shading : {true, false}) {
        Scene s = test::test_scene(f.meta(), 40, 36);
        s.params.mode = mode;
        s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
        s.params.shading.enabled = shading;
        s.params.culling = false;
        s.params.neighbour_reuse = false;
        const Image plain = without.render(s);
        const Image ref_plain = ref::render_forest(fd, s);
        s.params.culling = true;
        s.params.neighbour_reuse = true;
        ref::RenderStats st;
        const std::string what =
            std::string(mode_name(mode)) + (kind == SynthKind::Sparse ? " sparse" : " dense") + (shading ? " shaded" : "");
        EXPECT_TRUE(test::identical(with.render(s), plain)) << what << ": skipping + runs + reuse";
        EXPECT_TRUE(test::identical(without.render(s), plain)) << what << ": skipping + reuse";
        EXPECT_TRUE(test::identical(dense.render(s), plain)) << what << ": dense shader with macrocells";
        EXPECT_TRUE(test::identical(ref::render_forest(fd, s, nullptr, &st), ref_plain)) << what << ": reference skipping";
        if (kind == SynthKind::Sparse) {
          EXPECT_GT(st.skipped, 0u) << what << ": the sparse volume must let rays skip";
        }
      }
  }
  EXPECT_EQ(with.context().validation_messages(), 0);
  EXPECT_EQ(dense.context().validation_messages(), 0);
}

// Cropping (RENDERING.md "Cropping"), in every mode: the shader against the reference on every
// pixel, for a box and its inverse, with a half-resident pool.
TEST(Cropping, ShaderMatchesReferenceEveryPixel) {
  test::TempDir dir;
  vk::VulkanRenderer r(test::vulkan_options());
  RootsOnly c(dir, r, {37, 29, 23}, 2, 11);
  const Forest& f = c.forest;
  const ref::ForestData& fd = c.data;
  ref::Residency& res = c.res;
  std::mt19937 rng(3);
  for (int t = 0; t < f.num_trees(); ++t)
    for (uint32_t br = 1; br < f.tree(t).num_value_bricks; ++br) {
      const bool keep = rng() % 2;
      res.set_resident(t, br, keep);
      r.set_resident(t, br, keep);
    }
  for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
    for (bool invert : {false, true}) {
      Scene s = test::test_scene(f.meta(), 40, 32);
      s.params.mode = mode;
      s.params.iso_value = float(0.5 * (f.meta().value_min + f.meta().value_max));
      s.params.crop.enabled = true;
      s.params.crop.invert = invert;
      s.params.crop.lo = {5.5f, 3.0f, 4.25f};
      s.params.crop.hi = {25.0f, 20.5f, 18.0f};
      expect_close(r.render(s), ref::render_forest(fd, s, &res), std::string(mode_name(mode)) + (invert ? " inverted" : ""));
    }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// Runs (march.glsl) end at a crop face: a run's samples all have the cell's value, and one that is
// left out must not count. Roots only, so that every cell is 16 voxels wide and runs are long;
// slabs thinner than a step, inverted or not, at and away from cell faces, seen from two sides.
// A run that went on through a left-out sample (MIP), or a search that jumped over a thin left-out
// slab (the doubling of the search for the last kept sample, last_in_box: isosurfaces, DVR),
// shows as pixels off the reference.
TEST(Cropping, RunsStopAtThinBoxes) {
  test::TempDir dir;
  vk::VulkanRenderer r(test::vulkan_options());
  RootsOnly c(dir, r, {64, 64, 64}, 3, 21);
  const Forest& f = c.forest;
  const float iso = float(0.5 * (f.meta().value_min + f.meta().value_max));
  for (glm::vec3 eye : {glm::vec3(-70.0f, 20.0f, 25.0f), glm::vec3(110.0f, 90.0f, -40.0f)})
    for (float x0 : {15.8f, 23.3f, 40.1f})
      for (RenderMode mode : {RenderMode::Dvr, RenderMode::Mip, RenderMode::Iso})
        for (bool invert : {false, true}) {
          Scene s = test::test_scene(f.meta(), 40, 36);
          s.camera.eye = eye;
          s.params.mode = mode;
          s.params.iso_value = iso;
          s.params.shading.enabled = false;
          s.params.crop.enabled = true;
          s.params.crop.invert = invert;
          s.params.crop.lo = {x0, -1.0f, -1.0f};
          s.params.crop.hi = {x0 + 0.3f, 64.0f, 64.0f};
          expect_close(r.render(s), ref::render_forest(c.data, s, &c.res),
                       std::string(mode_name(mode)) + (invert ? " inverted" : "") + " slab at x " + std::to_string(x0) +
                           " eye x " + std::to_string(eye.x));
        }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// A crop box holding the whole volume changes nothing, bit for bit; and in MIP with a monotone
// TF, the image of a box and the image of its inverse make the whole image pixel by pixel
// (max of the two), which fails if either loses or duplicates a sample at the box's faces.
TEST(Cropping, WholeBoxIsNoCropAndABoxPlusItsInverseIsTheWhole) {
  test::TempDir dir;
  vk::VulkanRenderer r(test::vulkan_options());
  auto o = test::quiet_options(4, 2);
  o.force = true;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {37, 29, 23}, DType::Float32, 4, o);
  const ref::ForestData fd = ref::ForestData::load(f);
  r.load_forest(f);
  Scene s = test::test_scene(f.meta(), 48, 40);
  s.tf.table = {{0, 0, 0, 0}, {1, 1, 1, 1}};
  s.params.mode = RenderMode::Mip;
  for (int renderer = 0; renderer < 2; ++renderer) {
    const auto render = [&](const Scene& sc) { return renderer ? r.render(sc) : ref::render_forest(fd, sc); };
    const Image whole = render(s);
    Scene all = s;
    all.params.crop.enabled = true;
    all.params.crop.lo = {-0.5f, -0.5f, -0.5f};
    all.params.crop.hi = {36.5f, 28.5f, 22.5f};
    EXPECT_TRUE(test::identical(render(all), whole)) << (renderer ? "shader" : "reference");
    Scene box = s, inv = s;
    box.params.crop.enabled = inv.params.crop.enabled = true;
    box.params.crop.lo = inv.params.crop.lo = {8.0f, 6.5f, 5.0f};  // faces on sample planes and between them
    box.params.crop.hi = inv.params.crop.hi = {26.0f, 19.0f, 16.75f};
    inv.params.crop.invert = true;
    const Image a = render(box), b = render(inv);
    int differ = 0, both_lit = 0;
    for (int y = 0; y < whole.height; ++y)
      for (int x = 0; x < whole.width; ++x) {
        const float m = std::max(a.at(x, y).r, b.at(x, y).r);
        differ += m != whole.at(x, y).r;
        both_lit += a.at(x, y).a > 0 && b.at(x, y).a > 0;
      }
    EXPECT_EQ(differ, 0) << (renderer ? "shader" : "reference");
    EXPECT_GT(both_lit, 100) << "rays through the box see both parts";
  }
}

// A view cropped to one corner of the volume from a roots-only pool asks only for bricks whose
// region reaches the box (grown by the two voxels a sample's corners and gradient taps reach),
// and the same bricks as the reference; uncropped, it asks for bricks elsewhere too.
TEST(Cropping, BricksOutsideTheBoxAreNeverRequested) {
  test::TempDir dir;
  vk::VulkanRenderer r(test::vulkan_options());
  auto o = test::quiet_options(4, 2);
  o.force = true;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {40, 40, 40}, DType::Float32, 8, o);
  const ref::ForestData fd = ref::ForestData::load(f);
  Scene s = test::test_scene(f.meta(), 48, 48);
  const glm::vec3 lo(0, 0, 0), hi(14, 14, 14);
  const auto outside = [&](const std::vector<std::pair<int, uint32_t>>& req) {
    int n = 0;
    for (const auto& [tree, brick] : req) {
      const TreeInfo& ti = f.tree(tree);
      test::walk_bricks(fd.trees[size_t(tree)], [&](const test::BrickVisit& v) {
        if (v.brick != brick) return;
        const int64_t span = v.cell_size * int64_t(fd.meta.brick_size);
        bool meets = true;
        for (int a = 0; a < 3; ++a) {
          const int64_t b0 = ti.origin[a] + v.origin[a], b1 = b0 + span;  // [b0, b1)
          meets = meets && b1 > int64_t(lo[a]) - 2 && b0 <= int64_t(hi[a]) + 2;
        }
        n += !meets;
      });
    }
    return n;
  };
  for (bool invert_check : {false, true}) {
    r.open_forest(f, 0);
    ref::Residency res(fd, false);
    s.params.crop.enabled = !invert_check;
    s.params.crop.lo = lo;
    s.params.crop.hi = hi;
    r.render(s);
    ref::render_forest(fd, s, &res);
    const std::vector<std::pair<int, uint32_t>> want = test::reference_requests(fd, res);
    EXPECT_EQ(r.requested(), want);
    EXPECT_FALSE(want.empty());
    if (!invert_check) EXPECT_EQ(outside(want), 0) << "cropped: a brick outside the box was requested";
    else EXPECT_GT(outside(want), 0) << "uncropped, the same view must ask for bricks outside the box";
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}
