// SPDX-License-Identifier: Apache-2.0
#include "checksum.h"

#include <xxhash.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "errors.h"
#include "file_io.h"

#include <cstring>
#include <vector>

namespace bt {
uint64_t checksum64(const void* data, size_t n) { return XXH3_64bits(data, n); }

uint64_t checksum64_of(const File& f, uint64_t offset, uint64_t n) {
  std::unique_ptr<XXH3_state_t, decltype(&XXH3_freeState)> st(XXH3_createState(), XXH3_freeState);
  if (!st || XXH3_64bits_reset(st.get()) != XXH_OK) throw Error("out of memory for a checksum");
  constexpr uint64_t kPiece = uint64_t(4) << 20;
  thread_local std::vector<std::byte> buf;
  buf.resize(size_t(std::min(n, kPiece)));
  for (uint64_t done = 0; done < n;) {
    const size_t k = size_t(std::min(n - done, kPiece));
    f.pread_exact(buf.data(), k, offset + done);
    XXH3_64bits_update(st.get(), buf.data(), k);
    done += k;
  }
  return XXH3_64bits_digest(st.get());
}
}  // namespace bt

namespace bt {
uint64_t tree_header_checksum(const format::TreeFileHeader& h, const format::LevelEntry* levels, size_t n) {
  constexpr size_t head = offsetof(format::TreeFileHeader, table_checksum);
  std::vector<unsigned char> buf(head + n * sizeof(format::LevelEntry));
  std::memcpy(buf.data(), &h, head);
  if (n) std::memcpy(buf.data() + head, levels, n * sizeof(format::LevelEntry));
  return checksum64(buf.data(), buf.size());
}
}  // namespace bt
