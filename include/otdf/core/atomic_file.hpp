#pragma once
// Atomic output: the content goes to "<path>.tmp.<pid>" in the same directory, is written
// with checked POSIX calls and fsync'ed, then renamed over the destination. A failure (disk
// full, read-only file system, permission, or an exception) removes the temp file and leaves
// the destination as it was; the error names the destination and the system's reason.
// Temp files of processes that no longer exist (a kill -9 between write and rename) are
// removed when the next AtomicFile for the same destination is made.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "otdf/core/error.hpp"

namespace otdf {

// "cannot write 'path': No space left on device" from the current errno.
inline std::string system_error_message(const std::string& what, const std::filesystem::path& path, int err) {
  return "cannot " + what + " '" + path.string() + "': " + std::strerror(err);
}

namespace detail {
// True when `name` is "<base>.tmp.<pid>" of a process that no longer runs.
inline bool is_stale_temp(const std::string& name, const std::string& base) {
  const std::string prefix = base + ".tmp.";
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return false;
  long long pid = 0;
  for (std::size_t i = prefix.size(); i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9' || pid > (1LL << 40)) return false;
    pid = pid * 10 + (name[i] - '0');
  }
  if (pid <= 0 || pid == static_cast<long long>(::getpid())) return false;
  return ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
}

inline void remove_stale_temps(const std::filesystem::path& dir, const std::string& base) {
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (is_stale_temp(name, base)) {
      std::error_code rm;
      std::filesystem::remove_all(it->path(), rm);
    }
  }
}

// Writes all bytes to fd, retrying short writes and EINTR. Returns 0 or the errno.
inline int write_fully(int fd, const void* data, std::size_t size) {
  const auto* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return 0;
}
}  // namespace detail

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target)
      : target_(std::move(target)),
        temp_(target_.string() + ".tmp." + std::to_string(::getpid())) {
    const auto dir = directory();
    if (!std::filesystem::is_directory(dir))
      throw IoError("cannot write '" + target_.string() + "': directory '" + dir.string() + "' does not exist");
    if (std::filesystem::is_directory(target_))
      throw IoError("cannot write '" + target_.string() + "': it is a directory");
    detail::remove_stale_temps(dir, target_.filename().string());
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile() {
    if (!committed_) {
      std::error_code ec;
      std::filesystem::remove(temp_, ec);
    }
  }

  // Path the content is written to before commit().
  [[nodiscard]] const std::filesystem::path& temp_path() const { return temp_; }
  [[nodiscard]] const std::filesystem::path& target_path() const { return target_; }

  // Writes the whole content to the temp file and syncs it to disk; any failure throws with
  // the system's reason (ENOSPC, EROFS, EACCES, ...) and removes the temp file.
  void write_all(const void* data, std::size_t size) {
    // A fresh file: whatever has the temp name (a symlink, a dead process's leftover with a
    // reused pid) is unlinked, never written through.
    if (::unlink(temp_.c_str()) != 0 && errno != ENOENT) fail(errno);
    const int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0) fail(errno);
    int err = detail::write_fully(fd, data, size);
    if (err == 0 && ::fsync(fd) != 0) err = errno;
    if (::close(fd) != 0 && err == 0) err = errno;
    if (err != 0) fail(err);
  }
  void write_all(std::string_view text) { write_all(text.data(), text.size()); }

  // Publishes the finished temp file under the target name (and syncs the directory entry).
  void commit() {
    std::error_code ec;
    std::filesystem::rename(temp_, target_, ec);
    if (ec) throw IoError("cannot rename '" + temp_.string() + "' to '" + target_.string() + "': " + ec.message());
    committed_ = true;
    const int dfd = ::open(directory().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
      (void)::fsync(dfd);  // durability of the rename; the content is already synced
      ::close(dfd);
    }
  }

 private:
  [[nodiscard]] std::filesystem::path directory() const {
    return target_.has_parent_path() ? target_.parent_path() : std::filesystem::path(".");
  }
  [[noreturn]] void fail(int err) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
    throw IoError(system_error_message("write", target_, err));
  }

  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool committed_ = false;
};

// The whole file in one call: temp file, checked write, fsync, rename.
inline void write_file_atomically(const std::filesystem::path& path, std::string_view content) {
  AtomicFile out(path);
  out.write_all(content);
  out.commit();
}

}  // namespace otdf
