// SPDX-License-Identifier: Apache-2.0
#pragma once
// What every benchmark shares: a monotonic clock, the median of repetitions, the git revision
// that goes into each CSV row (BENCH.md).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

namespace bt::bench {

inline double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return 0;
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

inline std::string git_rev() {
  FILE* p = popen("git rev-parse --short HEAD 2>/dev/null", "r");
  char b[64] = {0};
  if (p) {
    if (!fgets(b, sizeof b, p)) b[0] = 0;
    pclose(p);
  }
  std::string s(b);
  while (!s.empty() && s.back() == '\n') s.pop_back();
  return s.empty() ? "unknown" : s;
}

}  // namespace bt::bench
