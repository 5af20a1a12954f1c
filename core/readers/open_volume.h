// SPDX-License-Identifier: Apache-2.0
#pragma once
// The input formats bt-build, bt-render and bt-view take (library bt_readers).
#include <memory>
#include <string>

#include "volume_reader.h"

namespace bt {

struct ReaderHints {
  std::string sidecar;    // raw only: this JSON sidecar instead of INPUT.json
  std::string dataset;    // HDF5: the dataset's path when not given as FILE.h5:/path
  ReadProgress progress;  // compressed inputs: inflating to a temporary file
};

// Picks the reader from the input: NRRD (.nrrd, .nhdr), MetaImage (.mhd, .mha), NIfTI-1 (.nii,
// .nii.gz, .hdr), TIFF (.tif/.tiff, multi-page, or a folder of single-page TIFFs), HDF5 (.h5,
// .hdf5, FILE.h5:/path/to/dataset), else headerless raw (sidecar, else NAME_XxYxZ_TYPE.raw).
// Errors name the file and the problem in one line.
std::unique_ptr<VolumeReader> open_volume(const std::string& input, const ReaderHints& hints = {});

}  // namespace bt
