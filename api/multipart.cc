#include "api/multipart.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string_view>

namespace handkin::api {
namespace {

std::string RandomName() {
  thread_local std::mt19937_64 rng{std::random_device{}()};
  return fmt::format("part-{:016x}", rng());
}

Status Invalid(std::string why) {
  return InvalidArgumentError("multipart-invalid", std::move(why));
}

// The value of `key="..."` (or key=token) in a header line.
std::string Param(std::string_view header, std::string_view key) {
  const std::string needle = std::string(key) + "=";
  size_t at = 0;
  while ((at = header.find(needle, at)) != std::string_view::npos) {
    if (at == 0 || header[at - 1] == ' ' || header[at - 1] == ';') break;
    at += needle.size();
  }
  if (at == std::string_view::npos) return "";
  at += needle.size();
  if (at < header.size() && header[at] == '"') {
    const size_t end = header.find('"', at + 1);
    return std::string(header.substr(
        at + 1, end == std::string_view::npos ? std::string_view::npos : end - at - 1));
  }
  const size_t end = header.find_first_of("; \r", at);
  return std::string(
      header.substr(at, end == std::string_view::npos ? std::string_view::npos : end - at));
}

class Mapped {
 public:
  explicit Mapped(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY);
    struct stat st {};
    if (fd_ < 0 || ::fstat(fd_, &st) != 0) return;
    size_ = static_cast<size_t>(st.st_size);
    if (size_ == 0) return;
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (p != MAP_FAILED) data_ = static_cast<const char*>(p);
  }
  ~Mapped() {
    if (data_) ::munmap(const_cast<char*>(data_), size_);
    if (fd_ >= 0) ::close(fd_);
  }
  std::string_view view() const { return data_ ? std::string_view(data_, size_) : ""; }
  bool ok() const { return data_ != nullptr; }

 private:
  int fd_ = -1;
  const char* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace

StatusOr<std::string> MultipartBoundary(const std::string& content_type) {
  if (content_type.rfind("multipart/form-data", 0) != 0)
    return Invalid("the body must be multipart/form-data");
  const std::string b = Param(content_type, "boundary");
  if (b.empty() || b.size() > 70) return Invalid("multipart/form-data without a boundary");
  return b;
}

StatusOr<std::vector<FormPart>> SplitMultipart(const std::string& body_file,
                                               const std::string& boundary,
                                               const std::string& out_dir) {
  const Mapped file(body_file);
  if (!file.ok()) return Invalid("the body is empty");
  const std::string_view body = file.view();
  const std::string delimiter = "--" + boundary;
  size_t at = body.find(delimiter);
  if (at == std::string_view::npos) return Invalid("the body has no part");
  // The files of the parts split so far, removed if a later part is broken: the caller gets
  // all the parts or none of their files.
  struct Parts {
    std::vector<FormPart> list;
    bool released = false;
    ~Parts() {
      std::error_code ec;
      if (released) return;
      for (const FormPart& p : list)
        if (!p.path.empty()) std::filesystem::remove(p.path, ec);
    }
  } split;
  std::vector<FormPart>& parts = split.list;
  constexpr size_t kMaxParts = 16;  // the web form sends four
  while (true) {
    if (parts.size() >= kMaxParts) return Invalid(fmt::format("more than {} parts", kMaxParts));
    at += delimiter.size();
    if (body.substr(at, 2) == "--") break;  // the closing delimiter
    if (body.substr(at, 2) != "\r\n") return Invalid("a delimiter is not followed by CRLF");
    at += 2;
    const size_t headers_end = body.find("\r\n\r\n", at);
    if (headers_end == std::string_view::npos) return Invalid("a part without headers");
    const std::string_view headers = body.substr(at, headers_end - at);
    FormPart part;
    size_t line_start = 0;
    while (line_start < headers.size()) {
      size_t eol = headers.find("\r\n", line_start);
      if (eol == std::string_view::npos) eol = headers.size();
      const std::string_view line = headers.substr(line_start, eol - line_start);
      if (line.size() > 20 && strncasecmp(line.data(), "content-disposition:", 20) == 0) {
        part.name = Param(line, "name");
        part.filename = Param(line, "filename");
      }
      line_start = eol + 2;
    }
    const size_t content = headers_end + 4;
    const size_t next = body.find("\r\n" + delimiter, content);
    if (next == std::string_view::npos) return Invalid("a part is not closed by its boundary");
    const std::string_view bytes = body.substr(content, next - content);
    if (part.name.empty()) return Invalid("a part without a name");
    if (part.filename.empty()) {
      if (bytes.size() > kMaxFormFieldBytes)
        return Invalid(fmt::format("field {} is too long", part.name));
      part.value = std::string(bytes);
    } else {
      const std::string path = out_dir + "/" + RandomName();
      std::ofstream out(path, std::ios::binary);
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      part.size = static_cast<int64_t>(bytes.size());
      part.path = path;
      if (!out) {
        parts.push_back(std::move(part));  // removed with the others
        return UnavailableError("upload-write-failed", "cannot write a form part");
      }
    }
    parts.push_back(std::move(part));
    at = next + 2;
  }
  split.released = true;
  return std::move(parts);
}

}  // namespace handkin::api
