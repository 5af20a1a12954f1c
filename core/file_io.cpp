// SPDX-License-Identifier: Apache-2.0
#include "file_io.h"

#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "errors.h"

namespace bt {
namespace {
std::string sys_error() { return std::strerror(errno); }
}  // namespace

const char* file_type_word(unsigned mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "a file";
}

int make_unique_temp(std::string& tmpl, int suffix_len) {
  const int fd = ::mkostemps(tmpl.data(), suffix_len, O_CLOEXEC);
  if (fd < 0) return -1;
  // mkstemp's 0600 would make every output private; give it what a plain creat() gives.
  static const mode_t mask = [] {
    const mode_t m = ::umask(022);
    ::umask(m);
    return m;
  }();
  ::fchmod(fd, 0666 & ~mask);
  return fd;
}

void require_regular_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail(path, "cannot open (" + sys_error() + ")");
  if (!S_ISREG(st.st_mode)) fail(path, std::string("is ") + file_type_word(st.st_mode) + ", not a regular file");
}

File File::open_read(const std::string& path) {
  File f;
  f.path_ = path;
  // Non-blocking, so that a FIFO cannot hang the open; it and anything else that is not a
  // regular file is refused before a byte is read.
  f.fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (f.fd_ < 0) fail(path, "cannot open (" + sys_error() + ")");
  struct stat st {};
  if (::fstat(f.fd_, &st) != 0) fail(path, "cannot stat (" + sys_error() + ")");
  if (!S_ISREG(st.st_mode)) fail(path, std::string("is ") + file_type_word(st.st_mode) + ", not a regular file");
  ::fcntl(f.fd_, F_SETFL, ::fcntl(f.fd_, F_GETFL) & ~O_NONBLOCK);
  return f;
}

File File::create(const std::string& path) {
  File f;
  f.path_ = path;
  f.fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (f.fd_ < 0) fail(path, "cannot create (" + sys_error() + ")");
  return f;
}

File File::anonymous_temp(const std::string& label) {
  const char* env = std::getenv("TMPDIR");
  const std::string dir = env && *env ? env : "/tmp";
  File f;
  f.path_ = label + " (temporary file in " + dir + ")";
  f.fd_ = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (f.fd_ < 0) {  // file systems without O_TMPFILE: a named file, unlinked at once
    std::string tmpl = dir + "/bricktree-XXXXXX";
    f.fd_ = ::mkostemp(tmpl.data(), O_CLOEXEC);
    if (f.fd_ < 0) fail(f.path_, "cannot create (" + sys_error() + ")");
    ::unlink(tmpl.c_str());
  }
  return f;
}

File& File::operator=(File&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    o.fd_ = -1;
  }
  return *this;
}

File::~File() {
  if (fd_ >= 0) ::close(fd_);
}

uint64_t File::size() const {
  struct stat st {};
  if (::fstat(fd_, &st) != 0) fail(path_, "cannot stat (" + sys_error() + ")");
  return uint64_t(st.st_size);
}

bool File::is_hole(uint64_t offset, uint64_t n) const {
  const off_t r = ::lseek(fd_, off_t(offset), SEEK_DATA);
  if (r < 0) return errno == ENXIO && offset < size();  // no data from offset to the end
  return uint64_t(r) >= offset + n;
}

void File::pread_exact(void* dst, size_t n, uint64_t offset) const {
  auto* p = static_cast<char*>(dst);
  while (n > 0) {
    ssize_t r = ::pread(fd_, p, n, off_t(offset));
    if (r < 0) {
      if (errno == EINTR) continue;
      fail(path_, "read failed at byte " + std::to_string(offset) + " (" + sys_error() + ")");
    }
    if (r == 0) fail(path_, "unexpected end of file at byte " + std::to_string(offset));
    p += r;
    n -= size_t(r);
    offset += uint64_t(r);
  }
}

void File::write_all(const void* src, size_t n) {
  auto* p = static_cast<const char*>(src);
  while (n > 0) {
    ssize_t r = ::write(fd_, p, n);
    if (r < 0) {
      if (errno == EINTR) continue;
      fail(path_, "write failed (" + sys_error() + ")");
    }
    p += r;
    n -= size_t(r);
  }
}

void File::sync() {
  if (::fsync(fd_) != 0) fail(path_, "fsync failed (" + sys_error() + ")");
}

void File::start_writeback() {
  // Overlaps the disk with the next tree's computation; the final fsync then finds little to do.
  if (::sync_file_range(fd_, 0, 0, SYNC_FILE_RANGE_WRITE) != 0 && errno != ENOSYS && errno != EINVAL)
    fail(path_, "writeback failed (" + sys_error() + ")");
}

void File::close() {
  if (fd_ >= 0) {
    int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) fail(path_, "close failed (" + sys_error() + ")");
  }
}

std::string read_text_file(const std::string& path) {
  File f = File::open_read(path);
  uint64_t n = f.size();
  if (n > (64u << 20)) fail(path, "metadata file is implausibly large (" + std::to_string(n) + " bytes)");
  std::string s(n, '\0');
  if (n) f.pread_exact(s.data(), n, 0);
  return s;
}

void write_text_file_atomic(const std::string& path, const std::string& text) {
  // A name of its own beside the target (never "path.tmp", which could be somebody's file).
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash);
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string tmp = dir + "/." + name + ".tmp-XXXXXX";
  const int fd = make_unique_temp(tmp, 0);
  if (fd < 0) fail(path, "cannot create a temporary file beside it (" + sys_error() + ")");
  ::close(fd);
  try {
    File f = File::create(tmp);
    f.write_all(text.data(), text.size());
    f.sync();
    f.close();
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = sys_error();
    ::unlink(tmp.c_str());
    fail(path, "cannot rename into place (" + why + ")");
  }
}

void fsync_path(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(path, "cannot open (" + sys_error() + ")");
  int r = ::fsync(fd);
  ::close(fd);
  if (r != 0) fail(path, "fsync failed (" + sys_error() + ")");
}

void fsync_dir(const std::string& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) fail(dir, "cannot open directory (" + sys_error() + ")");
  int r = ::fsync(fd);
  ::close(fd);
  if (r != 0) fail(dir, "fsync failed (" + sys_error() + ")");
}

}  // namespace bt
