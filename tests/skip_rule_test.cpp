// SPDX-License-Identifier: Apache-2.0
// The reference's skip rule (cpu_reference/skip_rule.h) and the Vulkan host's (core/tf_culling.h)
// are written apart; the request tests need them to skip the same bricks, and the image needs
// each to skip only what cannot show. Both are checked here on ranges chosen where they could
// part: at table entries, an ulp either side of them, outside the window, and at the iso-value.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render_math.h"
#include "skip_rule.h"
#include "tf_culling.h"

namespace bt {
namespace {

TransferFunction random_tf(std::mt19937& rng) {
  std::uniform_int_distribution<int> size(2, 300);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  TransferFunction tf;
  tf.table.resize(size_t(size(rng)));
  const float opaque_share = u(rng) * 0.3f;  // mostly transparent tables, as in sparse scenes
  for (auto& e : tf.table) {
    e = glm::vec4(u(rng), u(rng), u(rng), 0.0f);
    if (u(rng) < opaque_share) e.a = u(rng) < 0.2f ? 1e-30f : u(rng);  // a tiny opacity still counts
  }
  const float scale = std::pow(10.0f, std::uniform_real_distribution<float>(-3.0f, 6.0f)(rng));
  tf.lo = (u(rng) - 0.5f) * scale;
  tf.hi = tf.lo + (0.001f + u(rng)) * scale;
  return tf;
}

// A value at table position x (or a little off it, by ulps): where the two rules could part.
float value_near(const TransferFunction& tf, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float k = float(tf.table.size() - 1);
  const float x = u(rng) < 0.6f ? std::floor(u(rng) * (k + 1.0f)) : u(rng) * k;
  float v = tf.lo + (tf.hi - tf.lo) * (x / k) + (u(rng) - 0.5f) * (u(rng) < 0.1f ? 4.0f : 0.0f) * (tf.hi - tf.lo);
  for (int n = std::uniform_int_distribution<int>(-40, 40)(rng); n != 0; n += n > 0 ? -1 : 1)
    v = std::nextafter(v, n > 0 ? INFINITY : -INFINITY);
  return v;
}

TEST(SkipRule, AgreesWithTheHostsTestOnEveryRange) {
  std::mt19937 rng(31);
  int skipped = 0, kept = 0;
  for (int t = 0; t < 400; ++t) {
    const TransferFunction tf = random_tf(rng);
    const TfCulling host_tf(tf);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const float iso = value_near(tf, rng);
    for (int r = 0; r < 500; ++r) {
      float lo = value_near(tf, rng), hi = u(rng) < 0.2f ? lo : value_near(tf, rng);
      if (lo > hi) std::swap(lo, hi);
      SkipTest host;
      host.tf = &host_tf;
      host.iso = iso;
      host.ray_max = value_near(tf, rng);
      for (RenderMode mode : {RenderMode::Dvr, RenderMode::Iso, RenderMode::Mip}) {
        host.mode = mode;
        ref::SkipRule mine(mode, tf, iso);
        mine.set_ray_max(host.ray_max);
        const bool a = host.skip(lo, hi), b = mine.skip(lo, hi);
        ASSERT_EQ(a, b) << mode_name(mode) << " range [" << lo << ", " << hi << "] table " << tf.table.size() << " over ["
                        << tf.lo << ", " << tf.hi << "] iso " << iso << " ray max " << host.ray_max;
        (a ? skipped : kept) += 1;
      }
    }
  }
  // Both answers came up often: the agreement is not that of two rules that always say no.
  EXPECT_GT(skipped, 50000);
  EXPECT_GT(kept, 50000);
}

// Soundness against the definition itself: a DVR range the rule skips holds no value whose
// lookup has opacity, tried at its ends and at many values between.
TEST(SkipRule, SkipsNoRangeWithAnOpaqueValue) {
  std::mt19937 rng(7);
  int skipped = 0;
  for (int t = 0; t < 300; ++t) {
    const TransferFunction tf = random_tf(rng);
    const ref::SkipRule rule(RenderMode::Dvr, tf, 0.0f);
    for (int r = 0; r < 200; ++r) {
      float lo = value_near(tf, rng), hi = value_near(tf, rng);
      if (lo > hi) std::swap(lo, hi);
      if (!rule.skip(lo, hi)) continue;
      ++skipped;
      for (int i = 0; i <= 64; ++i) {
        const float v = i == 64 ? hi : lo + (hi - lo) * (float(i) / 64.0f);
        ASSERT_EQ(rm::tf_lookup(tf, v).a, 0.0f) << "skipped [" << lo << ", " << hi << "] holds " << v;
      }
    }
  }
  EXPECT_GT(skipped, 1000);
}

// A range that reaches an opaque entry by an ulp is not skipped, one that stops an ulp short of
// that entry's reach is (the rule is as tight as the lookup, not only safe).
TEST(SkipRule, IsTightAtAnEntrysReach) {
  TransferFunction tf;
  tf.lo = 0.0f;
  tf.hi = 10.0f;
  tf.table.assign(11, glm::vec4(1.0f, 1.0f, 1.0f, 0.0f));
  tf.table[5].a = 0.5f;  // reaches values in (4, 6)
  const ref::SkipRule rule(RenderMode::Dvr, tf, 0.0f);
  EXPECT_TRUE(rule.skip(0.0f, 3.99f));
  EXPECT_FALSE(rule.skip(0.0f, 4.01f));
  EXPECT_TRUE(rule.skip(6.01f, 10.0f));
  EXPECT_FALSE(rule.skip(5.99f, 10.0f));
  EXPECT_FALSE(rule.skip(5.0f, 5.0f));
  EXPECT_GT(rm::tf_lookup(tf, 4.01f).a, 0.0f);
  EXPECT_GT(rm::tf_lookup(tf, 5.99f).a, 0.0f);
}

}  // namespace
}  // namespace bt
