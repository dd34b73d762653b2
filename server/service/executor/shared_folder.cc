#include "server/service/executor/shared_folder.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace handkin {
namespace {

// An open file descriptor of a regular file of this account, closed when it goes.
struct OwnFile {
  int fd = -1;
  struct stat st {};
  Status status;
  explicit OwnFile(const std::string& path) {
    fd = open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      status = errno == ENOENT ? NotFoundError("file-missing", "no such file")
                               : DataLossError("file-untrusted", std::strerror(errno));
    } else if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_uid != geteuid()) {
      status = DataLossError("file-untrusted", "not a regular file of the server's account");
    }
  }
  ~OwnFile() {
    if (fd >= 0) close(fd);
  }
  OwnFile(const OwnFile&) = delete;
  OwnFile& operator=(const OwnFile&) = delete;

  bool Read(std::string& out, off_t offset, size_t size) const {
    out.resize(size);
    size_t got = 0;
    while (got < size) {
      const ssize_t n = pread(fd, out.data() + got, size - got, offset + static_cast<off_t>(got));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      got += static_cast<size_t>(n);
    }
    out.resize(got);
    return got == size;
  }
};

}  // namespace

bool IsPrivateFolder(const std::string& path) {
  struct stat st {};
  return lstat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == geteuid() &&
         (st.st_mode & (S_IWGRP | S_IWOTH)) == 0;
}

Status MakePrivateFolder(const std::string& path) {
  if (mkdir(path.c_str(), 0700) == 0) return Status::Ok();
  const int error = errno;
  if (error == EEXIST && IsPrivateFolder(path)) return Status::Ok();
  return FailedPreconditionError(
      "shared-dir-unusable",
      error == EEXIST ? std::string("a job's folder exists and is not the server's own")
                      : fmt::format("cannot make a job's folder: {}", std::strerror(error)));
}

StatusOr<std::string> ReadOwnFile(const std::string& path, int64_t limit) {
  const OwnFile f(path);
  if (!f.status.ok()) return f.status;
  if (f.st.st_size > limit)
    return DataLossError("file-untrusted", fmt::format("larger than {} bytes", limit));
  std::string text;
  if (!f.Read(text, 0, static_cast<size_t>(f.st.st_size)))
    return DataLossError("file-untrusted", "shorter than it said");
  return text;
}

std::string TailOfOwnFile(const std::string& path, int64_t bytes) {
  const OwnFile f(path);
  if (!f.status.ok()) return "";
  const int64_t start = std::max<int64_t>(0, f.st.st_size - bytes);
  std::string text;
  f.Read(text, static_cast<off_t>(start), static_cast<size_t>(f.st.st_size - start));
  for (char& c : text)
    if ((static_cast<unsigned char>(c) < 0x20 && c != '\n') || c == 0x7f) c = ' ';
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

bool IsRegularFile(const std::string& path) {
  struct stat st {};
  return lstat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

}  // namespace handkin
