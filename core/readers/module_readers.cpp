// SPDX-License-Identifier: Apache-2.0
// TIFF and HDF5 volumes are read by the formats module (core/module.h), loaded on first use.
#include "formats.h"
#include "module.h"
#include "module_api.h"

namespace bt::readers {

std::unique_ptr<VolumeReader> open_tiff(const std::string& path) {
  std::unique_ptr<VolumeReader> r;
  reinterpret_cast<bt_open_tiff_fn*>(module_symbol("bt_open_tiff", path))(path, r);
  return r;
}

std::unique_ptr<VolumeReader> open_hdf5(const std::string& file, const std::string& dataset) {
  std::unique_ptr<VolumeReader> r;
  reinterpret_cast<bt_open_hdf5_fn*>(module_symbol("bt_open_hdf5", file))(file, dataset, r);
  return r;
}

}  // namespace bt::readers
