// multipart/form-data bodies split by SplitMultipart, as the web form's uploads are: the
// input's first line (up to 70 bytes before a '\n') is the boundary parameter of the content
// type, the rest the body, streamed to a file first as the server does. Whatever the body,
// the split refuses it or returns its parts; either way no file is left behind in the
// output directory except those it returns (a leak of temporary files is a bug: they stay
// until a restart), and every file part's file holds exactly its size.
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "api/multipart.h"
#include "tests/fuzz/fuzz_checks.h"

namespace {

using handkin::fuzz::Check;
using handkin::fuzz::Fail;

constexpr const char* kBodyName = "body";
constexpr const char* kDefaultBoundary = "b0undary";

std::string& Dir() {
  static std::string dir;
  return dir;
}

std::vector<std::string> Entries(const std::string& dir) {
  std::vector<std::string> names;
  DIR* d = opendir(dir.c_str());
  if (!d) Fail("cannot list the temporary directory", std::strerror(errno));
  while (const dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name != "." && name != "..") names.push_back(name);
  }
  closedir(d);
  return names;
}

void RemoveDir() {
  if (Dir().empty()) return;
  for (const std::string& name : Entries(Dir())) unlink((Dir() + "/" + name).c_str());
  rmdir(Dir().c_str());
}

// A directory of this process's own: under $HANDKIN_FUZZ_TMP (scripts/fuzz.sh's, removed
// afterwards even when a crash skipped the atexit handler), else /dev/shm (no disk I/O per
// run), else /tmp.
const std::string& OutDir() {
  if (Dir().empty()) {
    const char* given = std::getenv("HANDKIN_FUZZ_TMP");
    for (const char* base : {given, "/dev/shm", "/tmp"}) {
      if (!base || !*base) continue;
      std::string templ = std::string(base) + "/handkin-multipart-fuzz-XXXXXX";
      if (mkdtemp(templ.data())) {
        Dir() = templ;
        break;
      }
    }
    if (Dir().empty()) Fail("cannot create a temporary directory", std::strerror(errno));
    std::atexit(RemoveDir);
  }
  return Dir();
}

void WriteBody(const std::string& path, std::string_view body) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) Fail("cannot write the body file", std::strerror(errno));
  if (!body.empty() && std::fwrite(body.data(), 1, body.size(), f) != body.size())
    Fail("cannot write the body file", std::strerror(errno));
  if (std::fclose(f) != 0) Fail("cannot write the body file", std::strerror(errno));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input = handkin::fuzz::AsText(data, size);
  // The boundary as the server would take it from the content type (quoted or a token);
  // without a usable first line, a fixed one and the whole input as the body.
  std::string boundary = kDefaultBoundary;
  std::string_view body = input;
  const size_t newline = input.substr(0, 71).find('\n');
  if (newline != std::string_view::npos) {
    const auto parsed = handkin::api::MultipartBoundary("multipart/form-data; boundary=" +
                                                        std::string(input.substr(0, newline)));
    if (parsed.ok()) {
      boundary = *parsed;
      body = input.substr(newline + 1);
    }
  }

  const std::string& dir = OutDir();
  const std::string body_file = dir + "/" + kBodyName;
  WriteBody(body_file, body);
  const auto parts = handkin::api::SplitMultipart(body_file, boundary, dir);
  if (parts.ok()) {
    handkin::fuzz::Say("SplitMultipart", std::to_string(parts->size()) + " part(s), boundary " +
                                             handkin::ValidUtf8(boundary));
    for (const handkin::api::FormPart& part : *parts) {
      Check(!part.name.empty(), "a part has a name");
      if (part.filename.empty()) {
        Check(part.path.empty(), "a text field has no file");
        Check(part.value.size() <= handkin::api::kMaxFormFieldBytes, "a text field within 64 KiB");
        continue;
      }
      Check(part.path.rfind(dir + "/", 0) == 0, "a file part is written into out_dir", part.path);
      struct stat st {};
      Check(stat(part.path.c_str(), &st) == 0, "a file part's file exists", part.path);
      Check(st.st_size == part.size, "a file part's file holds its size", part.path);
      Check(part.size >= 0 && static_cast<size_t>(part.size) <= body.size(),
            "a file part is no larger than the body");
      Check(unlink(part.path.c_str()) == 0, "a file part's file can be removed", part.path);
    }
  } else {
    handkin::fuzz::CheckRefusal(parts.status(), "SplitMultipart");
  }
  for (const std::string& name : Entries(dir)) {
    if (name == kBodyName) continue;
    unlink((dir + "/" + name).c_str());  // so that the next input starts clean
    Fail(parts.ok() ? "a file left in out_dir that no part names"
                    : "a refused body left a file in out_dir",
         name);
  }
  return 0;
}
