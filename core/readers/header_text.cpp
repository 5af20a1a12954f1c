// SPDX-License-Identifier: Apache-2.0
// Helpers the header parsers share (formats.h); also compiled into the formats module.
#include <cmath>
#include <filesystem>
#include <sstream>

#include "errors.h"
#include "formats.h"

namespace bt {
namespace readers {

std::string trim(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string_view::npos) return {};
  const size_t b = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(a, b - a + 1));
}

std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = char(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

std::string header_quote(std::string_view s) { return quote_for_message(s); }

std::vector<int64_t> integers(const std::string& file, const std::string& field, const std::string& text, size_t n, int64_t lo,
                              int64_t hi) {
  std::vector<int64_t> out;
  for (double v : numbers(file, field, text, n)) {
    // Exactly a whole number in range: 1e30, 2.5 or nan are not sizes, and converting them is
    // undefined or silently wrong.
    if (!(v >= double(lo) && v <= double(hi)) || v != std::floor(v))
      fail(file, "'" + field + "' value " + header_quote(std::to_string(v)) + " is not a whole number in [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "]");
    out.push_back(int64_t(v));
  }
  return out;
}

std::vector<double> numbers(const std::string& file, const std::string& field, const std::string& text, size_t n) {
  std::istringstream in(text);
  std::vector<double> out;
  std::string tok;
  while (in >> tok) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(tok, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != tok.size()) {
      const std::string l = lower(tok);
      if (l == "nan") v = std::nan("");
      else fail(file, "'" + field + "' value " + header_quote(tok) + " is not a number");
    }
    out.push_back(v);
  }
  if (n && out.size() != n)
    fail(file, "'" + field + "' has " + std::to_string(out.size()) + " numbers, expected " + std::to_string(n));
  return out;
}

std::string beside(const std::string& header, const std::string& name) {
  const std::filesystem::path p(name);
  if (p.is_absolute()) return name;
  return (std::filesystem::path(header).parent_path() / p).string();
}

}  // namespace readers

}  // namespace bt
