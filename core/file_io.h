// SPDX-License-Identifier: Apache-2.0
#pragma once
// Thin checked wrappers over POSIX I/O: every failure becomes bt::Error naming the file.
#include <cstddef>
#include <cstdint>
#include <string>

namespace bt {

class File {
 public:
  File() = default;
  static File open_read(const std::string& path);
  static File create(const std::string& path);  // truncates
  // A nameless read-write file in $TMPDIR (or /tmp) that vanishes when closed, even after a crash;
  // label names it in messages.
  static File anonymous_temp(const std::string& label);
  File(File&& o) noexcept : fd_(o.fd_), path_(std::move(o.path_)) { o.fd_ = -1; }
  File& operator=(File&& o) noexcept;
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  ~File();

  uint64_t size() const;
  // True when [offset, offset + n) is a hole of a sparse file (reads as zeros, no data stored);
  // false when it holds data or the file system cannot tell.
  bool is_hole(uint64_t offset, uint64_t n) const;
  void pread_exact(void* dst, size_t n, uint64_t offset) const;
  void write_all(const void* src, size_t n);
  void sync();
  void start_writeback();  // asks the kernel to begin writing dirty pages back, without waiting
  void close();            // checked close; the destructor closes silently
  const std::string& path() const { return path_; }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
  std::string path_;
};

// "a FIFO", "a folder", ... for messages about what stands at a path.
const char* file_type_word(unsigned mode);
// mkostemps with the permissions of an ordinary new file (0666 less the umask); -1 and errno on
// failure. tmpl ends in XXXXXX followed by suffix_len more characters.
int make_unique_temp(std::string& tmpl, int suffix_len);
// For readers that open by name (zlib, libpng, HDF5, OpenImageIO): refuses a FIFO, device or
// folder before they can block on it or misread it.
void require_regular_file(const std::string& path);

std::string read_text_file(const std::string& path);
// Writes path.tmp, fsyncs, renames over path: readers never see a partial file.
void write_text_file_atomic(const std::string& path, const std::string& text);
void fsync_dir(const std::string& dir);
void fsync_path(const std::string& path);

}  // namespace bt
