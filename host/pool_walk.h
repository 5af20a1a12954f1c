// SPDX-License-Identifier: Apache-2.0
#pragma once
// BrickPool::walk_resident, for the tables written from the resident trees (block_table.cpp,
// coarse_table.cpp, lod_cut.cpp): every resident brick a walk can reach, not below the LOD cut.
#include <bit>
#include <string>
#include <vector>

#include "brick_pool.h"
#include "errors.h"

namespace bt::vk {

template <class F>
void BrickPool::walk_resident(F&& f) const {
  struct Node {
    int32_t value_slot, index_slot;
    int64_t org[3];
    uint32_t level;
  };
  const uint32_t n = meta_.brick_size, nlog = uint32_t(std::countr_zero(n));
  std::vector<Node> stack;
  const Dims& tg = meta_.tree_grid;
  for (int t = 0; t < meta_.num_trees(); ++t) {
    const auto it = slot_of_.find(NodeKey{t, 0}.packed());
    if (it == slot_of_.end()) throw Error("brick pool: tree " + std::to_string(t) + " has no root");
    const int64_t at[3] = {int64_t(t % tg[0]), int64_t(t / tg[0] % tg[1]), int64_t(t / (tg[0] * tg[1]))};
    stack.push_back({it->second,
                     slots_[size_t(it->second)].index_slot,
                     {at[0] * meta_.tree_size, at[1] * meta_.tree_size, at[2] * meta_.tree_size},
                     0});
  }
  while (!stack.empty()) {
    const Node node = stack.back();
    stack.pop_back();
    if (!f(node.value_slot, node.index_slot, node.org, node.level) || node.index_slot < 0) continue;
    const int64_t cs = meta_.tree_size >> (nlog * (node.level + 1));  // a cell's voxels per axis
    const int32_t* e = child_entries(node.index_slot);
    for (uint32_t c = 0; c < cells_; ++c)
      if (e[2 * c] >= 0 && !lod_stops(e[2 * c]))  // the LOD cut (set_lod) ends the walks above
        stack.push_back({e[2 * c],
                         e[2 * c + 1],
                         {node.org[0] + int64_t(c & (n - 1)) * cs, node.org[1] + int64_t((c >> nlog) & (n - 1)) * cs,
                          node.org[2] + int64_t(c >> (2 * nlog)) * cs},
                         node.level + 1});
  }
}

}  // namespace bt::vk
