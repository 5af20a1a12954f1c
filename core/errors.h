#pragma once
// Library code never terminates the process: it throws bt::Error, and each tool turns it into
// one line on stderr and a non-zero exit code.
#include <stdexcept>
#include <string>

namespace bt {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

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
