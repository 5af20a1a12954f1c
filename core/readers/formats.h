// SPDX-License-Identifier: Apache-2.0
#pragma once
// The format parsers behind open_volume(); each reads only its header and says where the voxels
// are (FileLayout), or is a reader of its own where a library does the decoding (TIFF, HDF5).
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "volume_reader.h"

namespace bt::readers {

FileLayout nrrd_layout(const std::string& path);
FileLayout metaimage_layout(const std::string& path);
FileLayout nifti_layout(const std::string& path);
std::unique_ptr<VolumeReader> open_tiff(const std::string& path);  // a file or a folder of pages
std::unique_ptr<VolumeReader> open_hdf5(const std::string& file, const std::string& dataset);

// Helpers the text-header parsers share.
std::string trim(std::string_view s);
std::string lower(std::string_view s);
std::vector<double> numbers(const std::string& file, const std::string& field, const std::string& text, size_t n);
// The same, each a whole number in [lo, hi] (sizes, offsets), or bt::Error naming the field.
std::vector<int64_t> integers(const std::string& file, const std::string& field, const std::string& text, size_t n, int64_t lo,
                              int64_t hi);
// Header text for a message: at most 40 characters, control bytes shown as '?', in quotes.
std::string header_quote(std::string_view s);
std::string beside(const std::string& header, const std::string& name);  // a data file named relative to its header

}  // namespace bt::readers
