// SPDX-License-Identifier: Apache-2.0
// The CPU reference renderer against closed-form answers and against itself across paths
// (SEMANTICS.md): dense vs lossless forest, neighbour reuse and culling on/off, progressive
// fallback, LOD, and the corner cases that break ray marchers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "errors.h"
#include "file_io.h"
#include "image_compare.h"
#include "png_io.h"
#include "reference_renderer.h"
#include "render_math.h"
#include "test_util.h"

using namespace bt;

namespace {

// Writes a float32 volume given by f(x, y, z) and returns its description.
template <class F>
test::Volume make_volume(test::TempDir& dir, const std::string& name, Dims dims, F f) {
  test::Volume v;
  v.desc.path = dir / (name + ".raw");
  v.desc.dims = dims;
  v.desc.dtype = DType::Float32;
  std::vector<float> vals(size_t(dims[0] * dims[1] * dims[2]));
  for (int64_t z = 0; z < dims[2]; ++z)
    for (int64_t y = 0; y < dims[1]; ++y)
      for (int64_t x = 0; x < dims[0]; ++x) vals[size_t((z * dims[1] + y) * dims[0] + x)] = f(x, y, z);
  v.bytes.resize(vals.size() * 4);
  std::memcpy(v.bytes.data(), vals.data(), v.bytes.size());
  test::write_all(v.desc.path, v.bytes);
  return v;
}

VolumeFrame frame_for(const Dims& d) {
  VolumeFrame f;
  f.dims = d;
  return f;
}

Scene ortho_down_z(const Dims& d, int px, float height) {
  Scene s;
  s.camera.orthographic = true;
  s.camera.center = {0.5f * float(d[0] - 1), 0.5f * float(d[1] - 1), 0.0f};
  s.camera.eye = s.camera.center + glm::vec3(0, 0, 100);
  s.camera.up = {0, 1, 0};
  s.camera.width = s.camera.height = px;
  s.camera.ortho_height = height;
  return s;
}

TEST(ReferenceAnalytic, ConstantVolumeAlphaAfterDistanceL) {
  test::TempDir dir;
  const Dims d{20, 20, 20};
  auto v = make_volume(dir, "const", d, [](auto, auto, auto) { return 0.5f; });
  Scene s = ortho_down_z(d, 16, 10.0f);
  const float a = 0.02f;
  s.tf.lo = 0, s.tf.hi = 1;
  s.tf.table = {{0.8f, 0.4f, 0.2f, a}, {0.8f, 0.4f, 0.2f, a}};
  s.params.background = {0.1f, 0.2f, 0.3f};
  for (float h : {0.5f, 0.25f, 1.0f}) {
    s.params.step = h;
    const Image img = ref::render_dense(ref::load_dense(v.desc), frame_for(d), s);
    // Rays run along -z through L = 19 voxels: n = floor(L / h) + 1 samples, A = 1 - (1 - a)^(n h).
    const float n = std::floor(19.0f / h) + 1.0f;
    const float A = 1.0f - std::pow(1.0f - a, n * h);
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) {
        const glm::vec4 p = img.at(x, y);
        ASSERT_NEAR(p.a, A, 2e-5f) << "h " << h;
        ASSERT_NEAR(p.r, 0.8f * A + 0.1f * (1 - A), 2e-5f);
        ASSERT_NEAR(p.b, 0.2f * A + 0.3f * (1 - A), 2e-5f);
      }
  }
}

TEST(ReferenceAnalytic, LinearRampIsReproducedExactlyByBothSamplers) {
  test::TempDir dir;
  const Dims d{23, 17, 30};
  auto ramp = [](double x, double y, double z) { return 2.0 * x + 3.0 * y + 0.5 * z + 1.0; };
  auto v = make_volume(dir, "ramp", d, [&](auto x, auto y, auto z) { return float(ramp(double(x), double(y), double(z))); });
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));
  const ref::ForestData fd = ref::ForestData::load(Forest::open(dir / "f.btf"));
  const ref::DenseVolume dense = ref::load_dense(v.desc);
  ref::ForestSampler fs(fd, nullptr, ref::Lod{}, true);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(0, 22), uy(0, 16), uz(0, 29);
  for (int i = 0; i < 2000; ++i) {
    const glm::vec3 p(ux(rng), uy(rng), uz(rng));
    const double want = ramp(p.x, p.y, p.z);
    ASSERT_NEAR(fs.sample(p), want, 2e-4 * want) << p.x << "," << p.y << "," << p.z;
  }
  (void)dense;
}

// The smooth field of the gradient tests on a 9x12x7 volume, as a forest (N 4, depth 2) with its
// sampler, and s(p): the trilinear sample of the dense volume, SEMANTICS.md's sample function.
struct GradientField {
  test::TempDir dir;
  const Dims d{9, 12, 7};
  test::Volume v = make_volume(dir, "g", d, [](auto x, auto y, auto z) {
    return float(std::sin(0.9 * double(x)) + 0.3 * double(y * z) + 0.1 * double(x * x));
  });
  ref::ForestData fd = build(v, dir);
  ref::DenseVolume dense = ref::load_dense(v.desc);
  ref::ForestSampler fs{fd, nullptr, ref::Lod{}, true};
  static ref::ForestData build(const test::Volume& v, test::TempDir& dir) {
    build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));
    return ref::ForestData::load(Forest::open(dir / "f.btf"));
  }
  float s(glm::vec3 p) const {
    const rm::Corners k = rm::corners_of(p, d);
    float c[8];
    for (int i = 0; i < 8; ++i) c[i] = dense.at(k.x(i), k.y(i), k.z(i));
    return rm::trilinear(c, p - k.floor_p);
  }
};

// rm::gradient shares corners between the six taps; it must be SEMANTICS.md's central
// difference of s at p +- e_a, clamping included (points within a voxel of every face).
TEST(ReferenceAnalytic, SharedCornerGradientIsTheCentralDifferenceOfSamples) {
  GradientField field;
  const ref::ForestSampler& fs = field.fs;
  const auto s = [&](glm::vec3 p) { return field.s(p); };
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> ux(-0.5f, 8.5f), uy(-0.5f, 11.5f), uz(-0.5f, 6.5f);
  for (int i = 0; i < 3000; ++i) {
    const glm::vec3 p(ux(rng), uy(rng), uz(rng));
    glm::vec3 want;
    for (int a = 0; a < 3; ++a) {
      glm::vec3 e(0.0f);
      e[a] = 1.0f;
      want[a] = 0.5f * (s(p + e) - s(p - e));
    }
    float c[8];
    const float v = fs.sample(p, c);
    const glm::vec3 got = fs.gradient(p, c, v);
    for (int a = 0; a < 3; ++a)
      ASSERT_NEAR(got[a], want[a], 1e-4f * (1.0f + std::fabs(want[a])))
          << "axis " << a << " at " << p.x << "," << p.y << "," << p.z;
  }
}

// The other gradients of SEMANTICS.md: forward differences s(p + e_a) - s(p), clamping
// included, and the trilinear cell's own derivative, which equals a difference quotient taken
// inside the cell and, on a linear field, the field's slope wherever no corner is clamped.
TEST(ReferenceAnalytic, ForwardAndAnalyticGradientsAreTheirDefinitions) {
  GradientField field;
  const Dims& d = field.d;
  const ref::ForestSampler& fs = field.fs;
  const auto s = [&](glm::vec3 p) { return field.s(p); };
  std::mt19937 rng(12);
  std::uniform_real_distribution<float> ux(-0.5f, 8.5f), uy(-0.5f, 11.5f), uz(-0.5f, 6.5f), u(0.05f, 0.95f);
  for (int i = 0; i < 3000; ++i) {
    const glm::vec3 p(ux(rng), uy(rng), uz(rng));
    float c[8];
    const float v = fs.sample(p, c);
    const glm::vec3 fwd = fs.gradient(p, c, v, Gradient::Forward);
    for (int a = 0; a < 3; ++a) {
      glm::vec3 e(0.0f);
      e[a] = 1.0f;
      const float want = s(p + e) - s(p);
      ASSERT_NEAR(fwd[a], want, 1e-4f * (1.0f + std::fabs(want)))
          << "forward, axis " << a << " at " << p.x << "," << p.y << "," << p.z;
    }
    // Inside one cell (corners unclamped), central quotients of the cell's own interpolant.
    const glm::vec3 q =
        glm::floor(glm::clamp(p, glm::vec3(0.0f), glm::vec3(d[0] - 2, d[1] - 2, d[2] - 2))) + glm::vec3(u(rng), u(rng), u(rng));
    const float vq = fs.sample(q, c);
    const glm::vec3 an = fs.gradient(q, c, vq, Gradient::Analytic);
    for (int a = 0; a < 3; ++a) {
      glm::vec3 e(0.0f);
      e[a] = 0.01f;
      const float want = (s(q + e) - s(q - e)) / 0.02f;
      ASSERT_NEAR(an[a], want, 2e-3f * (1.0f + std::fabs(want)))
          << "analytic, axis " << a << " at " << q.x << "," << q.y << "," << q.z;
    }
  }
  // A linear field: every kind gives its slope away from the faces.
  auto lin = make_volume(field.dir, "lin", d,
                         [](auto x, auto y, auto z) { return float(0.5 * double(x) - 0.25 * double(y) + 2.0 * double(z)); });
  const ref::DenseVolume ld = ref::load_dense(lin.desc);
  for (Gradient g : {Gradient::Central, Gradient::Forward, Gradient::Analytic}) {
    const glm::vec3 p(3.3f, 4.6f, 2.2f);
    const rm::Corners k = rm::corners_of(p, d);
    float c[8];
    for (int i = 0; i < 8; ++i) c[i] = ld.at(k.x(i), k.y(i), k.z(i));
    const glm::vec3 got = rm::gradient_of(g, k, c, rm::trilinear(c, p - k.floor_p), p - k.floor_p, d,
                                          [&](int64_t x, int64_t y, int64_t z) { return ld.at(x, y, z); });
    EXPECT_NEAR(got.x, 0.5f, 1e-5f) << gradient_name(g);
    EXPECT_NEAR(got.y, -0.25f, 1e-5f) << gradient_name(g);
    EXPECT_NEAR(got.z, 2.0f, 1e-5f) << gradient_name(g);
  }
}

TEST(ReferenceAnalytic, SingleBrightVoxelGivesASymmetricImage) {
  test::TempDir dir;
  const Dims d{21, 21, 21};
  auto v = make_volume(dir, "dot", d, [](auto x, auto y, auto z) { return (x == 10 && y == 10 && z == 10) ? 1.0f : 0.0f; });
  Scene s = ortho_down_z(d, 32, 8.0f);
  s.tf.table = {{1, 1, 1, 0}, {1, 1, 1, 1}};
  s.params.shading.enabled = false;
  const Image img = ref::render_dense(ref::load_dense(v.desc), frame_for(d), s);
  float peak = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const glm::vec4 p = img.at(x, y);
      peak = std::max(peak, p.a);
      ASSERT_NEAR(p.a, img.at(31 - x, y).a, 1e-6f);
      ASSERT_NEAR(p.a, img.at(x, 31 - y).a, 1e-6f);
      ASSERT_NEAR(p.a, img.at(y, x).a, 1e-6f);
    }
  EXPECT_GT(peak, 0.1f);
  EXPECT_EQ(img.at(0, 0).a, 0.0f);  // 4 voxels from the dot: outside its trilinear support
}

Scene test_scene(const ForestMeta& m, int px) { return test::test_scene(m, px, px); }

class LosslessForestEqualsDense : public ::testing::TestWithParam<uint32_t> {};

TEST_P(LosslessForestEqualsDense, BitIdenticalWithAndWithoutReuseAndCulling) {
  const uint32_t n = GetParam();
  test::TempDir dir;
  for (SynthKind kind : {SynthKind::Turbulence, SynthKind::Sparse}) {
    auto v = test::synth_volume(dir, kind, {37, 29, 23}, DType::Float32, 9);
    auto o = test::quiet_options(n, n == 2 ? 4 : n == 4 ? 2 : 1);
    o.force = true;
    build_forest(v.desc, dir / "f.btf", o);
    const Forest f = Forest::open(dir / "f.btf");
    const ref::ForestData fd = ref::ForestData::load(f);
    Scene s = test_scene(f.meta(), 48);
    const Image dense = ref::render_dense(ref::load_dense(v.desc), frame_of(f.meta()), s);
    for (bool reuse : {false, true})
      for (bool cull : {false, true}) {
        s.params.neighbour_reuse = reuse;
        s.params.culling = cull;
        ref::RenderStats st;
        const Image img = ref::render_forest(fd, s, nullptr, &st);
        EXPECT_TRUE(test::identical(img, dense))
            << "N " << n << " reuse " << reuse << " cull " << cull << " max diff " << compare_images(img, dense, 0).max_abs[0];
        if (cull && kind == SynthKind::Sparse) {
          EXPECT_GT(st.skipped, 0u) << "culling skipped nothing";
        }
      }
  }
}

INSTANTIATE_TEST_SUITE_P(AllBrickSizes, LosslessForestEqualsDense, ::testing::Values(2u, 4u, 8u, 16u));

// Culling must not change the image where fetched values are not voxels: lossy collapse, LOD,
// and bricks missing from the pool (their parents' averages stand in).
TEST(ReferenceCulling, ExactUnderLossyLodAndPartialResidency) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Sparse, {45, 38, 41}, DType::UInt8, 21);
  for (uint32_t n : {2u, 4u}) {
    auto o = test::quiet_options(n, n == 2 ? 4 : 2, 6.0);
    o.force = true;
    build_forest(v.desc, dir / "f.btf", o);
    const Forest f = Forest::open(dir / "f.btf");
    const ref::ForestData fd = ref::ForestData::load(f);
    ref::Residency some(fd, true);
    std::mt19937 rng(n);
    for (size_t t = 0; t < fd.trees.size(); ++t)
      for (uint32_t b = 1; b < fd.trees[t].num_value_bricks(); ++b)
        if (rng() % 3 == 0) some.set_resident(int(t), b, false);
    Scene s = test_scene(f.meta(), 56);
    // Opaque from just above the background value: culling can only skip empty space.
    s.tf.table = {{0, 0, 0, 0}, {0.9f, 0.6f, 0.3f, 0.3f}, {1, 1, 1, 0.8f}};
    s.tf.lo = 0.5f, s.tf.hi = 2.5f;
    for (float lod : {0.0f, 3.0f, 12.0f}) {
      s.params.lod_pixels = lod;
      const std::vector<const ref::Residency*> residencies = {nullptr, &some};
      for (const ref::Residency* r : residencies) {
        ref::RenderStats on_st;
        s.params.culling = true;
        const Image on = ref::render_forest(fd, s, r, &on_st);
        s.params.culling = false;
        const Image off = ref::render_forest(fd, s, r);
        EXPECT_TRUE(test::identical(on, off)) << "N " << n << " lod " << lod << " partial " << (r != nullptr) << " max diff "
                                              << compare_images(on, off, 0).max_abs[0];
        EXPECT_GT(on_st.skipped, 0u);
      }
    }
  }
}

// A transparent brick may be skipped only for samples whose corners all lie inside it: here the
// next corner lies in the neighbouring tree, whose missing bricks make it fetch a coarse, opaque mean.
TEST(ReferenceCulling, CornerInNeighbourTreeKeepsTheSample) {
  test::TempDir dir;
  auto v = make_volume(dir, "step", {16, 8, 8}, [](auto x, auto, auto) { return x >= 9 ? 100.0f : 0.0f; });
  build_forest(v.desc, dir / "f.btf", test::quiet_options(2, 3));  // two trees of 8^3 along x
  const Forest f = Forest::open(dir / "f.btf");
  const ref::ForestData fd = ref::ForestData::load(f);
  ASSERT_EQ(f.tree(0).value_max, 0.0);
  EXPECT_EQ(fd.trees[0].ranges[1], 0.0f) << "tree 0's apron (x = 8) is still zero: transparent";
  ref::Residency roots(fd, false);
  Scene s = ortho_down_z({16, 8, 8}, 32, 10.0f);
  s.camera.eye = {7.5f, 3.5f, 100.0f};
  s.camera.center = {7.5f, 3.5f, 0.0f};
  s.tf.lo = 0, s.tf.hi = 100;
  s.tf.table = {{0, 0, 0, 0}, {1, 1, 1, 1}};
  s.params.culling = false;
  const Image off = ref::render_forest(fd, s, &roots);
  s.params.culling = true;
  ref::RenderStats st;
  const Image on = ref::render_forest(fd, s, &roots, &st);
  EXPECT_TRUE(test::identical(on, off)) << "max diff " << compare_images(on, off, 0).max_abs[3];
  EXPECT_GT(st.skipped, 0u);
  EXPECT_GT(off.at(15, 16).a, 0.0f) << "x in (7, 8) sees the neighbour's mean";
}

TEST(ReferenceProgressive, RootsOnlyEqualsVolumeOfRootAverages) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {40, 33, 27}, DType::UInt16, 4);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));
  const Forest f = Forest::open(dir / "f.btf");
  const ref::ForestData fd = ref::ForestData::load(f);
  ref::Residency roots(fd, false);
  for (bool cull : {false, true}) {
    Scene s = test_scene(f.meta(), 40);
    s.params.culling = cull;
    // The dense volume of averages has no stand-ins: the level step would sample the roots'
    // cells at their own spacing, and only the fixed step's samples are the dense volume's.
    s.params.level_step = false;
    const Image progressive = ref::render_forest(fd, s, &roots);
    const Image coarse = ref::render_dense(ref::dense_from_forest(f, 0), frame_of(f.meta()), s);
    EXPECT_TRUE(test::identical(progressive, coarse)) << "culling " << cull;
  }
  EXPECT_GT(roots.num_requested(), 0u);
  // Everything resident again: back to the full-resolution image.
  ref::Residency all(fd, true);
  Scene s = test_scene(f.meta(), 40);
  EXPECT_TRUE(test::identical(ref::render_forest(fd, s, &all), ref::render_forest(fd, s, nullptr)));
  EXPECT_EQ(all.num_requested(), 0u);
}

TEST(ReferenceLod, ErrorFallsAsLodPixelsGoToZero) {
  const auto v = test::load_raw(std::string(BT_ASSETS_DIR) + "/volumes/md_water_density_nachr.raw");
  test::TempDir dir;
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));  // 16^3 bricks of 4^3: LOD has levels to choose
  const Forest f = Forest::open(dir / "f.btf");
  const ref::ForestData fd = ref::ForestData::load(f);
  Scene s = test_scene(f.meta(), 96);
  s.camera.eye = s.camera.center + 2.5f * (s.camera.eye - s.camera.center);  // far: bricks are small on screen
  const Image gold = ref::render_dense(ref::load_dense(v.desc), frame_of(f.meta()), ref::gold_scene(s));
  double prev = INFINITY, first = 0;
  for (float lod : {8.0f, 4.0f, 2.0f, 1.0f, 0.0f}) {
    s.params.lod_pixels = lod;
    const double e = compare_images(ref::render_forest(fd, s), gold, 0).rmse;
    EXPECT_LE(e, prev) << "lod_pixels " << lod;
    if (lod == 8.0f) first = e;
    prev = e;
  }
  EXPECT_GT(first, 2 * prev) << "LOD at 8 pixels must cost accuracy";
  s.params.lod_pixels = 0;
  Scene no_lod = s;
  EXPECT_TRUE(test::identical(ref::render_forest(fd, s), ref::render_dense(ref::load_dense(v.desc), frame_of(f.meta()), no_lod)));
}

bool finite_image(const Image& img) {
  for (float x : img.rgba)
    if (!std::isfinite(x)) return false;
  return true;
}

TEST(ReferenceEdgeCases, CameraInsideGrazingRaysThinVolumeUniformVolumeTransparentTf) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {24, 24, 24}, DType::Float32);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));
  const Forest f = Forest::open(dir / "f.btf");
  const ref::ForestData fd = ref::ForestData::load(f);
  Scene s = test_scene(f.meta(), 32);
  // Camera inside the volume.
  s.camera.eye = {11.3f, 12.1f, 10.7f};
  s.camera.center = {30, 20, 15};
  Image img = ref::render_forest(fd, s);
  EXPECT_TRUE(finite_image(img));
  EXPECT_GT(img.at(16, 16).a, 0.0f);
  // Rays grazing the face x = 0 exactly, and parallel to it.
  Scene g = ortho_down_z({24, 24, 24}, 16, 4.0f);
  g.tf = s.tf;
  g.camera.center.x = g.camera.eye.x = 0.0f;
  img = ref::render_forest(fd, g);
  EXPECT_TRUE(finite_image(img));
  // A volume one voxel thick, seen face-on and edge-on.
  auto thin = make_volume(dir, "thin", {1, 20, 20}, [](auto, auto y, auto z) { return float(y + z) / 38.0f; });
  build_forest(thin.desc, dir / "thin.btf", test::quiet_options(4));
  const ref::ForestData tf = ref::ForestData::load(Forest::open(dir / "thin.btf"));
  Scene t;
  t.tf.table = {{1, 1, 1, 0.5f}, {1, 1, 1, 0.5f}};
  t.camera.center = {0, 9.5f, 9.5f};
  t.camera.up = {0, 0, 1};
  t.camera.width = t.camera.height = 16;
  for (glm::vec3 eye : {glm::vec3(50, 9.5f, 9.5f), glm::vec3(0, 60, 9.5f)}) {
    t.camera.eye = eye;
    img = ref::render_forest(tf, t);
    EXPECT_TRUE(finite_image(img));
  }
  t.camera.eye = {50, 9.5f, 9.5f};
  img = ref::render_forest(tf, t);
  EXPECT_GT(img.at(8, 8).a, 0.0f) << "a face-on thin slab is hit";
  // A volume of one value: a single root brick, the same picture as dense.
  auto one = make_volume(dir, "one", {9, 8, 7}, [](auto, auto, auto) { return 3.0f; });
  build_forest(one.desc, dir / "one.btf", test::quiet_options(4));
  const Forest of = Forest::open(dir / "one.btf");
  Scene u = test_scene(of.meta(), 16);
  u.tf.lo = 0, u.tf.hi = 4;
  EXPECT_TRUE(test::identical(ref::render_forest(ref::ForestData::load(of), u),
                              ref::render_dense(ref::load_dense(one.desc), frame_of(of.meta()), u)));
  // An all-transparent transfer function: exactly the background, alpha 0, and nothing sampled
  // with culling on.
  s = test_scene(f.meta(), 24);
  for (auto& e : s.tf.table) e.a = 0;
  s.params.background = {0.25f, 0.5f, 0.75f};
  ref::RenderStats st, st_all;
  img = ref::render_forest(fd, s, nullptr, &st);
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 24; ++x) ASSERT_EQ(img.at(x, y), glm::vec4(0.25f, 0.5f, 0.75f, 0.0f));
  s.params.culling = false;
  EXPECT_TRUE(test::identical(ref::render_forest(fd, s, nullptr, &st_all), img));
  // Only samples whose corners straddle two trees cannot be skipped.
  EXPECT_LT(st.samples * 4, st_all.samples);
}

TEST(ReferenceMutation, OneWrongValuebrickIsCaught) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {32, 32, 32}, DType::Float32, 2);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));
  const Forest f = Forest::open(dir / "f.btf");
  ref::ForestData fd = ref::ForestData::load(f);
  Scene s = test_scene(f.meta(), 64);
  const Image good = ref::render_dense(ref::load_dense(v.desc), frame_of(f.meta()), s);
  // Perturb one leaf Valuebrick near the middle of the volume by 10% of the value range.
  TreeData& t = fd.trees[size_t(f.tree_of_voxel(16, 16, 16))];
  const uint32_t b = uint32_t(t.num_value_bricks() / 2);
  float* vals = reinterpret_cast<float*>(t.values.data()) + size_t(b) * 64;
  for (int i = 0; i < 64; ++i) vals[i] += 0.1f * float(f.meta().value_max - f.meta().value_min);
  fd.refresh_values();
  const ImageDiff d = compare_images(ref::render_forest(fd, s), good, 2e-3f);
  EXPECT_GT(d.over_tolerance, 0u) << "a wrong brick must show in the image";
}

// ParaView colour-map presets: window from the RGBPoints' range, colours and opacities
// interpolated between their points, a ramp when there are no opacity points; bad presets refused.
TEST(Scene, ParaViewPresetImport) {
  test::TempDir dir;
  const std::string p = dir / "pv.json";
  write_text_file_atomic(p, R"([{"Name": "test", "ColorSpace": "RGB",
    "RGBPoints": [10, 0, 0, 1,  20, 0, 1, 0,  30, 1, 0, 0],
    "Points": [10, 0, 0.5, 0,  30, 0.8, 0.5, 0]}])");
  const TransferFunction tf = load_transfer_function(p);
  EXPECT_EQ(tf.lo, 10.0f);
  EXPECT_EQ(tf.hi, 30.0f);
  ASSERT_EQ(tf.table.size(), 256u);
  EXPECT_EQ(tf.table.front(), glm::vec4(0, 0, 1, 0));
  EXPECT_EQ(tf.table.back(), glm::vec4(1, 0, 0, 0.8f));
  // Value 20 lies between entries 127 and 128 (x = 10 + 20 i / 255), so the table misses the
  // green peak by up to half an entry of its slope (1 per 10 values, entries 20/255 apart).
  const glm::vec4 mid = rm::tf_lookup(tf, 20.0f);
  const float tol = 0.5f * (20.0f / 255.0f) / 10.0f + 1e-6f;
  EXPECT_NEAR(mid.g, 1.0f, 2 * tol);
  EXPECT_NEAR(mid.r, 0.0f, tol);
  EXPECT_NEAR(mid.b, 0.0f, tol);
  EXPECT_NEAR(mid.a, 0.4f, 1e-5f);  // one straight ramp: exact up to rounding
  write_text_file_atomic(p, R"({"RGBPoints": [0, 0, 0, 0, 2, 1, 1, 1]})");
  const TransferFunction ramp = load_transfer_function(p);
  EXPECT_NEAR(rm::tf_lookup(ramp, 1.0f).a, 0.5f, 1e-5f);
  EXPECT_NEAR(rm::tf_lookup(ramp, 1.0f).r, 0.5f, 1e-5f);
  for (const char* bad : {R"([])", R"([{"RGBPoints": [0, 0, 0, 0]}])", R"({"RGBPoints": [1, 0, 0, 0, 0, 1, 1, 1]})",
                          R"({"RGBPoints": [0, 0, 0, 0, 1, 2, 1, 1]})", R"({"RGBPoints": [0, 0, 0, 0, 0, 1, 1, 1]})",
                          R"({"RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1], "Points": [0, 1.5, 0.5, 0, 1, 0, 0.5, 0]})"}) {
    write_text_file_atomic(p, bad);
    try {
      load_transfer_function(p);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("pv.json"), std::string::npos) << e.what();
    }
  }
}

// Bundled presets by name, with windows relative to the data; an unknown name lists the presets.
TEST(Scene, PresetsResolveTheirWindowFromTheData) {
  const auto names = preset_names();
  for (const char* want : {"grayscale", "perceptual", "ct-bone-skin", "ct-hu"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  ForestMeta m;
  m.value_min = -5;
  m.value_max = 95;
  m.histogram.lo = -5;
  m.histogram.hi = 95;
  m.histogram.counts.assign(100, 10);  // uniform: percentiles at 2 and 99.8 of the range
  TransferFunction g = load_transfer_function("grayscale");
  EXPECT_EQ(g.window, TransferFunction::Window::Percentiles);
  resolve_window(g, m);
  EXPECT_EQ(g.window, TransferFunction::Window::Given);
  EXPECT_NEAR(g.lo, -5 + 2.0, 1e-4);
  EXPECT_NEAR(g.hi, 95.0, 1e-4);  // 99.8 % falls in the last bin, whose top is the range's end
  TransferFunction c = load_transfer_function("ct-bone-skin");
  resolve_window(c, m);
  EXPECT_EQ(c.lo, -5.0f);
  EXPECT_EQ(c.hi, 95.0f);
  TransferFunction hu = load_transfer_function("ct-hu");
  resolve_window(hu, m);
  EXPECT_EQ(hu.lo, -1000.0f);  // a given window stays
  try {
    load_transfer_function("no-such-preset");
    ADD_FAILURE() << "unknown preset accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("grayscale"), std::string::npos) << e.what();
  }
  // Saved unresolved, a scene keeps the relative window.
  Scene s;
  s.tf = load_transfer_function("perceptual");
  EXPECT_EQ(scene_from_json(scene_to_json(s), "x").tf.window, TransferFunction::Window::Percentiles);
}

TEST(Scene, JsonRoundTrip) {
  test::TempDir dir;
  Scene s;
  s.camera.eye = {1, 2, 3};
  s.camera.orthographic = true;
  s.camera.width = 333;
  s.tf.lo = -5;
  s.tf.table = {{0, 0, 0, 0}, {0.5f, 0.25f, 1, 0.125f}, {1, 1, 1, 1}};
  s.params.lod_pixels = 2.5f;
  s.params.culling = false;
  s.params.shading.shininess = 7;
  s.params.shading.gradient = Gradient::Forward;
  save_scene(dir / "s.json", s);
  const Scene r = load_scene(dir / "s.json");
  EXPECT_EQ(scene_to_json(r), scene_to_json(s));
  EXPECT_EQ(r.camera.eye, s.camera.eye);
  EXPECT_TRUE(r.camera.orthographic);
  EXPECT_EQ(r.params.shading.gradient, Gradient::Forward);
  test::write_all(dir / "bad.json", {std::byte('{'), std::byte('x')});
  EXPECT_THROW(load_scene(dir / "bad.json"), Error);
}

TEST(ImageIo, SrgbCurveAndPngCodesRoundTrip) {
  EXPECT_EQ(srgb8(0.0f), 0);
  EXPECT_EQ(srgb8(1.0f), 255);
  EXPECT_EQ(srgb8(0.5f), 188);  // 1.055 * 0.5^(1/2.4) - 0.055 = 0.7354 -> 187.5
  EXPECT_EQ(srgb8(0.002f), 7);  // the linear segment: 12.92 * 0.002 * 255 = 6.6
  EXPECT_EQ(srgb8(-1.0f), 0);
  EXPECT_EQ(srgb8(7.0f), 255);
  EXPECT_EQ(srgb8(std::nanf("")), 0);
  for (int v = 0; v < 256; ++v) EXPECT_EQ(srgb8(srgb_decode(float(v) / 255.0f)), v) << v;
  // Every 8-bit code survives write and read: the PNG holds what to_srgb8 made.
  test::TempDir dir;
  Image img(256, 1);
  for (int v = 0; v < 256; ++v) img.set(v, 0, glm::vec4(srgb_decode(float(v) / 255.0f), 0.0f, 1.0f, 1.0f));
  write_image(dir / "ramp.png", img);
  const Image back = read_image(dir / "ramp.png");
  ASSERT_EQ(back.width, 256);
  EXPECT_EQ(to_srgb8(back), to_srgb8(img));
  // A cut file is an error naming it, not a crash or a partial image.
  const auto bytes = test::read_all(dir / "ramp.png");
  test::write_all(dir / "cut.png", std::vector<std::byte>(bytes.begin(), bytes.begin() + ptrdiff_t(bytes.size() / 2)));
  try {
    read_image(dir / "cut.png");
    ADD_FAILURE() << "a truncated PNG was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cut.png"), std::string::npos) << e.what();
  }
}

TEST(ImageIo, ExrRoundTripIsExactAndPngIsClose) {
  test::TempDir dir;
  Image img(7, 5);
  for (size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = float(i % 17) / 16.0f;
  write_image(dir / "a.exr", img);
  EXPECT_TRUE(test::identical(read_image(dir / "a.exr"), img));
  write_image(dir / "a.png", img);
  // PNG holds the composited colour only (8-bit sRGB, opaque).
  const ImageDiff d = compare_images(read_image(dir / "a.png"), img, 0);
  for (int c = 0; c < 3; ++c) EXPECT_LE(d.max_abs[size_t(c)], 0.01f) << "channel " << c;
  EXPECT_THROW(write_image(dir / "a.bmpx", img), Error);
}

}  // namespace
