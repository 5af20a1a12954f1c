// SPDX-License-Identifier: Apache-2.0
#pragma once
// The formats module's entry points (core/module.h). C linkage for dlsym; C++ types across it,
// since the module is built with the tools, by the same compiler, against the same headers.
// Errors are bt::Error exceptions, as everywhere.
#include <memory>
#include <string>

#include "image.h"
#include "volume_reader.h"

extern "C" {
using bt_open_tiff_fn = void(const std::string& path, std::unique_ptr<bt::VolumeReader>& out);
using bt_open_hdf5_fn = void(const std::string& file, const std::string& dataset, std::unique_ptr<bt::VolumeReader>& out);
using bt_write_exr_fn = void(const std::string& path, const bt::Image& img);
using bt_read_image_fn = void(const std::string& path, bt::Image& out);  // any type OpenImageIO reads; linear
}
