#include "raw_volume.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "errors.h"

namespace bt {

std::string sidecar_path_for(const std::string& raw_path) {
  auto slash = raw_path.find_last_of('/');
  auto dot = raw_path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return raw_path + ".json";
  return raw_path.substr(0, dot) + ".json";
}

void read_sidecar(const std::string& path, RawDesc& d) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_text_file(path));
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("not valid JSON (") + e.what() + ")");
  }
  try {
    auto dims = j.at("dims").get<std::vector<int64_t>>();
    if (dims.size() != 3) fail(path, "'dims' must have 3 entries");
    d.dims = {dims[0], dims[1], dims[2]};
    std::string t = j.at("dtype").get<std::string>();
    auto dt = parse_dtype(t);
    if (!dt) fail(path, "unknown dtype '" + t + "' (uint8, uint16, int16, float32, float64)");
    d.dtype = *dt;
    if (j.contains("spacing")) d.spacing = j["spacing"].get<std::array<double, 3>>();
    if (j.contains("origin")) d.origin = j["origin"].get<std::array<double, 3>>();
    if (j.contains("byte_order")) {
      std::string bo = j["byte_order"].get<std::string>();
      if (bo != "little" && bo != "big") fail(path, "byte_order must be 'little' or 'big'");
      d.big_endian = bo == "big";
    }
    if (j.contains("header_bytes")) d.header_bytes = j["header_bytes"].get<uint64_t>();
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("bad sidecar field (") + e.what() + ")");
  }
}

void write_sidecar(const std::string& path, const RawDesc& d) {
  nlohmann::ordered_json j;
  j["dims"] = d.dims;
  j["dtype"] = dtype_name(d.dtype);
  j["spacing"] = d.spacing;
  j["origin"] = d.origin;
  j["byte_order"] = d.big_endian ? "big" : "little";
  j["layout"] = "x fastest, then y, then z, no header";
  j["bytes"] = d.bytes();
  write_text_file_atomic(path, j.dump(1) + "\n");
}

RawVolume::RawVolume(const RawDesc& d) : d_(d) {
  for (int a = 0; a < 3; ++a)
    if (d.dims[a] < 1) fail(d.path, "dims must be positive");
  f_ = File::open_read(d.path);
  const uint64_t have = f_.size();
  const uint64_t need = d.header_bytes + d.bytes();
  if (have != need)
    fail(d.path, "size " + std::to_string(have) + " bytes does not match dims " + std::to_string(d.dims[0]) + "x" +
                     std::to_string(d.dims[1]) + "x" + std::to_string(d.dims[2]) + " " +
                     std::string(dtype_name(d.dtype)) + " (" + std::to_string(need) + " bytes)");
}

void RawVolume::read_rows(int64_t z, int64_t y0, int64_t y1, void* dst) const {
  const size_t es = dtype_size(d_.dtype);
  const uint64_t row = uint64_t(d_.dims[0]) * es;
  const uint64_t off = d_.header_bytes + (uint64_t(z) * uint64_t(d_.dims[1]) + uint64_t(y0)) * row;
  const size_t n = size_t(uint64_t(y1 - y0) * row);
  f_.pread_exact(dst, n, off);
  if (d_.big_endian && es > 1) {
    auto* b = static_cast<unsigned char*>(dst);
    for (size_t i = 0; i < n; i += es) std::reverse(b + i, b + i + es);
  }
}

}  // namespace bt
