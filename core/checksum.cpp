#include "checksum.h"

#include <xxhash.h>

#include <cstring>
#include <vector>

namespace bt {
uint64_t checksum64(const void* data, size_t n) { return XXH3_64bits(data, n); }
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
