// SPDX-License-Identifier: Apache-2.0
#pragma once
// A scripted session for bt-view (tests, benchmarks, demos): one command per line, one line per
// frame, '#' starts a comment.
//   orbit YAW PITCH   degrees, as a mouse drag would
//   pan DX DY         in view heights
//   zoom F            distance factor (< 1: closer)
//   resize W H        the window's new size in pixels
//   still N           N frames without input
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "errors.h"

namespace bt::view {

struct ScriptStep {
  std::string op;
  float a = 0, b = 0;
  int n = 1;
};

inline std::vector<ScriptStep> load_script(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the camera script");
  std::vector<ScriptStep> steps;
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
    std::istringstream ss(line);
    ScriptStep s;
    if (!(ss >> s.op)) continue;
    const auto bad = [&](const std::string& why) { throw Error(path + ":" + std::to_string(no) + ": " + why); };
    if (s.op == "orbit" || s.op == "pan") {
      if (!(ss >> s.a >> s.b)) bad(s.op + " needs two numbers");
    } else if (s.op == "zoom") {
      if (!(ss >> s.a) || !(s.a > 0)) bad("zoom needs a positive factor");
    } else if (s.op == "resize") {
      if (!(ss >> s.a >> s.b) || s.a < 16 || s.b < 16 || s.a > 8192 || s.b > 8192)
        bad("resize needs a width and a height in [16, 8192]");
    } else if (s.op == "still") {
      if (!(ss >> s.n) || s.n < 1) bad("still needs a frame count >= 1");
    } else {
      bad("unknown command '" + s.op + "' (orbit, pan, zoom, resize, still)");
    }
    std::string extra;
    if (ss >> extra) bad("unexpected '" + extra + "'");
    steps.push_back(s);
  }
  return steps;
}

}  // namespace bt::view
