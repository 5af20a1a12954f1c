// SPDX-License-Identifier: Apache-2.0
#pragma once
// The adaptive step's per-brick spacing (SEMANTICS.md "Options that trade accuracy for speed",
// adaptive step): from the largest opacity the transfer function can give a value of a brick's
// range, the largest power-of-two number of steps whose joint opacity stays within the
// tolerance. The definition of the image, so the reference and the Vulkan host share it, as
// they share tf_lookup.
#include <vector>

#include "scene.h"

namespace bt {

// Step classes 0..kMaxStepClass: a sample of class m stands for 2^m steps.
constexpr int kMaxStepClass = 3;

class TfOpacityBound {
 public:
  explicit TfOpacityBound(const TransferFunction& tf);
  // The largest opacity a lookup of a value in [lo, hi] (widened as culling widens it) can
  // give: the lookups at its ends and the entries between them.
  float max_opacity(float lo, float hi) const;

 private:
  const TransferFunction* tf_;
  std::vector<std::vector<float>> max_;  // max_[j][i]: the largest opacity of entries [i, i + 2^j)
};

// The largest m <= kMaxStepClass with 1 - (1 - a)^(2^m h) <= tolerance; 0 for tolerance <= 0
// (the option off: the fixed step).
int step_class(float max_opacity, float h, float tolerance);

}  // namespace bt
