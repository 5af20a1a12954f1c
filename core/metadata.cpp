// SPDX-License-Identifier: Apache-2.0
#include "metadata.h"
#include "raw_volume.h"

#include <cmath>

#include <cinttypes>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "errors.h"
#include "json_fields.h"

namespace bt {
namespace {
using json = nlohmann::ordered_json;

std::string hex64(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

uint64_t parse_hex64(const std::string& s, const std::string& path) {
  if (s.size() != 16) fail(path, "checksum '" + s + "' is not 16 hex digits");
  uint64_t v = 0;
  for (char c : s) {
    int d = (c >= '0' && c <= '9') ? c - '0' : (c >= 'a' && c <= 'f') ? c - 'a' + 10 : -1;
    if (d < 0) fail(path, "checksum '" + s + "' is not hexadecimal");
    v = v * 16 + uint64_t(d);
  }
  return v;
}

// Field access that names the file and the key on any mismatch.
template <class T>
T get(const json& j, const char* key, const std::string& path) {
  auto it = j.find(key);
  if (it == j.end()) fail(path, std::string("missing field '") + key + "'");
  if (!JsonShape<T>::ok(*it)) fail(path, std::string("field '") + key + "' has the wrong type or is out of range");
  try {
    return it->get<T>();
  } catch (const json::exception&) {
    fail(path, std::string("field '") + key + "' has the wrong type");
  }
}

json parse(const std::string& text, const std::string& path) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse errors, and numbers beyond a double (1e9999)
    fail(path, std::string("not valid JSON (") + e.what() + ")");
  }
}

void check_format(const json& j, const char* format, const std::string& path) {
  if (!j.is_object()) fail(path, "not a JSON object");
  auto f = get<std::string>(j, "format", path);
  if (f != format) fail(path, "format is " + quote_for_message(f) + ", expected '" + format + "'");
  auto v = get<uint32_t>(j, "version", path);
  if (v != format::kVersion)
    fail(path,
         "format version " + std::to_string(v) + " is not supported (this build reads " + std::to_string(format::kVersion) + ")");
}

DType dtype_field(const json& j, const char* key, const std::string& path) {
  auto s = get<std::string>(j, key, path);
  auto t = parse_dtype(s);
  if (!t) fail(path, std::string("field '") + key + "': unknown type " + quote_for_message(s));
  return *t;
}
}  // namespace

std::string forest_meta_to_json(const ForestMeta& m) {
  json j;
  j["format"] = kForestFormat;
  j["version"] = format::kVersion;
  j["dims"] = m.dims;
  j["dtype"] = dtype_name(m.dtype);
  j["source_dtype"] = dtype_name(m.source_dtype);
  j["brick_size"] = m.brick_size;
  j["depth"] = m.depth;
  j["tree_size"] = m.tree_size;
  j["tree_grid"] = m.tree_grid;
  j["spacing"] = m.spacing;
  j["origin"] = m.origin;
  j["value_range"] = {m.value_min, m.value_max};
  j["threshold"] = m.threshold;
  j["num_trees"] = m.num_trees();
  j["num_value_bricks"] = m.num_value_bricks;
  j["num_index_bricks"] = m.num_index_bricks;
  j["tree_bytes"] = m.tree_bytes;
  j["tree_files"] = "tree_NNNNNN.json / tree_NNNNNN.bin, NNNNNN = x + gx*(y + gy*z) over tree_grid";
  j["histogram"] = {{"range", {m.histogram.lo, m.histogram.hi}}, {"counts", m.histogram.counts}};
  return j.dump(1) + "\n";
}

ForestMeta forest_meta_from_json(const std::string& text, const std::string& path) {
  json j = parse(text, path);
  check_format(j, kForestFormat, path);
  ForestMeta m;
  m.dims = get<Dims>(j, "dims", path);
  m.dtype = dtype_field(j, "dtype", path);
  m.source_dtype = dtype_field(j, "source_dtype", path);
  m.brick_size = get<uint32_t>(j, "brick_size", path);
  m.depth = get<uint32_t>(j, "depth", path);
  m.tree_size = get<int64_t>(j, "tree_size", path);
  m.tree_grid = get<Dims>(j, "tree_grid", path);
  m.spacing = get<std::array<double, 3>>(j, "spacing", path);
  m.origin = get<std::array<double, 3>>(j, "origin", path);
  auto vr = get<std::array<double, 2>>(j, "value_range", path);
  m.value_min = vr[0];
  m.value_max = vr[1];
  m.threshold = get<double>(j, "threshold", path);
  m.num_value_bricks = get<uint64_t>(j, "num_value_bricks", path);
  m.num_index_bricks = get<uint64_t>(j, "num_index_bricks", path);
  m.tree_bytes = get<uint64_t>(j, "tree_bytes", path);
  const auto h = j.find("histogram");
  if (h == j.end() || !h->is_object()) fail(path, "missing field 'histogram' (an object with range and counts)");
  auto r = get<std::array<double, 2>>(*h, "range", path);
  m.histogram.lo = r[0];
  m.histogram.hi = r[1];
  m.histogram.counts = get<std::vector<uint64_t>>(*h, "counts", path);

  // Structural checks: everything derived must agree with what it is derived from.
  for (int a = 0; a < 3; ++a)
    if (m.dims[a] < 1) fail(path, "dims must be positive");
  checked_volume_bytes(m.dims, 8, path);  // any later product of dims and a type size fits
  if (!dtype_storable(m.dtype)) fail(path, "dtype float64 cannot be stored in a forest");
  if (m.brick_size != 2 && m.brick_size != 4 && m.brick_size != 8 && m.brick_size != 16)
    fail(path, "brick_size " + std::to_string(m.brick_size) + " is not one of 2, 4, 8, 16");
  if (m.depth < 1 || m.depth > format::kMaxDepth) fail(path, "depth " + std::to_string(m.depth) + " out of range");
  int64_t s = 1;
  for (uint32_t i = 0; i < m.depth; ++i) {
    s *= m.brick_size;
    if (s > (int64_t(1) << 40)) fail(path, "tree_size overflows");
  }
  if (s != m.tree_size) fail(path, "tree_size " + std::to_string(m.tree_size) + " != brick_size^depth");
  for (int a = 0; a < 3; ++a)
    if (m.tree_grid[a] != (m.dims[a] + s - 1) / s) fail(path, "tree_grid does not match dims / tree_size");
  if (int64_t(m.tree_grid[0]) * m.tree_grid[1] * m.tree_grid[2] > (int64_t(1) << 30)) fail(path, "too many trees");
  if (get<int64_t>(j, "num_trees", path) != m.num_trees()) fail(path, "num_trees does not match tree_grid");
  // The builder's other promises, checked here so that --validate and every reader agree.
  check_spacing_origin(m.spacing, m.origin, path);
  if (!(std::isfinite(m.value_min) && std::isfinite(m.value_max) && m.value_min <= m.value_max))
    fail(path, "value_range must be two finite numbers, the first not above the second");
  if (!(std::isfinite(m.threshold) && m.threshold >= 0)) fail(path, "threshold must be a finite number >= 0");
  if (m.num_value_bricks < uint64_t(m.num_trees())) fail(path, "num_value_bricks is less than one per tree");
  if (m.histogram.lo != m.value_min || m.histogram.hi != m.value_max) fail(path, "histogram range differs from value_range");
  if (m.histogram.counts.size() != 256) fail(path, "histogram must have 256 counts");
  unsigned __int128 sum = 0;
  for (uint64_t c : m.histogram.counts) sum += c;
  if (sum != (unsigned __int128)(uint64_t(m.dims[0]) * uint64_t(m.dims[1])) * uint64_t(m.dims[2]))
    fail(path, "histogram counts do not add up to the volume's voxels");
  return m;
}

std::string tree_info_to_json(const TreeInfo& t, const ForestMeta& m) {
  json j;
  j["format"] = kTreeFormat;
  j["version"] = format::kVersion;
  j["id"] = t.id;
  j["coord"] = t.coord;
  j["origin"] = t.origin;
  j["extent"] = t.extent;
  j["brick_size"] = m.brick_size;
  j["depth"] = m.depth;
  j["dtype"] = dtype_name(m.dtype);
  j["value_range"] = {t.value_min, t.value_max};
  j["data"] = t.bin_path.substr(t.bin_path.find_last_of('/') + 1);
  j["file_bytes"] = t.file_bytes;
  j["num_value_bricks"] = t.num_value_bricks;
  j["num_index_bricks"] = t.num_index_bricks;
  json levels = json::array();
  for (size_t l = 0; l < t.levels.size(); ++l) {
    const auto& e = t.levels[l];
    levels.push_back({{"level", l},
                      {"offset", e.offset},
                      {"bytes", e.bytes},
                      {"first_value_brick", e.first_value_brick},
                      {"value_bricks", e.num_value_bricks},
                      {"first_index_brick", e.first_index_brick},
                      {"index_bricks", e.num_index_bricks},
                      {"xxh3", hex64(e.checksum)}});
  }
  j["levels"] = levels;
  return j.dump(1) + "\n";
}

TreeInfo tree_info_from_json(const std::string& text, const std::string& path) {
  json j = parse(text, path);
  check_format(j, kTreeFormat, path);
  TreeInfo t;
  t.id = get<int>(j, "id", path);
  t.coord = get<Dims>(j, "coord", path);
  t.origin = get<Dims>(j, "origin", path);
  t.extent = get<Dims>(j, "extent", path);
  auto vr = get<std::array<double, 2>>(j, "value_range", path);
  t.value_min = vr[0];
  t.value_max = vr[1];
  t.bin_path = get<std::string>(j, "data", path);
  t.file_bytes = get<uint64_t>(j, "file_bytes", path);
  t.num_value_bricks = get<uint64_t>(j, "num_value_bricks", path);
  t.num_index_bricks = get<uint64_t>(j, "num_index_bricks", path);
  auto levels = j.find("levels");
  if (levels == j.end() || !levels->is_array()) fail(path, "missing field 'levels'");
  for (const auto& lj : *levels) {
    format::LevelEntry e{};
    e.offset = get<uint64_t>(lj, "offset", path);
    e.bytes = get<uint64_t>(lj, "bytes", path);
    e.first_value_brick = get<uint32_t>(lj, "first_value_brick", path);
    e.num_value_bricks = get<uint32_t>(lj, "value_bricks", path);
    e.first_index_brick = get<uint32_t>(lj, "first_index_brick", path);
    e.num_index_bricks = get<uint32_t>(lj, "index_bricks", path);
    e.checksum = parse_hex64(get<std::string>(lj, "xxh3", path), path);
    t.levels.push_back(e);
  }
  return t;
}

}  // namespace bt
