// SPDX-License-Identifier: Apache-2.0
#pragma once
// Deterministic synthetic volumes for tests and benchmarks, any dims and type, generated plane by
// plane so that volumes larger than memory can be written.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "raw_volume.h"

namespace bt {

enum class SynthKind {
  Turbulence,  // dense: several octaves of smooth noise, every brick non-uniform
  Sparse,      // a few blobs and one uniform block in an exactly-zero background
};

std::optional<SynthKind> parse_synth_kind(const std::string& s);

// Normalised value in [0, 1] of the volume of kind k at voxel (x, y, z).
class SynthField {
 public:
  SynthField(SynthKind k, const Dims& dims, uint64_t seed);
  // Writes plane z (dims.x * dims.y values in [0, 1]) into out.
  void plane(int64_t z, float* out) const;

 private:
  SynthKind kind_;
  Dims dims_;
  struct Blob {
    double cx, cy, cz, r, peak;
  };
  std::vector<Blob> blobs_;
  double box_[6] = {};                            // uniform block [x0,x1) x [y0,y1) x [z0,z1)
  std::vector<std::vector<float>> ax_, ay_, az_;  // per-octave 1-D noise along each axis
};

// Writes a raw file plus its sidecar; the value in [0,1] is scaled to the type's range
// (uint8 0..255, uint16 0..65535, int16 -1000..3000 like CT, float32 0..1). An existing raw
// file is replaced only with force (core/output_guard.h).
void write_synth_raw(const std::string& raw_path, SynthKind k, const Dims& dims, DType t, uint64_t seed,
                     const std::function<void(uint64_t, uint64_t)>& progress = {}, bool force = false);

// The same volume in memory as values of type t, raw little-endian bytes.
std::vector<std::byte> synth_bytes(SynthKind k, const Dims& dims, DType t, uint64_t seed);

}  // namespace bt
