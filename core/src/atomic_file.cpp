/// \file
/// The atomic file writer (covprop/core/atomic_file.hpp): temporary file beside the target,
/// fsync, rename, cleanup on every failure path.

#include "covprop/core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>

#include "covprop/core/error.hpp"

namespace covprop {
namespace {

std::string ErrnoText(int err) { return std::generic_category().message(err); }

[[noreturn]] void FailWrite(const std::string& path, const std::string& reason) {
  throw InputError(path, 0, "cannot write: " + reason);
}

/// Removes the temporary file unless the write was committed (also when an exception flies).
class TempFileGuard {
 public:
  explicit TempFileGuard(std::string path) : path_(std::move(path)) {}
  ~TempFileGuard() {
    if (fd_ >= 0) ::close(fd_);
    if (!committed_) ::unlink(path_.c_str());
  }
  TempFileGuard(const TempFileGuard&) = delete;
  TempFileGuard& operator=(const TempFileGuard&) = delete;
  void set_fd(int fd) { fd_ = fd; }
  int fd() const { return fd_; }
  int Close() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc;
  }
  void Commit() { committed_ = true; }

 private:
  std::string path_;
  int fd_ = -1;
  bool committed_ = false;
};

void WriteAll(int fd, std::string_view data, const std::string& path) {
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      FailWrite(path, ErrnoText(errno));
    }
    done += static_cast<std::size_t>(n);
  }
}

// Hidden, and unique across processes (pid), threads and calls (counter) and stale files of a
// recycled pid (clock); O_EXCL below refuses any name that exists all the same.
std::string TempName(const std::filesystem::path& target) {
  static std::atomic<unsigned long long> counter{0};
  const auto tick =
      static_cast<unsigned long long>(std::chrono::steady_clock::now().time_since_epoch().count());
  // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on "." + std::string.
  std::string leaf(1, '.');
  leaf.append(target.filename().string());
  leaf.append(".tmp-");
  leaf.append(std::to_string(::getpid()));
  leaf.push_back('-');
  leaf.append(std::to_string(counter++));
  leaf.push_back('-');
  leaf.append(std::to_string(tick % 1000000007ULL));
  return (target.parent_path() / leaf).string();
}

}  // namespace

void WriteFileAtomically(const std::string& path,
                         const std::function<void(const FileChunkWriter& write)>& produce) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (path.empty() || !target.has_filename()) FailWrite(path, "not a file name");
  std::error_code ec;
  const fs::file_status st = fs::status(target, ec);
  // A directory is left to rename() to refuse (after the temporary file exists, so that path of
  // the cleanup is exercised too).
  if (!ec && fs::exists(st) && !fs::is_regular_file(st) && !fs::is_directory(st)) {
    // A device or pipe (e.g. /dev/stdout) cannot be replaced by rename: write it directly.
    const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd < 0) FailWrite(path, ErrnoText(errno));
    try {
      produce([&](std::string_view chunk) { WriteAll(fd, chunk, path); });
    } catch (...) {
      ::close(fd);
      throw;
    }
    if (::close(fd) != 0) FailWrite(path, ErrnoText(errno));
    return;
  }

  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    tmp = TempName(target);
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) FailWrite(path, ErrnoText(errno));
  }
  if (fd < 0) FailWrite(path, "no free temporary file name");
  TempFileGuard guard(tmp);
  guard.set_fd(fd);
  produce([&](std::string_view chunk) { WriteAll(guard.fd(), chunk, path); });
  // Data on disk before the rename, so a crash never leaves a truncated file under `path`.
  if (::fsync(guard.fd()) != 0 && errno != EINVAL && errno != EROFS) {
    FailWrite(path, ErrnoText(errno));
  }
  if (guard.Close() != 0) FailWrite(path, ErrnoText(errno));
  if (::rename(tmp.c_str(), path.c_str()) != 0) FailWrite(path, ErrnoText(errno));
  guard.Commit();
}

void WriteFileAtomically(const std::string& path, std::string_view content) {
  WriteFileAtomically(path, [content](const FileChunkWriter& write) { write(content); });
}

}  // namespace covprop
