// SPDX-License-Identifier: Apache-2.0
#pragma once
// Opacity-zero test of a value range under a transfer function (SEMANTICS.md "Culling"), for the
// Vulkan host, which evaluates it per brick and hands the shader the answers. The CPU reference
// has its own (cpu_reference/skip_rule.h), written apart; tests/skip_rule_test.cpp checks that
// both skip the same ranges, which the request tests need.
#include <limits>
#include <vector>

#include "scene.h"

namespace bt {

class TfCulling {
 public:
  explicit TfCulling(const TransferFunction& tf);
  // True when every value in [lo, hi], and every trilinear sample of such values, maps to
  // opacity zero, including interpolated table entries.
  bool transparent(float lo, float hi) const;

 private:
  const TransferFunction* tf_;
  std::vector<int> nonzero_prefix_;  // nonzero_prefix_[i] = entries with alpha > 0 below i
};

// Which value ranges a ray may skip without changing its pixel, per render mode (RENDERING.md
// "Render modes"): DVR, those the TF makes transparent; isosurface, those on one side of the
// iso-value (no crossing inside); MIP, those whose maximum cannot beat the ray's maximum so far.
// Trilinear samples of values in [lo, hi] may round a few ulps outside it: every test widens
// the range by far more, as TfCulling does.
struct SkipTest {
  RenderMode mode = RenderMode::Dvr;
  const TfCulling* tf = nullptr;                            // Dvr
  float iso = 0;                                            // Iso
  float ray_max = -std::numeric_limits<float>::infinity();  // Mip: updated by the ray
  static float widen(float lo, float hi);
  bool skip(float lo, float hi) const {
    switch (mode) {
      case RenderMode::Iso: {
        const float e = widen(lo, hi);
        return hi + e < iso || lo - e >= iso;
      }
      case RenderMode::Mip: return hi + widen(lo, hi) <= ray_max;
      default: return tf->transparent(lo, hi);
    }
  }
};

}  // namespace bt
