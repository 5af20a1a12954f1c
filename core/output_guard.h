// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one rule for everything a command writes: it never replaces, deletes or writes into what it
// did not make. Each tool names what it reads and what it writes before it writes anything
// (OutputPlan); every output is written under a fresh temporary name beside it (TempOutput, or
// the builder's partial folder) and published by rename, with what stands at the output's path
// checked again at that moment.
#include <string>
#include <vector>

namespace bt {

enum class OutputKind {
  Forest,   // a forest folder: replaced (force) only where a forest or an empty folder stands
  Image,    // .png / .exr: replaced only where an image of that type (or an empty file) stands
  Scene,    // scene JSON: replaced only where a scene stands (a JSON object with "camera")
  Csv,      // a table: replaced only where a file with the same header line stands
  Raw,      // a headerless volume: replaced only with force (its bytes cannot say what it is)
  Sidecar,  // a raw file's JSON description: replaced only where a sidecar stands
  Folder,   // a folder the tool adds its own files to: absent, or a folder
};

struct OutputRule {
  OutputKind kind;
  bool force = false;
  std::string header;  // Csv: the first line the tool writes
};

// Throws bt::Error ("PATH: why") when what stands at path may not be replaced under rule.
void check_replaceable(const std::string& path, const OutputRule& rule);

// forest.json of the Bricktree format and nothing but a forest's own files beside it.
bool is_replaceable_forest(const std::string& path);
// The names a forest folder holds (forest.json, tree_NNNNNN.bin/.json).
bool is_forest_file_name(const std::string& name);

class OutputPlan {
 public:
  void read(const std::string& path);
  void write(const std::string& path, OutputRule rule);
  // Every output replaceable, distinct from the others, and neither equal to, inside of, nor
  // around any input; throws bt::Error naming the path.
  void check() const;

 private:
  struct Out {
    std::string path;
    OutputRule rule;
  };
  std::vector<std::string> inputs_;
  std::vector<Out> outputs_;
};

// A file beside `path` under a name nobody else has (created exclusively, same extension, so
// writers that go by it still work). Removed unless published; also by the interrupt watchdog.
class TempOutput {
 public:
  TempOutput(std::string path, OutputRule rule);
  TempOutput(const TempOutput&) = delete;
  TempOutput& operator=(const TempOutput&) = delete;
  ~TempOutput();
  const std::string& temp() const { return temp_; }
  const std::string& path() const { return path_; }
  // Checks path against the rule again, then renames the temporary over it (atomically where
  // nothing stood: a file that appeared meanwhile is never replaced silently).
  void publish();

 private:
  std::string path_, temp_;
  OutputRule rule_;
  int slot_ = -1;
};

// Writes text through a TempOutput.
void write_text_output(const std::string& path, const std::string& text, const OutputRule& rule);

// Publishes the folder tmp at out. Without force, atomically only where nothing stands (two
// builds to one output: the second fails). With force, what stands there must be a forest or an
// empty folder at the moment of the exchange; the old forest's files are then removed (and the
// folder, if nothing else had been put in it since). Returns a warning to print, or "".
std::string publish_folder(const std::string& tmp, const std::string& out, bool force);

// For the interrupt watchdog, inside a signal handler: unlinks every unpublished TempOutput.
void remove_temp_outputs_now();
// Removes a folder this process made: only the forest's own files in it, then the folder if it
// is empty. Returns "" or a sentence saying what was kept.
std::string remove_forest_files(const std::string& dir, const std::string& shown_as);

// Paths compared as the file system sees them (absolute, symlinks of existing parts resolved).
std::string canonical_path(const std::string& path);
// a == b or b lies inside a, by path components.
bool path_within(const std::string& outer, const std::string& inner);

}  // namespace bt
