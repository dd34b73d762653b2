#include "core/util/files.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace handkin {

Status WriteFileAtomically(const std::string& path, std::string_view contents, mode_t mode) {
  static std::atomic<int> counter{0};
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const std::string temp = fmt::format("{}.{}.tmp{}-{}", dir, name, getpid(), counter++);
  auto fail = [&](const char* what) {
    const int error = errno;
    unlink(temp.c_str());
    return FailedPreconditionError(
        "file-write-failed", fmt::format("cannot {} {}: {}", what, path, std::strerror(error)));
  };
  const int fd = open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) return fail("create");
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = write(fd, contents.data() + written, contents.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      close(fd);
      return fail("write");
    }
    written += static_cast<size_t>(n);
  }
  // The file's mode as asked, whatever the umask; its bytes on disk before its name.
  if (fchmod(fd, mode) != 0 || fsync(fd) != 0) {
    close(fd);
    return fail("write");
  }
  if (close(fd) != 0) return fail("write");
  if (std::rename(temp.c_str(), path.c_str()) != 0) return fail("rename into");
  return Status::Ok();
}

}  // namespace handkin
