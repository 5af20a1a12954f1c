// SPDX-License-Identifier: Apache-2.0
#pragma once
// Progressive accumulation: the mean of the frames added since the last reset, pixel by pixel,
// in float. Both renderers' accumulated images go through this, so they average identically.
#include "errors.h"
#include "image.h"

namespace bt {

class Accumulator {
 public:
  void reset() {
    count_ = 0;
    sum_.clear();
  }
  void add(const Image& img) {
    if (count_ > 0 && (img.width != w_ || img.height != h_)) throw Error("accumulator: frames differ in size");
    if (count_ == 0) {
      w_ = img.width, h_ = img.height;
      sum_.assign(img.rgba.size(), 0.0f);
    }
    for (size_t i = 0; i < sum_.size(); ++i) sum_[i] += img.rgba[i];
    ++count_;
  }
  int count() const { return count_; }
  Image mean() const {
    Image out(w_, h_);
    const float inv = count_ ? 1.0f / float(count_) : 0.0f;
    for (size_t i = 0; i < sum_.size(); ++i) out.rgba[i] = sum_[i] * inv;
    return out;
  }

 private:
  int count_ = 0, w_ = 0, h_ = 0;
  std::vector<float> sum_;
};

}  // namespace bt
