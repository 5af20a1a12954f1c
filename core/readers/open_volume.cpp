// SPDX-License-Identifier: Apache-2.0
// Picks a reader by the input's name (and checks its magic inside each parser).
#include <filesystem>

#include "errors.h"
#include "formats.h"
#include "open_volume.h"

namespace bt {

namespace {

bool has_suffix(const std::string& s, const char* e) {
  const std::string l = readers::lower(s);
  const std::string x(e);
  return l.size() >= x.size() && l.compare(l.size() - x.size(), x.size(), x) == 0;
}

}  // namespace

std::unique_ptr<VolumeReader> open_volume(const std::string& input, const ReaderHints& hints) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // FILE.h5:/path, unless a file of that exact name exists.
  for (const char* ext : {".h5:", ".hdf5:", ".he5:"}) {
    const size_t at = readers::lower(input).find(ext);
    if (at != std::string::npos && !fs::exists(input, ec)) {
      const std::string file = input.substr(0, at + std::string(ext).size() - 1);
      if (!fs::exists(file, ec)) fail(file, "no such file");
      return readers::open_hdf5(file, input.substr(at + std::string(ext).size()));
    }
  }
  if (!fs::exists(input, ec)) fail(input, "no such file");
  if (fs::is_directory(input, ec)) return readers::open_tiff(input);
  if (has_suffix(input, ".nrrd") || has_suffix(input, ".nhdr")) return open_layout(readers::nrrd_layout(input), hints.progress);
  if (has_suffix(input, ".mhd") || has_suffix(input, ".mha"))
    return open_layout(readers::metaimage_layout(input), hints.progress);
  if (has_suffix(input, ".nii") || has_suffix(input, ".nii.gz") || has_suffix(input, ".hdr"))
    return open_layout(readers::nifti_layout(input), hints.progress);
  if (has_suffix(input, ".tif") || has_suffix(input, ".tiff")) return readers::open_tiff(input);
  if (has_suffix(input, ".h5") || has_suffix(input, ".hdf5") || has_suffix(input, ".he5"))
    return readers::open_hdf5(input, hints.dataset);
  RawDesc d;
  d.path = input;
  const std::string sc = hints.sidecar.empty() ? sidecar_path_for(input) : hints.sidecar;
  if (!hints.sidecar.empty() || fs::exists(sc, ec)) {
    read_sidecar(sc, d);
    return open_raw(d, "raw with sidecar " + sc);
  }
  if (raw_desc_from_name(input, d)) return open_raw(d, "raw from the file name");
  fail(input, "dims and type unknown: not a known format (.nrrd .nhdr .mhd .mha .nii .nii.gz .tif .h5), no sidecar " + sc +
                  ", no NAME_XxYxZ_TYPE.raw file name; for raw give --dims X Y Z and --type T");
}

}  // namespace bt
