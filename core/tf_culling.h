#pragma once
// Opacity-zero test of a value range under a transfer function (SEMANTICS.md "Culling"). One
// definition for the CPU reference and for the Vulkan host, which evaluates it per brick and
// hands the shader the answers, so that both renderers skip exactly the same bricks.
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

}  // namespace bt
