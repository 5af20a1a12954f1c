// SPDX-License-Identifier: Apache-2.0
#include "output_guard.h"

#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "errors.h"
#include "file_io.h"
#include "metadata.h"

namespace bt {
namespace fs = std::filesystem;

namespace {

std::string sys_error() { return std::strerror(errno); }

std::string extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// The first `n` bytes of a regular file (fewer if it is shorter).
std::string head_bytes(const std::string& path, size_t n) {
  File f = File::open_read(path);
  const uint64_t size = f.size();
  std::string s(size_t(std::min<uint64_t>(size, n)), '\0');
  if (!s.empty()) f.pread_exact(s.data(), s.size(), 0);
  return s;
}

bool json_object_with(const std::string& path, std::initializer_list<const char*> keys) {
  try {
    const nlohmann::json j = nlohmann::json::parse(read_text_file(path));
    if (!j.is_object()) return false;
    for (const char* k : keys)
      if (!j.contains(k)) return false;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

bool is_image_of_its_type(const std::string& path, uint64_t size) {
  if (size == 0) return true;
  const std::string e = extension(path);
  const std::string h = head_bytes(path, 8);
  if (e == ".png") return h.size() == 8 && h == std::string("\x89PNG\r\n\x1a\n", 8);
  if (e == ".exr") return h.size() >= 4 && h.compare(0, 4, std::string("\x76\x2f\x31\x01", 4)) == 0;
  return false;
}

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

// The entries of a folder; false when it cannot be listed.
bool list_folder(const std::string& dir, std::vector<std::string>& names) {
  DIR* d = ::opendir(dir.c_str());
  if (!d) return false;
  while (dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (n != "." && n != "..") names.push_back(n);
  }
  ::closedir(d);
  return true;
}

bool folder_empty(const std::string& dir) {
  std::vector<std::string> names;
  return list_folder(dir, names) && names.empty();
}

bool forest_or_empty(const std::string& dir) {
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return false;
  return folder_empty(dir) || is_replaceable_forest(dir);
}

// Temporary outputs still unpublished, for the interrupt watchdog (async-signal-safe unlink).
constexpr int kSlots = 64;
constexpr size_t kSlotPath = 4096;
char g_temp_paths[kSlots][kSlotPath];
std::atomic<bool> g_temp_used[kSlots];

int register_temp(const std::string& p) {
  if (p.size() >= kSlotPath) return -1;
  for (int i = 0; i < kSlots; ++i) {
    bool f = false;
    if (g_temp_used[i].compare_exchange_strong(f, true)) {
      std::memcpy(g_temp_paths[i], p.c_str(), p.size() + 1);
      return i;
    }
  }
  return -1;
}
void unregister_temp(int slot) {
  if (slot >= 0) g_temp_used[slot].store(false);
}

}  // namespace

// Called from the interrupt watchdog, in a signal handler: only unlink.
void remove_temp_outputs_now() {
  for (int i = 0; i < kSlots; ++i)
    if (g_temp_used[i].load()) ::unlink(g_temp_paths[i]);
}

std::string remove_forest_files(const std::string& dir, const std::string& shown_as) {
  std::vector<std::string> names;
  list_folder(dir, names);
  for (const std::string& n : names)
    if (is_forest_file_name(n)) ::unlink((dir + "/" + n).c_str());
  if (::rmdir(dir.c_str()) != 0)
    return "the replaced forest's folder " + dir + " was kept: it holds files that are not " + shown_as + "'s";
  return "";
}

bool is_forest_file_name(const std::string& n) {
  if (n == kForestFile) return true;
  if (n.rfind(".forest.json.tmp-", 0) == 0) return true;  // a write_text_file_atomic cut short
  if (n.rfind("tree_", 0) != 0) return false;
  const size_t dot = n.find('.');
  if (dot == std::string::npos || dot == 5) return false;
  for (size_t i = 5; i < dot; ++i)
    if (n[i] < '0' || n[i] > '9') return false;
  const std::string ext = n.substr(dot);
  return ext == ".bin" || ext == ".json";
}

bool is_replaceable_forest(const std::string& path) {
  std::vector<std::string> names;
  if (!list_folder(path, names)) return false;
  bool has_meta = false;
  for (const std::string& n : names) {
    if (!is_forest_file_name(n)) return false;
    has_meta |= n == kForestFile;
  }
  if (!has_meta) return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(read_text_file(path + "/" + kForestFile));
    return j.is_object() && j.value("format", std::string()) == kForestFormat;
  } catch (const std::exception&) {
    return false;
  }
}

void check_replaceable(const std::string& path, const OutputRule& rule) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    fail(path, "cannot look at the output path (" + sys_error() + ")");
  }
  if (S_ISLNK(st.st_mode)) fail(path, "is a symbolic link; not replaced (name the path it points to)");
  const bool folder_kind = rule.kind == OutputKind::Forest || rule.kind == OutputKind::Folder;
  if (folder_kind) {
    if (!S_ISDIR(st.st_mode)) fail(path, std::string("is ") + file_type_word(st.st_mode) + ", not a folder; not replaced");
    if (rule.kind == OutputKind::Folder) return;
    if (!rule.force) fail(path, "already exists (use --force to replace a forest)");
    if (!forest_or_empty(path))
      fail(path, "is a folder that is not a Bricktree forest; --force replaces only a forest or an empty folder");
    return;
  }
  if (!S_ISREG(st.st_mode)) fail(path, std::string("is ") + file_type_word(st.st_mode) + ", not a file; not replaced");
  switch (rule.kind) {
    case OutputKind::Image:
      if (!is_image_of_its_type(path, uint64_t(st.st_size)))
        fail(path, "exists and is not a " + extension(path).substr(1) + " image; not replaced");
      return;
    case OutputKind::Scene:
      if (st.st_size != 0 && !json_object_with(path, {"camera"}))
        fail(path, "exists and is not a scene (a JSON object with \"camera\"); not replaced");
      return;
    case OutputKind::Sidecar:
      if (st.st_size != 0 && !json_object_with(path, {"dims", "dtype"}))
        fail(path, "exists and is not a raw file's sidecar (JSON with \"dims\" and \"dtype\"); not replaced");
      return;
    case OutputKind::Csv:
      if (st.st_size != 0 && first_line(head_bytes(path, 4096)) != first_line(rule.header))
        fail(path, "exists and is not a table this tool wrote (its first line differs); not replaced");
      return;
    case OutputKind::Raw:
      if (!rule.force) fail(path, "already exists (use --force to replace it)");
      return;
    default: return;
  }
}

std::string canonical_path(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  if (ec) p = fs::absolute(path, ec).lexically_normal();
  std::string s = p.string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return s;
}

bool path_within(const std::string& outer, const std::string& inner) {
  if (inner == outer) return true;
  return inner.size() > outer.size() && inner.compare(0, outer.size(), outer) == 0 &&
         (outer == "/" || inner[outer.size()] == '/');
}

void OutputPlan::read(const std::string& path) {
  if (!path.empty()) inputs_.push_back(path);
}

void OutputPlan::write(const std::string& path, OutputRule rule) {
  if (path.empty()) return;
  outputs_.push_back({path, std::move(rule)});
}

void OutputPlan::check() const {
  std::vector<std::string> in(inputs_.size()), out(outputs_.size());
  for (size_t i = 0; i < inputs_.size(); ++i) in[i] = canonical_path(inputs_[i]);
  for (size_t i = 0; i < outputs_.size(); ++i) out[i] = canonical_path(outputs_[i].path);
  for (size_t i = 0; i < outputs_.size(); ++i) {
    const std::string& shown = outputs_[i].path;
    for (size_t k = 0; k < in.size(); ++k) {
      if (out[i] == in[k]) fail(shown, "is an input of this command; not overwritten");
      if (path_within(in[k], out[i])) fail(shown, "lies inside the input " + inputs_[k] + "; not written there");
      if (path_within(out[i], in[k])) fail(shown, "holds the input " + inputs_[k] + "; not replaced");
    }
    for (size_t k = 0; k < i; ++k)
      if (path_within(out[k], out[i]) || path_within(out[i], out[k]))
        fail(shown, "is also another output of this command (" + outputs_[k].path + ")");
    check_replaceable(shown, outputs_[i].rule);
  }
}

TempOutput::TempOutput(std::string path, OutputRule rule) : path_(std::move(path)), rule_(std::move(rule)) {
  const fs::path p(path_);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : ".";
  const std::string ext = p.extension().string();
  std::string tmpl = dir + "/." + p.stem().string() + ".tmp-XXXXXX" + ext;
  const int fd = make_unique_temp(tmpl, int(ext.size()));
  if (fd < 0) fail(path_, "cannot create a temporary file beside it (" + sys_error() + ")");
  ::close(fd);
  temp_ = tmpl;
  slot_ = register_temp(temp_);
}

TempOutput::~TempOutput() {
  if (!temp_.empty()) ::unlink(temp_.c_str());
  unregister_temp(slot_);
}

void TempOutput::publish() {
  check_replaceable(path_, rule_);
  struct stat st {};
  const bool absent = ::lstat(path_.c_str(), &st) != 0 && errno == ENOENT;
  int r = -1;
  if (absent) {
    r = ::renameat2(AT_FDCWD, temp_.c_str(), AT_FDCWD, path_.c_str(), RENAME_NOREPLACE);
    if (r != 0 && (errno == EINVAL || errno == ENOSYS)) {
      // No RENAME_NOREPLACE here: a hard link is just as exclusive.
      r = ::link(temp_.c_str(), path_.c_str());
      if (r == 0) ::unlink(temp_.c_str());
    }
    if (r != 0 && errno == EEXIST) {
      check_replaceable(path_, rule_);  // something appeared meanwhile: replace it only if allowed
      r = ::rename(temp_.c_str(), path_.c_str());
    }
  } else {
    r = ::rename(temp_.c_str(), path_.c_str());
  }
  if (r != 0) fail(path_, "cannot rename into place (" + sys_error() + ")");
  temp_.clear();
  unregister_temp(slot_);
  slot_ = -1;
}

void write_text_output(const std::string& path, const std::string& text, const OutputRule& rule) {
  TempOutput t(path, rule);
  {
    File f = File::create(t.temp());
    f.write_all(text.data(), text.size());
    f.sync();
    f.close();
  }
  t.publish();
}

std::string publish_folder(const std::string& tmp, const std::string& out, bool force) {
  static const std::string kAppeared =
      "appeared while this build ran (another build?); it was left as it is and this build's forest discarded";
  struct stat st {};
  if (::lstat(out.c_str(), &st) != 0 && errno == ENOENT) {
    int r = ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, out.c_str(), RENAME_NOREPLACE);
    // Without RENAME_NOREPLACE, rename(2) still refuses a file or a non-empty folder there.
    if (r != 0 && (errno == EINVAL || errno == ENOSYS)) r = ::rename(tmp.c_str(), out.c_str());
    if (r == 0) return "";
    if (errno != EEXIST && errno != ENOTEMPTY && errno != ENOTDIR && errno != EISDIR)
      fail(out, "cannot rename the new forest into place (" + sys_error() + ")");
    if (!force) fail(out, kAppeared);
  } else if (!force) {
    fail(out, kAppeared);  // it was absent when the build began
  }
  check_replaceable(out, {OutputKind::Forest, true, {}});
  if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS) fail(out, "cannot exchange the new forest with the old (" + sys_error() + ")");
    // No atomic exchange on this file system: move the old aside first.
    const std::string old = out + ".old-" + std::to_string(::getpid());
    if (::rename(out.c_str(), old.c_str()) != 0) fail(out, "cannot move the old forest aside (" + sys_error() + ")");
    if (::rename(tmp.c_str(), out.c_str()) != 0) {
      const std::string why = sys_error();
      ::rename(old.c_str(), out.c_str());
      fail(out, "cannot rename the new forest into place (" + why + ")");
    }
    return remove_forest_files(old, "a forest");
  }
  // What was exchanged out now lies at tmp: it must be what was checked a moment ago.
  if (!forest_or_empty(tmp)) {
    ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE);
    fail(out, "was replaced by something that is not a forest while this build ran; it was left as it was");
  }
  return remove_forest_files(tmp, "a forest");
}

}  // namespace bt
