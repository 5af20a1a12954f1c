// SPDX-License-Identifier: Apache-2.0
#include "tf_culling.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "render_math.h"

namespace bt {

TfCulling::TfCulling(const TransferFunction& tf) : tf_(&tf), nonzero_prefix_(tf.table.size() + 1, 0) {
  for (size_t i = 0; i < tf.table.size(); ++i) nonzero_prefix_[i + 1] = nonzero_prefix_[i] + (tf.table[i].a > 0 ? 1 : 0);
}

float SkipTest::widen(float lo, float hi) {
  return 16.0f * std::numeric_limits<float>::epsilon() * std::max(std::fabs(lo), std::fabs(hi));
}

bool TfCulling::transparent(float lo, float hi) const {
  // A trilinear sample of values in [lo, hi] may round a few ulps (relative to the larger
  // magnitude) outside it: widen by far more. Equal zero corners interpolate to exactly zero.
  const float eps = SkipTest::widen(lo, hi);
  const int last = int(tf_->table.size()) - 1;
  // Lookups read entries floor(x) and floor(x) + 1, the latter with weight x - floor(x), which
  // is zero (and the entry irrelevant) exactly when x is an integer: hence ceil for the top.
  const int a = std::clamp(int(std::floor(rm::tf_position(*tf_, lo - eps))), 0, last);
  const int b = std::clamp(int(std::ceil(rm::tf_position(*tf_, hi + eps))), 0, last);
  return nonzero_prefix_[size_t(b) + 1] - nonzero_prefix_[size_t(a)] == 0;
}

}  // namespace bt
