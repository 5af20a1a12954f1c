// SPDX-License-Identifier: Apache-2.0
// Forest::validate: every checksum (by loading every level) and every structural invariant the
// builder promises, reported one line per problem.
#include <algorithm>

#include "errors.h"
#include "forest.h"

namespace bt {

std::vector<std::string> Forest::validate() const {
  std::vector<std::string> problems;
  const uint32_t n = meta_.brick_size;
  const size_t ncell = size_t(n) * n * n;
  for (int id = 0; id < num_trees(); ++id) {
    const TreeInfo& t = tree(id);
    auto report = [&](const std::string& what) { problems.push_back(t.bin_path + ": " + what); };
    TreeData d;
    try {
      d = load_tree(id);
    } catch (const Error& e) {
      problems.push_back(e.what());
      continue;
    }
    const size_t nv = d.num_value_bricks(), ni = d.index_bricks.size() / ncell;
    std::vector<int> parent_refs(nv, 0), index_refs(ni, 0);
    size_t bad = 0;
    for (size_t l = 0; l < t.levels.size(); ++l) {
      const auto& e = t.levels[l];
      for (uint32_t b = e.first_value_brick; b < e.first_value_brick + e.num_value_bricks; ++b) {
        if (d.levels[b] != l) {
          ++bad;
          continue;
        }
        const float lo = d.ranges[2 * b], hi = d.ranges[2 * b + 1];
        if (!(lo <= hi)) {
          report("brick " + std::to_string(b) + " has an empty value range");
          continue;
        }
        const int32_t ib = d.index_brick_of[b];
        if (ib < 0) continue;
        if (size_t(ib) >= ni || uint32_t(ib) < e.first_index_brick || uint32_t(ib) >= e.first_index_brick + e.num_index_bricks) {
          report("brick " + std::to_string(b) + " points at index brick " + std::to_string(ib) + " outside its level");
          continue;
        }
        index_refs[size_t(ib)]++;
        if (l + 1 >= t.levels.size()) {
          report("brick " + std::to_string(b) + " on the last level has children");
          continue;
        }
        const auto& next = t.levels[l + 1];
        for (size_t c = 0; c < ncell; ++c) {
          const int32_t ch = d.index_bricks[size_t(ib) * ncell + c];
          if (ch < 0) continue;
          if (uint32_t(ch) < next.first_value_brick || uint32_t(ch) >= next.first_value_brick + next.num_value_bricks) {
            report("index brick " + std::to_string(ib) + " names child " + std::to_string(ch) + " outside the next level");
            continue;
          }
          parent_refs[size_t(ch)]++;
          // A child's apron region lies inside its parent's, and the parent cell is a mean of it.
          const float clo = d.ranges[2 * size_t(ch)], chi = d.ranges[2 * size_t(ch) + 1];
          if (clo < lo || chi > hi) report("brick " + std::to_string(ch) + " range is not inside its parent's");
          const double pv = d.cell_value(b, uint32_t(c));
          if (pv < clo || pv > chi)
            report("brick " + std::to_string(b) + " cell " + std::to_string(c) + " value lies outside its child's range");
        }
      }
    }
    if (bad) report(std::to_string(bad) + " bricks carry the wrong level number");
    if (parent_refs[0] != 0) report("the root brick is referenced as a child");
    for (size_t b = 1; b < nv; ++b)
      if (parent_refs[b] != 1) {
        report("brick " + std::to_string(b) + " has " + std::to_string(parent_refs[b]) + " parents");
        break;
      }
    for (size_t i = 0; i < ni; ++i)
      if (index_refs[i] != 1) {
        report("index brick " + std::to_string(i) + " is referenced " + std::to_string(index_refs[i]) + " times");
        break;
      }
    if (t.value_min < meta_.value_min || t.value_max > meta_.value_max) report("value range outside the forest's");
  }
  // The histogram, spacing and the other forest-wide rules are the reader's (forest_meta_from_json):
  // a forest that breaks them does not open.
  return problems;
}

}  // namespace bt
