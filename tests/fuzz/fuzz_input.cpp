// SPDX-License-Identifier: Apache-2.0
// libFuzzer targets, one per reader of outside input (BT_FUZZ_TARGET picks which): the input is
// written to a file of the reader's kind and read as a tool would read it. A reader may refuse
// it (bt::Error) but must not crash, hang, leak or allocate without bound.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "errors.h"
#include "image.h"
#include "metadata.h"
#include "open_volume.h"
#include "raw_volume.h"
#include "scene.h"

namespace {

// One file per process, rewritten for every input: named so that the reader picks its format.
const std::string& scratch(const char* ext) {
  static const std::string path = [&] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir && *dir ? dir : "/tmp") + "/bt-fuzz-" + std::to_string(::getpid()) + ext;
  }();
  return path;
}

void put(const std::string& path, const uint8_t* data, size_t n) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (n && std::fwrite(data, 1, n, f) != n) std::abort();
  std::fclose(f);
}

// Reads a volume the way the builder does, a plane at a time, when it is small enough to.
void read_volume(const std::string& path) {
  const auto r = bt::open_volume(path);
  const bt::RawDesc& d = r->desc();
  if (d.bytes() > (uint64_t(16) << 20)) return;
  std::vector<unsigned char> plane(size_t(d.dims[0] * d.dims[1]) * bt::dtype_size(d.dtype));
  for (int64_t z = 0; z < d.dims[2]; ++z) r->read_rows(z, 0, d.dims[1], plane.data());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
#if BT_FUZZ_TARGET == 1  // sidecar JSON
    const std::string& p = scratch(".json");
    put(p, data, size);
    bt::RawDesc d;
    bt::read_sidecar(p, d);
#elif BT_FUZZ_TARGET == 2   // NRRD (attached data)
    const std::string& p = scratch(".nrrd");
    put(p, data, size);
    read_volume(p);
#elif BT_FUZZ_TARGET == 3   // MetaImage (.mha: header and data in one file)
    const std::string& p = scratch(".mha");
    put(p, data, size);
    read_volume(p);
#elif BT_FUZZ_TARGET == 4   // NIfTI-1
    const std::string& p = scratch(".nii");
    put(p, data, size);
    read_volume(p);
#elif BT_FUZZ_TARGET == 5   // TIFF (OpenImageIO, in the formats module)
    const std::string& p = scratch(".tif");
    put(p, data, size);
    read_volume(p);
#elif BT_FUZZ_TARGET == 6   // HDF5 (the HDF5 library, in the formats module)
    const std::string& p = scratch(".h5");
    put(p, data, size);
    bt::ReaderHints h;
    h.dataset = "/data";
    (void)bt::open_volume(p, h);
#elif BT_FUZZ_TARGET == 7   // scene JSON
    (void)bt::scene_from_json(text, "scene.json");
#elif BT_FUZZ_TARGET == 8   // transfer function JSON (ours or a ParaView preset)
    const std::string& p = scratch(".json");
    put(p, data, size);
    (void)bt::load_transfer_function(p);
#elif BT_FUZZ_TARGET == 9   // PNG (libpng)
    const std::string& p = scratch(".png");
    put(p, data, size);
    (void)bt::read_image(p);
#elif BT_FUZZ_TARGET == 10  // EXR (OpenImageIO)
    const std::string& p = scratch(".exr");
    put(p, data, size);
    (void)bt::read_image(p);
#elif BT_FUZZ_TARGET == 11  // forest and tree metadata JSON
    (void)bt::forest_meta_from_json(text, "forest.json");
    (void)bt::tree_info_from_json(text, "tree_000000.json");
#else
#error "BT_FUZZ_TARGET names no target"
#endif
  } catch (const bt::Error&) {
    // Refused with a message: what a reader should do with bad input.
  }
  return 0;
}
