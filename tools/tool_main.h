// SPDX-License-Identifier: Apache-2.0
#pragma once
// What every tool shares: one-line errors, exit codes, and a progress bar for a terminal.
//   0 success, 1 failure (bad input, I/O), 2 usage error, 130 interrupted.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>

#include "errors.h"
#include "interrupt.h"

namespace bt::tool {

inline int run(const char* name, CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s (see %s --help)\n", name, e.what(), name);
    return 2;
  }
  install_interrupt_handler();
  try {
    return body();
  } catch (const Interrupted&) {
    std::fprintf(stderr, "\n%s: interrupted; nothing was left that looks complete\n", name);
    return 130;
  } catch (const GroupFailed&) {
    return 1;  // the rank that failed said why
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return 1;
  }
}

// "512M", "4G", "1.5GiB", or plain bytes; `opt` names the option in the error.
inline uint64_t parse_size(const std::string& opt, const std::string& s) {
  if (s.empty()) throw Error(opt + ": empty size");
  size_t pos = 0;
  double v = 0;
  try {
    v = std::stod(s, &pos);
  } catch (...) {
    throw Error(opt + ": '" + s + "' is not a size (e.g. 512M, 4G)");
  }
  const std::string suf = s.substr(pos);
  double mul = 1;
  if (suf == "K" || suf == "k" || suf == "KiB") mul = 1024.0;
  else if (suf == "M" || suf == "m" || suf == "MiB") mul = 1024.0 * 1024;
  else if (suf == "G" || suf == "g" || suf == "GiB") mul = 1024.0 * 1024 * 1024;
  else if (!suf.empty()) throw Error(opt + ": unknown unit '" + suf + "' (use K, M or G)");
  if (!(v > 0)) throw Error(opt + " must be positive");
  // 2^62 bytes: far beyond any machine, and every sum of such sizes still fits in 64 bits.
  if (!std::isfinite(v * mul) || v * mul > 4611686018427387904.0) throw Error(opt + ": '" + s + "' is too large");
  return uint64_t(v * mul);
}

// Redraws at most ten times a second, and only when stderr is a terminal.
class ProgressBar {
 public:
  explicit ProgressBar(std::string label) : label_(std::move(label)), tty_(::isatty(2) != 0) {}
  void update(uint64_t done, uint64_t total) {
    if (!tty_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double secs = std::chrono::duration<double>(now - start_).count();
    const double frac = total ? double(done) / double(total) : 1.0;
    const double mbs = secs > 0 ? double(done) / 1e6 / secs : 0;
    const double eta = frac > 0 ? secs * (1 - frac) / frac : 0;
    const int w = 30, fill = int(frac * w);
    std::fprintf(stderr, "\r%s [%.*s%*s] %5.1f%%  %8.1f MB/s  ETA %5.0fs", label_.c_str(), fill, "##############################",
                 w - fill, "", frac * 100, mbs, eta);
    if (done >= total) std::fputc('\n', stderr);
    std::fflush(stderr);
  }

 private:
  std::string label_;
  bool tty_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_{};
};

}  // namespace bt::tool
