// Test helpers: a fresh directory per test, removed afterwards; running the handkin binary.
#pragma once

#include <filesystem>
#include <string>

namespace handkin::testing {

class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `handkin <args>` (args are passed through a shell; quote as needed).
CommandResult RunHandkin(const std::string& args);

// Writes bytes to a file.
void WriteFile(const std::string& path, const std::string& bytes);
std::string ReadFile(const std::string& path);

}  // namespace handkin::testing
