// SPDX-License-Identifier: Apache-2.0
#include "raw_volume.h"

#include <regex>

#include <algorithm>
#include <climits>
#include <nlohmann/json.hpp>

#include "errors.h"
#include "json_fields.h"
#include "output_guard.h"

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
  // Integers where integers belong: 2.5 or 1e30 as a dim is refused, not truncated.
  for (const char* k : {"dims", "header_bytes"})
    if (j.is_object() && j.contains(k) &&
        !(std::string(k) == "dims" ? JsonShape<std::vector<int64_t>>::ok(j[k]) : JsonShape<uint64_t>::ok(j[k])))
      fail(path, std::string("'") + k + "' must hold whole numbers in range");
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

uint64_t checked_volume_bytes(const Dims& dims, size_t elem, const std::string& where) {
  unsigned __int128 n = elem;
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 1)
      fail(where, "dims " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + " x " + std::to_string(dims[2]) +
                      " must all be at least 1");
    n *= uint64_t(dims[a]);
    if (n > uint64_t(INT64_MAX))
      fail(where, "dims " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + " x " + std::to_string(dims[2]) + " of " +
                      std::to_string(elem) + "-byte values are more than 2^63 bytes");
  }
  return uint64_t(n);
}

void write_sidecar(const std::string& path, const RawDesc& d, bool force) {
  nlohmann::ordered_json j;
  j["dims"] = d.dims;
  j["dtype"] = dtype_name(d.dtype);
  j["spacing"] = d.spacing;
  j["origin"] = d.origin;
  j["byte_order"] = d.big_endian ? "big" : "little";
  j["layout"] = "x fastest, then y, then z, no header";
  j["bytes"] = d.bytes();
  write_text_output(path, j.dump(1) + "\n", {OutputKind::Sidecar, force, {}});
}

bool raw_desc_from_name(const std::string& raw_path, RawDesc& d) {
  static const std::regex pattern(R"(_(\d+)x(\d+)x(\d+)_([a-z0-9]+)\.raw$)", std::regex::icase);
  const std::string name = std::filesystem::path(raw_path).filename().string();
  std::smatch m;
  if (!std::regex_search(name, m, pattern)) return false;
  std::string type = m[4].str();
  for (char& c : type) c = char(std::tolower(static_cast<unsigned char>(c)));
  const auto t = parse_dtype(type);
  if (!t) return false;
  Dims dims{};
  for (int a = 0; a < 3; ++a) {
    const std::string v = m[size_t(a) + 1].str();
    if (v.size() > 9) return false;  // a dimension above 10^9: not this convention
    dims[a] = std::stoll(v);
    if (dims[a] <= 0) return false;
  }
  d.dims = dims;
  d.dtype = *t;
  return true;
}

RawDesc describe_raw(const std::string& raw_path) {
  RawDesc d;
  d.path = raw_path;
  const std::string sc = sidecar_path_for(raw_path);
  if (std::filesystem::exists(sc)) read_sidecar(sc, d);
  else if (!raw_desc_from_name(raw_path, d))
    fail(raw_path, "dims and type unknown: no sidecar " + sc + " and no NAME_XxYxZ_TYPE.raw file name");
  return d;
}

}  // namespace bt
