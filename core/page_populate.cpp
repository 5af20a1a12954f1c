// SPDX-License-Identifier: Apache-2.0
#include "page_populate.h"

#include <sys/mman.h>

#include <cerrno>
#include <cstdint>
#include <vector>

namespace bt {

bool populate_pages(void* p, size_t bytes) {
#ifdef MADV_POPULATE_WRITE
  constexpr uintptr_t kPage = 4096;
  const uintptr_t lo = reinterpret_cast<uintptr_t>(p) & ~(kPage - 1);
  const uintptr_t hi = (reinterpret_cast<uintptr_t>(p) + bytes + kPage - 1) & ~(kPage - 1);
  return ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_POPULATE_WRITE) == 0;
#else
  (void)p, (void)bytes;
  return false;
#endif
}

void populate_missing_pages(void* p, size_t bytes) {
  constexpr uintptr_t kPage = 4096;
  const uintptr_t lo = reinterpret_cast<uintptr_t>(p) & ~(kPage - 1);
  const uintptr_t hi = (reinterpret_cast<uintptr_t>(p) + bytes + kPage - 1) & ~(kPage - 1);
  thread_local std::vector<unsigned char> resident;
  resident.resize((hi - lo) / kPage);
  if (::mincore(reinterpret_cast<void*>(lo), hi - lo, resident.data()) != 0) {
    (void)populate_pages(p, bytes);  // cannot tell: as if none were
    return;
  }
  size_t k = 0;
  while (k < resident.size() && (resident[k] & 1)) ++k;
  if (k < resident.size()) (void)populate_pages(reinterpret_cast<void*>(lo + k * kPage), hi - lo - k * kPage);
}

int populate_for_reading(const void* p, size_t bytes) {
#ifdef MADV_POPULATE_READ
  constexpr uintptr_t kPage = 4096;
  const uintptr_t lo = reinterpret_cast<uintptr_t>(p) & ~(kPage - 1);
  const uintptr_t hi = (reinterpret_cast<uintptr_t>(p) + bytes + kPage - 1) & ~(kPage - 1);
  return ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_POPULATE_READ) == 0 ? 0 : errno;
#else
  (void)p, (void)bytes;
  return EINVAL;
#endif
}

}  // namespace bt
