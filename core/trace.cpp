// SPDX-License-Identifier: Apache-2.0
#include "trace.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>

namespace bt {
namespace {
double monotonic_s() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return double(t.tv_sec) + double(t.tv_nsec) * 1e-9;
}

// The process's start on the monotonic clock: /proc/self/stat's start time (field 22, clock ticks
// since boot) against /proc/uptime, so that the loader's time before main() is counted too.
double process_start_s() {
  const double now = monotonic_s();
  unsigned long long ticks = 0;
  double up = 0;
  if (FILE* f = std::fopen("/proc/self/stat", "r")) {
    char buf[1024];
    if (std::fgets(buf, sizeof buf, f)) {
      const char* p = buf;
      for (int field = 1; *p && field < 22; ++p)
        if (*p == ' ') ++field;
      ticks = std::strtoull(p, nullptr, 10);
    }
    std::fclose(f);
  }
  if (FILE* u = std::fopen("/proc/uptime", "r")) {
    if (std::fscanf(u, "%lf", &up) != 1) up = 0;
    std::fclose(u);
  }
  if (ticks == 0 || up <= 0) return now;
  return now - (up - double(ticks) / double(sysconf(_SC_CLK_TCK)));
}
}  // namespace

void trace(const char* phase) {
  static const bool on = std::getenv("BT_TRACE") != nullptr;
  if (!on) return;
  static const double start = process_start_s();
  std::fprintf(stderr, "bt-trace %8.1f ms  %s\n", (monotonic_s() - start) * 1e3, phase);
}
}  // namespace bt
