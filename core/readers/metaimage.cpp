// SPDX-License-Identifier: Apache-2.0
// MetaImage (ITK's MetaIO, https://itk.org/Wiki/ITK/MetaIO/Documentation): "Key = Value" lines
// ending with ElementDataFile, which is LOCAL (.mha: the data follows that line) or a file
// name (.mhd + .raw). CompressedData = True is one zlib stream.
#include <map>

#include "errors.h"
#include "file_io.h"
#include "formats.h"

namespace bt::readers {
namespace {

SrcType met_type(const std::string& path, const std::string& t) {
  static const std::map<std::string, SrcType> types = {
      {"MET_UCHAR", SrcType::U8}, {"MET_CHAR", SrcType::I8}, {"MET_USHORT", SrcType::U16}, {"MET_SHORT", SrcType::I16},
      {"MET_UINT", SrcType::U32}, {"MET_INT", SrcType::I32}, {"MET_FLOAT", SrcType::F32},  {"MET_DOUBLE", SrcType::F64}};
  auto it = types.find(t);
  if (it == types.end()) fail(path, "MetaImage ElementType " + header_quote(t) + " is not supported (MET_UCHAR ... MET_DOUBLE)");
  return it->second;
}

bool truth(const std::string& v) {
  const std::string l = lower(v);
  return l == "true" || l == "1" || l == "yes";
}

}  // namespace

FileLayout metaimage_layout(const std::string& path) {
  const File f = File::open_read(path);
  const uint64_t size = f.size();
  std::string head(size_t(std::min<uint64_t>(size, 1 << 20)), '\0');
  if (!head.empty()) f.pread_exact(head.data(), head.size(), 0);
  std::map<std::string, std::string> key;
  size_t pos = 0;
  bool have_data_line = false;
  while (pos < head.size()) {
    const size_t nl = head.find('\n', pos);
    std::string line = head.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    pos = nl == std::string::npos ? head.size() : nl + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty()) continue;
    const size_t eq = line.find('=');
    if (eq == std::string::npos) fail(path, "MetaImage header line '" + line.substr(0, 60) + "' is not 'Key = Value'");
    const std::string k = trim(line.substr(0, eq));
    key[k] = trim(line.substr(eq + 1));
    if (k == "ElementDataFile") {
      have_data_line = true;
      break;
    }
  }
  if (key.empty() || !key.count("NDims")) fail(path, "not a MetaImage header (no NDims)");
  if (!have_data_line) fail(path, "MetaImage header has no ElementDataFile line (truncated file?)");
  auto need = [&](const std::string& k) -> const std::string& {
    auto it = key.find(k);
    if (it == key.end()) fail(path, "MetaImage header lacks " + k);
    return it->second;
  };
  if (key.count("ObjectType") && key["ObjectType"] != "Image")
    fail(path, "MetaImage ObjectType " + header_quote(key["ObjectType"]) + " is not Image");
  const int n = int(numbers(path, "NDims", need("NDims"), 1)[0]);
  if (n != 3) fail(path, "MetaImage NDims " + need("NDims") + " is not 3");
  if (key.count("ElementNumberOfChannels") && numbers(path, "ElementNumberOfChannels", key["ElementNumberOfChannels"], 1)[0] != 1)
    fail(path, "MetaImage with several channels per voxel is not supported");
  if (key.count("BinaryData") && !truth(key["BinaryData"])) fail(path, "MetaImage ASCII data is not supported");

  FileLayout l;
  l.input = path;
  l.type = met_type(path, need("ElementType"));
  const auto ds = integers(path, "DimSize", need("DimSize"), 3, 1, int64_t(1) << 40);
  for (int a = 0; a < 3; ++a) l.dims[a] = ds[size_t(a)];
  for (const char* k : {"ElementSpacing", "ElementSize"})
    if (key.count(k)) {
      const auto sp = numbers(path, k, key[k], 3);
      for (int a = 0; a < 3; ++a) l.spacing[a] = sp[size_t(a)];
      break;
    }
  for (const char* k : {"Offset", "Origin", "Position"})
    if (key.count(k)) {
      const auto o = numbers(path, k, key[k], 3);
      for (int a = 0; a < 3; ++a) l.origin[a] = o[size_t(a)];
      break;
    }
  for (const char* k : {"BinaryDataByteOrderMSB", "ElementByteOrderMSB", "ByteOrderMSB"})
    if (key.count(k)) {
      l.big_endian = truth(key[k]);
      break;
    }
  l.compressed = key.count("CompressedData") && truth(key["CompressedData"]);
  int64_t header_size = 0;
  if (key.count("HeaderSize")) header_size = integers(path, "HeaderSize", key["HeaderSize"], 1, -1, int64_t(1) << 53)[0];
  if (header_size < -1) fail(path, "MetaImage HeaderSize " + std::to_string(header_size) + " is invalid");

  const std::string& data = key["ElementDataFile"];
  if (data == "LIST" || data.find('%') != std::string::npos || data.find(' ') != std::string::npos)
    fail(path, "MetaImage data split over several files is not supported");
  const bool local = data == "LOCAL";
  l.data_path = local ? path : beside(path, data);
  l.format = std::string("MetaImage, ") + (local ? "one file" : "detached") + (l.compressed ? ", zlib" : "");
  const uint64_t start = local ? pos : 0;
  if (l.compressed) {
    l.stream_offset = start + uint64_t(std::max<int64_t>(header_size, 0));
  } else if (header_size == -1) {
    l.from_end = true;
  } else {
    l.offset = start + uint64_t(header_size);
  }
  return l;
}

}  // namespace bt::readers
