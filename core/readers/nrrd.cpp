// SPDX-License-Identifier: Apache-2.0
// NRRD (teem's format, https://teem.sourceforge.net/nrrd/format.html): a text header of
// "field: value" lines ended by a blank line, then the data (attached .nrrd) or a "data file"
// field naming it (detached .nhdr). Encodings raw and gzip; others are refused by name.
#include <cmath>
#include <map>

#include "errors.h"
#include "file_io.h"
#include "formats.h"

namespace bt::readers {
namespace {

SrcType nrrd_type(const std::string& path, const std::string& t) {
  // Grouped by type, one type a line.
  // clang-format off
  static const std::map<std::string, SrcType> types = {
      {"signed char", SrcType::I8}, {"int8", SrcType::I8}, {"int8_t", SrcType::I8},
      {"uchar", SrcType::U8}, {"unsigned char", SrcType::U8}, {"uint8", SrcType::U8}, {"uint8_t", SrcType::U8},
      {"short", SrcType::I16}, {"short int", SrcType::I16}, {"signed short", SrcType::I16},
      {"signed short int", SrcType::I16}, {"int16", SrcType::I16}, {"int16_t", SrcType::I16},
      {"ushort", SrcType::U16}, {"unsigned short", SrcType::U16}, {"unsigned short int", SrcType::U16},
      {"uint16", SrcType::U16}, {"uint16_t", SrcType::U16},
      {"int", SrcType::I32}, {"signed int", SrcType::I32}, {"int32", SrcType::I32}, {"int32_t", SrcType::I32},
      {"uint", SrcType::U32}, {"unsigned int", SrcType::U32}, {"uint32", SrcType::U32}, {"uint32_t", SrcType::U32},
      {"float", SrcType::F32}, {"double", SrcType::F64}};
  // clang-format on
  auto it = types.find(lower(t));
  if (it == types.end())
    fail(path, "NRRD type " + header_quote(t) + " is not supported (8-, 16-, 32-bit integers, float, double)");
  return it->second;
}

// "(1,0,0) (0,2,0) none (0,0,3)" -> the vectors' lengths, "none" axes skipped.
std::vector<double> direction_lengths(const std::string& path, const std::string& v) {
  std::vector<double> out;
  size_t i = 0;
  while ((i = v.find_first_of("(n", i)) != std::string::npos) {
    if (v[i] == 'n') {
      i += 4;
      continue;
    }
    const size_t j = v.find(')', i);
    if (j == std::string::npos) fail(path, "NRRD 'space directions' has an unclosed '('");
    std::string inner = v.substr(i + 1, j - i - 1);
    for (char& c : inner)
      if (c == ',') c = ' ';
    const auto xs = numbers(path, "space directions", inner, 0);
    double len2 = 0;
    for (double x : xs) len2 += x * x;
    out.push_back(std::sqrt(len2));
    i = j + 1;
  }
  return out;
}

}  // namespace

FileLayout nrrd_layout(const std::string& path) {
  const File f = File::open_read(path);
  const uint64_t size = f.size();
  std::string head(size_t(std::min<uint64_t>(size, 1 << 20)), '\0');
  if (!head.empty()) f.pread_exact(head.data(), head.size(), 0);
  if (head.rfind("NRRD000", 0) != 0) fail(path, "not a NRRD file (no NRRD000x magic line)");

  std::map<std::string, std::string> field;
  size_t pos = head.find('\n');
  if (pos == std::string::npos) fail(path, "NRRD header ends after its magic line (truncated file?)");
  ++pos;
  bool ended = false;  // a blank line seen: pos is the first data byte
  while (pos < head.size()) {
    const size_t nl = head.find('\n', pos);
    std::string line = head.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    pos = nl == std::string::npos ? head.size() : nl + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) {
      ended = true;
      break;
    }
    if (line[0] == '#' || line.find(":=") != std::string::npos) continue;  // comments, key/value pairs
    const size_t colon = line.find(": ");
    if (colon == std::string::npos) fail(path, "NRRD header line '" + line + "' is not 'field: value'");
    field[lower(trim(line.substr(0, colon)))] = trim(line.substr(colon + 2));
  }
  auto get = [&](const std::string& k) -> const std::string* {
    auto it = field.find(k);
    return it == field.end() ? nullptr : &it->second;
  };
  FileLayout l;
  l.input = path;
  const std::string* type = get("type");
  const std::string* dim = get("dimension");
  const std::string* sizes = get("sizes");
  const std::string* enc = get("encoding");
  if (!type || !dim || !sizes || !enc) fail(path, "NRRD header lacks one of type, dimension, sizes, encoding");
  l.type = nrrd_type(path, *type);
  const int n = int(integers(path, "dimension", *dim, 1, 1, 16)[0]);
  const auto sz = integers(path, "sizes", *sizes, size_t(n), 1, int64_t(1) << 40);
  // A leading axis of size 1 (a scalar "channel") is allowed; anything else must be 3-D.
  size_t first = 0;
  if (n == 4 && sz[0] == 1) first = 1;
  else if (n != 3) fail(path, "NRRD dimension " + header_quote(*dim) + " is not 3 (a scalar volume)");
  for (int a = 0; a < 3; ++a) l.dims[a] = sz[first + size_t(a)];

  if (const auto* s = get("spacings")) {
    const auto sp = numbers(path, "spacings", *s, size_t(n));
    for (int a = 0; a < 3; ++a) l.spacing[a] = std::isfinite(sp[first + size_t(a)]) ? sp[first + size_t(a)] : 1.0;
  } else if (const auto* d = get("space directions")) {
    const auto len = direction_lengths(path, *d);
    if (len.size() != 3) fail(path, "NRRD 'space directions' must give 3 spatial axes");
    for (int a = 0; a < 3; ++a) l.spacing[a] = len[size_t(a)];
  }
  if (const auto* o = get("space origin")) {
    std::string v = *o;
    for (char& c : v)
      if (c == '(' || c == ')' || c == ',') c = ' ';
    const auto og = numbers(path, "space origin", v, 3);
    for (int a = 0; a < 3; ++a) l.origin[a] = og[size_t(a)];
  }

  const std::string e = lower(*enc);
  if (e == "gzip" || e == "gz") l.compressed = true;
  else if (e != "raw") fail(path, "NRRD encoding " + header_quote(*enc) + " is not supported (raw, gzip)");
  if (src_type_size(l.type) > 1) {
    const std::string* endian = get("endian");
    if (!endian) fail(path, "NRRD header lacks 'endian' for a multi-byte type");
    const std::string en = lower(*endian);
    if (en != "little" && en != "big") fail(path, "NRRD endian " + header_quote(*endian) + " is not little or big");
    l.big_endian = en == "big";
  }
  int64_t byte_skip = 0;
  if (const auto* b = get("byte skip")) byte_skip = integers(path, "byte skip", *b, 1, -1, int64_t(1) << 53)[0];
  if (const auto* ls = get("line skip"); ls && numbers(path, "line skip", *ls, 1)[0] != 0)
    fail(path, "NRRD 'line skip' is not supported");
  if (byte_skip < -1) fail(path, "NRRD byte skip " + std::to_string(byte_skip) + " is invalid");
  if (byte_skip == -1 && l.compressed) fail(path, "NRRD byte skip -1 is not allowed with gzip encoding");

  const std::string* data = get("data file");
  if (!data) data = get("datafile");
  if (data) {
    if (data->find('%') != std::string::npos || data->rfind("LIST", 0) == 0)
      fail(path, "NRRD data split over several files is not supported");
    l.data_path = beside(path, *data);
    l.format = std::string("NRRD, detached, ") + (l.compressed ? "gzip" : "raw");
    if (l.compressed) l.offset = uint64_t(byte_skip);
    else if (byte_skip == -1) l.from_end = true;
    else l.offset = uint64_t(byte_skip);
  } else {
    if (!ended) fail(path, "NRRD header has no blank line before the data (truncated file?)");
    l.data_path = path;
    l.format = std::string("NRRD, ") + (l.compressed ? "gzip" : "raw");
    if (l.compressed) {
      l.stream_offset = pos;
      l.offset = uint64_t(byte_skip);
    } else if (byte_skip == -1) {
      l.from_end = true;
    } else {
      l.offset = pos + uint64_t(byte_skip);
    }
  }
  return l;
}

}  // namespace bt::readers
