// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <cstddef>
#include <cstdint>

#include "format.h"

namespace bt {
// XXH3-64 (libxxhash): fast enough to verify every level block on every load.
uint64_t checksum64(const void* data, size_t n);
// Covers the header up to its checksum field and the level table that follows it.
uint64_t tree_header_checksum(const format::TreeFileHeader& h, const format::LevelEntry* levels, size_t n);
class File;
// checksum64 of n bytes of f from offset, read in pieces (a level block may be larger than RAM).
uint64_t checksum64_of(const File& f, uint64_t offset, uint64_t n);
}  // namespace bt
