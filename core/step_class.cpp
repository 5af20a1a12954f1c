// SPDX-License-Identifier: Apache-2.0
#include "step_class.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "render_math.h"
#include "tf_culling.h"

namespace bt {

TfOpacityBound::TfOpacityBound(const TransferFunction& tf) : tf_(&tf) {
  // A sparse table: the largest of any run of entries in two lookups, whatever its length (the
  // host asks once per brick of the pool, the reference once per brick of the forest).
  const size_t k = tf.table.size();
  max_.emplace_back(k);
  for (size_t i = 0; i < k; ++i) max_[0][i] = tf.table[i].a;
  for (size_t j = 1; (size_t(1) << j) <= k; ++j) {
    const size_t half = size_t(1) << (j - 1);
    std::vector<float> m(k - (size_t(1) << j) + 1);
    for (size_t i = 0; i < m.size(); ++i) m[i] = std::max(max_[j - 1][i], max_[j - 1][i + half]);
    max_.push_back(std::move(m));
  }
}

float TfOpacityBound::max_opacity(float lo, float hi) const {
  const float e = SkipTest::widen(lo, hi);
  const int last = int(tf_->table.size()) - 1;
  // Opacity is piecewise linear in the table position: its largest value over [x_lo, x_hi] is at
  // an end or at an entry between. The ends' lookups are rounded up by a few ulps so that no
  // float lookup of a value in the range can exceed the bound.
  const float x_lo = rm::tf_position(*tf_, lo - e), x_hi = rm::tf_position(*tf_, hi + e);
  const auto at = [&](float x) {
    const int i = std::min(int(x), last), j = std::min(i + 1, last);
    const double f = double(x) - double(i);
    return float(((1.0 - f) * double(tf_->table[size_t(i)].a) + f * double(tf_->table[size_t(j)].a)) * (1.0 + 1e-6));
  };
  float m = std::max(at(x_lo), at(x_hi));
  const int a = int(std::floor(x_lo)) + 1, b = int(std::ceil(x_hi)) - 1;  // the entries strictly inside
  if (a <= b) {
    const int j = std::bit_width(unsigned(b - a + 1)) - 1;
    m = std::max(m, std::max(max_[size_t(j)][size_t(a)], max_[size_t(j)][size_t(b - (1 << j) + 1)]));
  }
  return m;
}

int step_class(float max_opacity, float h, float tolerance) {
  if (!(tolerance > 0.0f)) return 0;
  for (int m = kMaxStepClass; m > 0; --m)
    if (rm::correct_opacity(max_opacity, h * float(1 << m)) <= tolerance) return m;
  return 0;
}

}  // namespace bt
