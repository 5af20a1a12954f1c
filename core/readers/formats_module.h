// SPDX-License-Identifier: Apache-2.0
#pragma once
// Inside the formats module (core/module.h): the readers that need OpenImageIO or HDF5.
#include "formats.h"

namespace bt::readers {
std::unique_ptr<VolumeReader> tiff_reader(const std::string& path);
std::unique_ptr<VolumeReader> hdf5_reader(const std::string& file, const std::string& dataset);
}  // namespace bt::readers
