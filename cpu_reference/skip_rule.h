// SPDX-License-Identifier: Apache-2.0
#pragma once
// The reference's own test of which value ranges a ray may skip (SEMANTICS.md "Culling"). The
// Vulkan host decides the same question with core/tf_culling.h; the two are written apart so
// that a mistake in one shows up as a difference in the differential tests instead of sitting
// in both renderers, and tests/skip_rule_test.cpp checks that they agree.
#include <limits>
#include <vector>

#include "scene.h"

namespace bt::ref {

class SkipRule {
 public:
  // DVR needs the transfer function (kept by reference: it must outlive the rule).
  SkipRule(RenderMode mode, const TransferFunction& tf, float iso);
  // MIP only: the largest sample the ray has taken so far.
  void set_ray_max(float m) { ray_max_ = m; }
  // True when no sample interpolated from values in [lo, hi] can change the pixel.
  bool skip(float lo, float hi) const;

 private:
  bool transparent(float lo, float hi) const;
  RenderMode mode_;
  const TransferFunction* tf_;
  float iso_;
  float ray_max_ = -std::numeric_limits<float>::infinity();
  std::vector<int> opaque_entries_;  // indices of the entries with opacity > 0, ascending
};

}  // namespace bt::ref
