// SPDX-License-Identifier: Apache-2.0
// HDF5 through the HDF5 C library: a 3-D dataset named by its path in the file, stored z, y, x
// (C order, x fastest, as every array library writes a volume). Slabs are read as hyperslabs, so
// chunked and compressed datasets stream too. Optional dataset attributes "spacing" and
// "origin" (3 numbers, x y z) give the geometry. Debian's HDF5 is not built thread-safe: one
// lock serialises every call into it.
#include <sys/stat.h>

#include <hdf5.h>

#include <mutex>

#include "errors.h"
#include "formats_module.h"

namespace bt::readers {
namespace {

std::mutex& h5_lock() {
  static std::mutex m;
  return m;
}

// Closes an HDF5 handle with its own close function.
struct Handle {
  hid_t id = -1;
  herr_t (*close)(hid_t) = nullptr;
  Handle() = default;
  Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  Handle(Handle&& o) noexcept : id(o.id), close(o.close) { o.id = -1; }
  Handle& operator=(Handle&& o) noexcept {
    std::swap(id, o.id);
    std::swap(close, o.close);
    return *this;
  }
  ~Handle() {
    if (id >= 0 && close) close(id);
  }
};

SrcType h5_type(const std::string& where, hid_t t) {
  const H5T_class_t c = H5Tget_class(t);
  const size_t size = H5Tget_size(t);
  if (c == H5T_FLOAT) {
    if (size == 4) return SrcType::F32;
    if (size == 8) return SrcType::F64;
  } else if (c == H5T_INTEGER) {
    const bool sign = H5Tget_sign(t) == H5T_SGN_2;
    if (size == 1) return sign ? SrcType::I8 : SrcType::U8;
    if (size == 2) return sign ? SrcType::I16 : SrcType::U16;
    if (size == 4) return sign ? SrcType::I32 : SrcType::U32;
  }
  fail(where, "HDF5 element type of class " + std::to_string(int(c)) + " and " + std::to_string(size) +
                  " bytes is not supported (8/16/32-bit integers, float32, float64)");
}

hid_t native(SrcType t) {
  switch (t) {
    case SrcType::U8: return H5T_NATIVE_UINT8;
    case SrcType::I8: return H5T_NATIVE_INT8;
    case SrcType::U16: return H5T_NATIVE_UINT16;
    case SrcType::I16: return H5T_NATIVE_INT16;
    case SrcType::U32: return H5T_NATIVE_UINT32;
    case SrcType::I32: return H5T_NATIVE_INT32;
    case SrcType::F32: return H5T_NATIVE_FLOAT;
    case SrcType::F64: return H5T_NATIVE_DOUBLE;
  }
  return H5T_NATIVE_UINT8;
}

bool read_triple(hid_t ds, const char* name, std::array<double, 3>& out, const std::string& where) {
  if (H5Aexists(ds, name) <= 0) return false;
  Handle a(H5Aopen(ds, name, H5P_DEFAULT), H5Aclose);
  if (a.id < 0) fail(where, std::string("cannot open attribute '") + name + "'");
  Handle sp(H5Aget_space(a.id), H5Sclose);
  if (H5Sget_simple_extent_npoints(sp.id) != 3) fail(where, std::string("attribute '") + name + "' must hold 3 numbers (x y z)");
  if (H5Aread(a.id, H5T_NATIVE_DOUBLE, out.data()) < 0) fail(where, std::string("cannot read attribute '") + name + "'");
  return true;
}

class Hdf5Reader final : public VolumeReader {
 public:
  Hdf5Reader(const std::string& file, const std::string& dataset) : where_(file + ":" + dataset) {
    std::lock_guard lk(h5_lock());
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become our one-line messages, not HDF5's stack dumps
    desc_.path = file;
    struct stat st {};
    if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) fail(file, "is not a regular file");
    if (H5Fis_hdf5(file.c_str()) <= 0) fail(file, "not an HDF5 file");
    file_ = Handle(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (file_.id < 0) fail(file, "cannot open as HDF5");
    if (path_exists(dataset) <= 0) fail(where_, "no such dataset in the file");
    ds_ = Handle(H5Dopen2(file_.id, dataset.c_str(), H5P_DEFAULT), H5Dclose);
    if (ds_.id < 0) fail(where_, "not a dataset");
    Handle space(H5Dget_space(ds_.id), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.id);
    if (rank != 3) fail(where_, "dataset has " + std::to_string(rank) + " dimensions, not 3");
    hsize_t d[3];
    H5Sget_simple_extent_dims(space.id, d, nullptr);
    for (int a = 0; a < 3; ++a)
      if (d[a] < 1 || d[a] > (hsize_t(1) << 40))
        fail(where_, "dataset dims " + std::to_string(d[2]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[0]) +
                         ": every axis must hold 1 to 2^40 voxels");
    desc_.dims = {int64_t(d[2]), int64_t(d[1]), int64_t(d[0])};
    Handle t(H5Dget_type(ds_.id), H5Tclose);
    type_ = h5_type(where_, t.id);
    desc_.dtype = widened_type(type_);
    read_triple(ds_.id, "spacing", desc_.spacing, where_);
    read_triple(ds_.id, "origin", desc_.origin, where_);
    format_ = "HDF5 dataset " + dataset;
  }

  void read_rows(int64_t z, int64_t y0, int64_t y1, void* dst) const override {
    const size_t es = src_type_size(type_);
    const bool widen = dtype_size(desc_.dtype) != es;
    const size_t n = size_t((y1 - y0) * desc_.dims[0]);
    std::vector<unsigned char> tmp(widen ? n * es : 0);
    {
      std::lock_guard lk(h5_lock());
      Handle fs(H5Dget_space(ds_.id), H5Sclose);
      const hsize_t start[3] = {hsize_t(z), hsize_t(y0), 0};
      const hsize_t count[3] = {1, hsize_t(y1 - y0), hsize_t(desc_.dims[0])};
      Handle ms(H5Screate_simple(3, count, nullptr), H5Sclose);
      if (fs.id < 0 || ms.id < 0 || H5Sselect_hyperslab(fs.id, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
          H5Dread(ds_.id, native(type_), ms.id, fs.id, H5P_DEFAULT, widen ? tmp.data() : dst) < 0)
        fail(where_, "plane " + std::to_string(z) + " unreadable (truncated or corrupt file?)");
    }
    if (widen) widen_values(type_, tmp.data(), n, desc_.dtype, dst);
  }

  ~Hdf5Reader() override {
    std::lock_guard lk(h5_lock());
    ds_ = Handle();
    file_ = Handle();
  }

 private:
  // Every group on the way must exist, or H5Dopen2 fails without saying which part is missing.
  int path_exists(const std::string& path) const {
    std::string part;
    for (size_t i = 1; i <= path.size(); ++i) {
      if (i == path.size() || path[i] == '/') {
        part = path.substr(0, i);
        if (part.empty() || part == "/") continue;
        if (H5Lexists(file_.id, part.c_str(), H5P_DEFAULT) <= 0) return 0;
      }
    }
    return 1;
  }

  std::string where_;
  Handle file_, ds_;
  SrcType type_ = SrcType::U8;
};

}  // namespace

std::unique_ptr<VolumeReader> hdf5_reader(const std::string& file, const std::string& dataset) {
  {
    std::lock_guard lk(h5_lock());
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    if (H5Fis_hdf5(file.c_str()) <= 0) fail(file, "not an HDF5 file");
  }
  if (dataset.empty()) fail(file, "name the dataset: FILE.h5:/path/to/dataset");
  return std::make_unique<Hdf5Reader>(file, dataset.front() == '/' ? dataset : "/" + dataset);
}

}  // namespace bt::readers
