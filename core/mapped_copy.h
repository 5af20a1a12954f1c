// SPDX-License-Identifier: Apache-2.0
#pragma once
// Copying out of a read-only file mapping. Streaming copies bricks straight from the page cache
// this way, one copy instead of pread's copy into a buffer and a second into the pool slot
// (STREAMING.md "Reads from a mapping"). A mapped file that shrinks under the copy would raise
// SIGBUS; inside `copy_guarded` that becomes a false return, so the caller can report the file
// as truncated instead of the process dying.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace bt {

// Runs fn(ctx); a SIGBUS for an address in [lo, hi) raised meanwhile on this thread abandons fn
// and returns false. fn must own nothing that needs destroying (it is left by a long jump), and
// an exception from it passes through. SIGBUS anywhere else goes to the handler that was there
// before (by default: the process dies, as without this).
bool copy_guarded(const void* lo, const void* hi, void (*fn)(void*), void* ctx);

template <class F>
bool copy_guarded(const void* lo, const void* hi, F&& f) {
  using Fn = std::remove_reference_t<F>;
  return copy_guarded(
      lo, hi, [](void* c) { (*static_cast<Fn*>(c))(); }, &f);
}

// memcpy for data that will not be read again soon by this core: where the CPU has them,
// non-temporal stores that skip the read of each destination line (a fresh pool slot) and leave
// the cache to others. Call `end_streamed_copies` before another thread may read what was copied.
// Inline: loaders call it per brick, 256 bytes at N = 4.
inline void copy_streamed(void* dst, const void* src, size_t n) {
#if defined(__SSE2__)
  if ((reinterpret_cast<uintptr_t>(dst) & 15) == 0 && n % 64 == 0) {
    auto* d = static_cast<__m128i*>(dst);
    const auto* s = static_cast<const __m128i*>(src);
    for (size_t i = 0; i < n / 16; i += 4) {
      const __m128i a = _mm_loadu_si128(s + i), b = _mm_loadu_si128(s + i + 1), c = _mm_loadu_si128(s + i + 2),
                    e = _mm_loadu_si128(s + i + 3);
      _mm_stream_si128(d + i, a);
      _mm_stream_si128(d + i + 1, b);
      _mm_stream_si128(d + i + 2, c);
      _mm_stream_si128(d + i + 3, e);
    }
    return;
  }
#endif
  std::memcpy(dst, src, n);
}

inline void end_streamed_copies() {
#if defined(__SSE2__)
  _mm_sfence();  // non-temporal stores are not ordered by the lock that hands the job over
#endif
}

}  // namespace bt
