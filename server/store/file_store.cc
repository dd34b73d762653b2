#include "server/store/file_store.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "server/store/sha256.h"

namespace handkin {

namespace fs = std::filesystem;

Status FileStore::Sync(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    if (fd >= 0) ::close(fd);
    return UnavailableError("upload-write-failed", fmt::format("cannot sync {}", path));
  }
  ::close(fd);
  return Status::Ok();
}

std::string FileStore::HashOf(const std::string& path) {
  Sha256 h;
  std::ifstream f(path, std::ios::binary);
  std::vector<char> buffer(1 << 20);
  while (f.read(buffer.data(), static_cast<std::streamsize>(buffer.size())) || f.gcount() > 0)
    h.Update(buffer.data(), static_cast<size_t>(f.gcount()));
  return h.HexDigest();
}

Status FileStore::Keep(const std::string& temp_path, const std::string& sha256, int64_t size,
                       double now) {
  // The rename and the directory entry; the bytes were synced before (Sync), outside the
  // database's write lock.
  const std::string to = PathOf(sha256);
  std::error_code ec;
  if (fs::exists(to)) {
    fs::remove(temp_path, ec);  // the same content is stored already
  } else {
    fs::rename(temp_path, to, ec);
    if (ec) return UnavailableError("upload-write-failed", ec.message());
    const int dir = ::open(fs::path(to).parent_path().c_str(), O_RDONLY | O_DIRECTORY);
    if (dir >= 0) {
      ::fsync(dir);
      ::close(dir);
    }
  }
  Statement s = db_.Prepare("INSERT OR IGNORE INTO files VALUES (?, ?, ?)");
  s.Bind(1, sha256).Bind(2, size).Bind(3, now);
  return s.Run();
}

StatusOr<bool> FileStore::IsRecorded(const std::string& sha256) {
  Statement s = db_.Prepare("SELECT 1 FROM files WHERE sha256 = ?");
  s.Bind(1, sha256);
  return s.Step();
}

StatusOr<std::vector<std::string>> FileStore::DropUnreferenced() {
  Statement s = db_.Prepare(
      "SELECT sha256 FROM files WHERE sha256 NOT IN (SELECT labels_sha256 FROM postures WHERE "
      "labels_sha256 IS NOT NULL UNION SELECT image_sha256 FROM postures WHERE image_sha256 IS "
      "NOT NULL UNION SELECT propagated_sha256 FROM postures WHERE propagated_sha256 IS NOT NULL "
      "UNION SELECT sha256 FROM mocap)");
  std::vector<std::string> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out.push_back(s.Text(0));
  }
  s.Reset();
  for (const std::string& sha : out) {
    Statement d = db_.Prepare("DELETE FROM files WHERE sha256 = ?");
    d.Bind(1, sha);
    HANDKIN_RETURN_IF_ERROR(d.Run());
  }
  return out;
}

void FileStore::RemoveBytes(const std::vector<std::string>& sha256s) const {
  std::error_code ec;
  for (const std::string& sha : sha256s) {
    fs::remove(PathOf(sha), ec);
    // The point sets extracted from it are named by it.
    for (const auto& e : fs::directory_iterator(fs::path(data_dir_) / "points", ec)) {
      if (e.path().filename().string().find(sha) != std::string::npos) fs::remove(e.path(), ec);
    }
  }
}

Status FileStore::RemoveUnrecorded() {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(data_dir_) / "files", ec)) {
    HANDKIN_ASSIGN_OR_RETURN(const bool recorded, IsRecorded(e.path().filename().string()));
    if (!recorded) fs::remove(e.path(), ec);
  }
  return Status::Ok();
}

}  // namespace handkin
