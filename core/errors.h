// SPDX-License-Identifier: Apache-2.0
#pragma once
// Library code never terminates the process: it throws bt::Error, and each tool turns it into
// one line on stderr and a non-zero exit code.
#include <stdexcept>
#include <string>
#include <string_view>

namespace bt {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Text from a file, for a one-line message: at most 40 characters, control bytes shown as '?',
// in quotes.
inline std::string quote_for_message(std::string_view s) {
  std::string o;
  for (char c : s.substr(0, 40)) o += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
  if (s.size() > 40) o += "...";
  return "'" + o + "'";
}

// "path: problem" is the shape of every file-related message.
[[noreturn]] inline void fail(const std::string& where, const std::string& what) {
  throw Error(where.empty() ? what : where + ": " + what);
}

// Raised when the user interrupts long work (SIGINT); tools exit with 130.
class Interrupted : public Error {
 public:
  Interrupted() : Error("interrupted") {}
};

// This process stops because another one of its build group failed, and that one reports why:
// tools print nothing for it (an empty message) and exit with 1.
class GroupFailed : public Error {
 public:
  GroupFailed() : Error("") {}
};

}  // namespace bt
