// SPDX-License-Identifier: Apache-2.0
#pragma once
// Faulting memory in before it is written: fresh pages are otherwise faulted (and zeroed) one at
// a time by the first write. MADV_POPULATE_WRITE (Linux 5.14) maps them writable without
// changing their contents, so it may run beside threads writing the same memory.
#include <cstddef>

namespace bt {

// The pages spanning [p, p + bytes). False where the kernel cannot (then nothing is done).
bool populate_pages(void* p, size_t bytes);

// The same for the pages of [p, p + bytes) from the first one not resident (mincore) on: a
// populate call over pages already resident is not free (the kernel walks and marks every page
// accessed, moving it on its LRU lists under a lock the loaders then contend for).
void populate_missing_pages(void* p, size_t bytes);

// Maps the pages of a file mapping spanning [p, p + bytes) readable (MADV_POPULATE_READ), reading
// them in where they are not cached, without a fault each. 0, or the errno: EFAULT where part of
// the range lies beyond the end of the file (an access there would raise SIGBUS), EINVAL where
// the kernel has no such call.
int populate_for_reading(const void* p, size_t bytes);

}  // namespace bt
