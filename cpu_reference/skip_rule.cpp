// SPDX-License-Identifier: Apache-2.0
#include "skip_rule.h"

#include <algorithm>
#include <cmath>

#include "render_math.h"

namespace bt::ref {
namespace {

// How far a trilinear sample of values in [lo, hi] may round outside that range, with room to
// spare (SEMANTICS.md "Culling": 16 float epsilons of the larger magnitude).
float margin(float lo, float hi) {
  return 16.0f * std::numeric_limits<float>::epsilon() * std::max(std::fabs(lo), std::fabs(hi));
}

}  // namespace

SkipRule::SkipRule(RenderMode mode, const TransferFunction& tf, float iso) : mode_(mode), tf_(&tf), iso_(iso) {
  if (mode != RenderMode::Dvr) return;  // MIP makes one rule per ray
  for (size_t i = 0; i < tf.table.size(); ++i)
    if (tf.table[i].a > 0.0f) opaque_entries_.push_back(int(i));
}

// A lookup at table position x weighs entry i by max(0, 1 - |x - i|): entry i can colour a value
// of the range iff some position of it lies strictly within one entry of i. Positions grow with
// the value, so the range's positions are [x_lo, x_hi], and entry i matters iff
// x_lo < i + 1 and x_hi > i - 1. The first opaque entry above x_lo - 1 decides.
bool SkipRule::transparent(float lo, float hi) const {
  const float e = margin(lo, hi);
  const double x_lo = rm::tf_position(*tf_, lo - e), x_hi = rm::tf_position(*tf_, hi + e);
  const auto first =
      std::upper_bound(opaque_entries_.begin(), opaque_entries_.end(), x_lo - 1.0, [](double x, int i) { return x < double(i); });
  return first == opaque_entries_.end() || !(double(*first) - 1.0 < x_hi);
}

bool SkipRule::skip(float lo, float hi) const {
  const float e = margin(lo, hi);
  switch (mode_) {
    case RenderMode::Iso: return hi + e < iso_ || lo - e >= iso_;  // no sample reaches the other side
    case RenderMode::Mip: return hi + e <= ray_max_;               // none beats the ray's maximum
    default: return transparent(lo, hi);
  }
}

}  // namespace bt::ref
