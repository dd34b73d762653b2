#include "core/util/files.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/util/ids.h"

namespace handkin {

Status WriteFileAtomically(const std::string& path, std::string_view contents, mode_t mode) {
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  // Unique across processes and machines writing into one shared folder (two runs of a task
  // on two nodes may have the same pid): a random name, created exclusively.
  const std::string temp = fmt::format("{}/.{}.tmp-{}", dir, name, NewId().substr(0, 16));
  bool created = false;
  auto fail = [&](const char* what, int error) {
    if (created) unlink(temp.c_str());  // never another writer's file
    return FailedPreconditionError(
        "file-write-failed", fmt::format("cannot {} {}: {}", what, path, std::strerror(error)));
  };
  const int fd = open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) return fail("create", errno);
  created = true;
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = write(fd, contents.data() + written, contents.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = n == 0 ? EIO : errno;
      close(fd);
      return fail("write", error);
    }
    written += static_cast<size_t>(n);
  }
  // The file's mode as asked, whatever the umask; its bytes on disk before its name.
  if (fchmod(fd, mode) != 0 || fsync(fd) != 0) {
    const int error = errno;
    close(fd);
    return fail("write", error);
  }
  if (close(fd) != 0) return fail("write", errno);
  if (std::rename(temp.c_str(), path.c_str()) != 0) return fail("rename into", errno);
  created = false;
  // The new name on disk too: a crash after this returns keeps the file.
  if (const int d = open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); d >= 0) {
    fsync(d);
    close(d);
  }
  return Status::Ok();
}

}  // namespace handkin
