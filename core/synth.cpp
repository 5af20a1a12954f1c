// SPDX-License-Identifier: Apache-2.0
#include "synth.h"
#include "parallel.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>

#include "errors.h"
#include "file_io.h"
#include "interrupt.h"
#include "output_guard.h"
#include "raw_volume.h"

namespace bt {
namespace {

// SplitMix64: a tiny, well-known generator, so that volumes are identical on every platform.
struct Rng {
  uint64_t s;
  uint64_t next() {
    uint64_t z = (s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
};

// Smooth 1-D value noise of the given wavelength along an axis of length len.
std::vector<float> noise_axis(Rng& rng, int64_t len, double wavelength) {
  const int64_t knots = int64_t(std::ceil(double(len) / wavelength)) + 2;
  std::vector<double> k(static_cast<size_t>(knots));
  for (auto& v : k) v = rng.uniform() * 2 - 1;
  const double phase = rng.uniform() * wavelength;
  std::vector<float> out(static_cast<size_t>(len));
  for (int64_t i = 0; i < len; ++i) {
    const double u = (double(i) + phase) / wavelength;
    const int64_t j = int64_t(u);
    const double f = u - double(j), w = f * f * (3 - 2 * f);
    out[size_t(i)] = float(k[size_t(j)] * (1 - w) + k[size_t(j + 1)] * w);
  }
  return out;
}

constexpr int kOctaves = 5;

template <class T>
T scale_to(float u, DType t) {
  switch (t) {
    case DType::UInt8: return T(std::lround(u * 255.0f));
    case DType::UInt16: return T(std::lround(u * 65535.0f));
    case DType::Int16: return T(std::lround(-1000.0f + u * 4000.0f));
    default: return T(u);
  }
}

void plane_bytes(const SynthField& f, const Dims& dims, DType t, int64_t z, std::vector<float>& tmp, std::byte* out) {
  f.plane(z, tmp.data());
  const size_t n = size_t(dims[0] * dims[1]);
  auto emit = [&](auto tag) {
    using T = decltype(tag);
    T* o = reinterpret_cast<T*>(out);
    for (size_t i = 0; i < n; ++i) o[i] = scale_to<T>(tmp[i], t);
  };
  if (t == DType::Float64) {
    double* o = reinterpret_cast<double*>(out);
    for (size_t i = 0; i < n; ++i) o[i] = tmp[i];
  } else {
    dispatch_storable(t, emit);
  }
}

}  // namespace

std::optional<SynthKind> parse_synth_kind(const std::string& s) {
  if (s == "turbulence" || s == "dense") return SynthKind::Turbulence;
  if (s == "sparse") return SynthKind::Sparse;
  return std::nullopt;
}

SynthField::SynthField(SynthKind k, const Dims& dims, uint64_t seed) : kind_(k), dims_(dims) {
  Rng rng{seed * 0x2545f4914f6cdd1dull + 17};
  if (k == SynthKind::Turbulence) {
    for (int o = 0; o < kOctaves; ++o) {
      const double wl = 48.0 / double(1 << o) + 1.5;
      ax_.push_back(noise_axis(rng, dims[0], wl));
      ay_.push_back(noise_axis(rng, dims[1], wl * 1.13));
      az_.push_back(noise_axis(rng, dims[2], wl * 0.91));
    }
  } else {
    const double m = double(std::min({dims[0], dims[1], dims[2]}));
    for (int i = 0; i < 6; ++i) {
      Blob b;
      b.cx = rng.uniform() * double(dims[0]);
      b.cy = rng.uniform() * double(dims[1]);
      b.cz = rng.uniform() * double(dims[2]);
      b.r = (0.06 + 0.1 * rng.uniform()) * m + 1.0;
      b.peak = 0.5 + 0.5 * rng.uniform();
      blobs_.push_back(b);
    }
    // A block of one exact value: collapses at any threshold, exercises exact uniform cells.
    for (int a = 0; a < 3; ++a) {
      const double len = double(dims[a]);
      box_[2 * a] = std::floor(len * 0.6);
      box_[2 * a + 1] = std::floor(len * 0.85);
    }
  }
}

void SynthField::plane(int64_t z, float* out) const {
  const int64_t nx = dims_[0], ny = dims_[1];
  if (kind_ == SynthKind::Turbulence) {
    // Sum of separable octaves, |.| for the creased look of turbulence, mapped into [0, 1].
    for (int64_t y = 0; y < ny; ++y) {
      float* r = out + y * nx;
      std::fill(r, r + nx, 0.0f);
      for (int o = 0; o < kOctaves; ++o) {
        const float a = 1.0f / float(1 << o);
        const float yz = a * ay_[size_t(o)][size_t(y)] * az_[size_t(o)][size_t(z)];
        const float yz2 = a * 0.5f * (ay_[size_t(o)][size_t(y)] + az_[size_t(o)][size_t(z)]);
        const float* ax = ax_[size_t(o)].data();
        for (int64_t x = 0; x < nx; ++x) r[x] += std::fabs(ax[x] * yz + yz2 * ax[x] * ax[x] + 0.3f * yz2);
      }
      for (int64_t x = 0; x < nx; ++x) r[x] = std::min(1.0f, r[x] * 0.9f);
    }
    return;
  }
  std::fill(out, out + nx * ny, 0.0f);
  const double zc = double(z);
  for (const Blob& b : blobs_) {
    const double dz = zc - b.cz;
    if (std::fabs(dz) >= b.r) continue;
    const double ry = std::sqrt(b.r * b.r - dz * dz);
    const int64_t y0 = std::max<int64_t>(0, int64_t(std::floor(b.cy - ry))),
                  y1 = std::min<int64_t>(ny, int64_t(std::ceil(b.cy + ry)) + 1);
    for (int64_t y = y0; y < y1; ++y) {
      const double dy = double(y) - b.cy;
      const double rr = b.r * b.r - dz * dz - dy * dy;
      if (rr <= 0) continue;
      const double rx = std::sqrt(rr);
      const int64_t x0 = std::max<int64_t>(0, int64_t(std::floor(b.cx - rx))),
                    x1 = std::min<int64_t>(nx, int64_t(std::ceil(b.cx + rx)) + 1);
      for (int64_t x = x0; x < x1; ++x) {
        const double dx = double(x) - b.cx;
        const double d2 = (dx * dx + dy * dy + dz * dz) / (b.r * b.r);
        if (d2 >= 1) continue;
        // A shell with ripples: structure inside the blob, exactly zero outside it.
        const float v = float(b.peak * (1 - d2) * (0.75 + 0.25 * std::cos(18.0 * std::sqrt(d2))));
        out[y * nx + x] = std::max(out[y * nx + x], v);
      }
    }
  }
  if (zc >= box_[4] && zc < box_[5])
    for (int64_t y = int64_t(box_[2]); y < int64_t(box_[3]); ++y)
      for (int64_t x = int64_t(box_[0]); x < int64_t(box_[1]); ++x) out[y * nx + x] = 0.4f;
}

std::vector<std::byte> synth_bytes(SynthKind k, const Dims& dims, DType t, uint64_t seed) {
  SynthField f(k, dims, seed);
  const size_t plane = size_t(dims[0] * dims[1]) * dtype_size(t);
  std::vector<std::byte> out(plane * size_t(dims[2]));
  bt::parallel_for(int64_t(0), dims[2], [&](int64_t z) {
    std::vector<float> tmp(static_cast<size_t>(dims[0] * dims[1]));
    plane_bytes(f, dims, t, z, tmp, out.data() + size_t(z) * plane);
  });
  return out;
}

void write_synth_raw(const std::string& raw_path, SynthKind k, const Dims& dims, DType t, uint64_t seed,
                     const std::function<void(uint64_t, uint64_t)>& progress, bool force) {
  for (int a = 0; a < 3; ++a)
    if (dims[a] < 1) fail(raw_path, "dims must be positive");
  checked_volume_bytes(dims, dtype_size(t), raw_path);
  const std::string sidecar = sidecar_path_for(raw_path);
  OutputPlan plan;
  plan.write(raw_path, {OutputKind::Raw, force, {}});
  plan.write(sidecar, {OutputKind::Sidecar, force, {}});
  plan.check();
  SynthField f(k, dims, seed);
  const size_t plane = size_t(dims[0] * dims[1]) * dtype_size(t);
  TempOutput tmp(raw_path, {OutputKind::Raw, force, {}});
  File out = File::create(tmp.temp());
  // Batches of planes generated in parallel, written in order.
  const int64_t batch = std::max<int64_t>(1, int64_t((64u << 20) / std::max<size_t>(plane, 1)));
  std::vector<std::byte> buf;
  {
    for (int64_t z0 = 0; z0 < dims[2]; z0 += batch) {
      throw_if_interrupted();
      const int64_t z1 = std::min(dims[2], z0 + batch);
      buf.resize(plane * size_t(z1 - z0));
      bt::parallel_for(z0, z1, [&](int64_t z) {
        std::vector<float> tmp(static_cast<size_t>(dims[0] * dims[1]));
        plane_bytes(f, dims, t, z, tmp, buf.data() + size_t(z - z0) * plane);
      });
      out.write_all(buf.data(), buf.size());
      if (progress) progress(uint64_t(z1) * plane, uint64_t(dims[2]) * plane);
    }
    out.sync();
    out.close();
  }
  tmp.publish();
  RawDesc d;
  d.path = raw_path;
  d.dims = dims;
  d.dtype = t;
  write_sidecar(sidecar, d, force);
}

}  // namespace bt
