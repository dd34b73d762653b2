// What the server reads back from the shared folder (server/service/executor/shared_folder.h):
// only regular files of its own account, bounded, never through a link, never waiting on a
// FIFO; and job folders nobody else can write.
#include "server/service/executor/shared_folder.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>

#include "core/util/files.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

namespace fs = std::filesystem;

TEST(SharedFolder, OwnRegularFilesAreReadWhole) {
  testing::TempDir dir;
  ASSERT_TRUE(WriteFileAtomically(dir.File("r.json"), "{\"poses\": []}").ok());
  const auto text = ReadOwnFile(dir.File("r.json"), 100);
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  EXPECT_EQ(*text, "{\"poses\": []}");
  EXPECT_TRUE(IsRegularFile(dir.File("r.json")));
  EXPECT_EQ(ReadOwnFile(dir.File("none.json"), 100).status().reason(), "file-missing");
  EXPECT_EQ(ReadOwnFile(dir.File("r.json"), 5).status().reason(), "file-untrusted");  // too big
}

TEST(SharedFolder, LinksFifosAndFoldersAreNotRead) {
  testing::TempDir dir;
  testing::WriteFile(dir.File("secret"), "root:x:0:0");
  fs::create_symlink(dir.File("secret"), dir.File("link.json"));
  ASSERT_EQ(mkfifo(dir.File("fifo.json").c_str(), 0600), 0);
  fs::create_directory(dir.File("folder.json"));
  const auto start = std::chrono::steady_clock::now();
  for (const char* name : {"link.json", "fifo.json", "folder.json"}) {
    const auto text = ReadOwnFile(dir.File(name), 1 << 20);
    EXPECT_FALSE(text.ok()) << name;
    EXPECT_EQ(text.status().reason(), "file-untrusted") << name;
    EXPECT_EQ(TailOfOwnFile(dir.File(name), 100), "") << name;
    EXPECT_FALSE(IsRegularFile(dir.File(name))) << name;
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));  // no FIFO wait
}

TEST(SharedFolder, TheTailIsTheEndWithControlCharactersBlanked) {
  testing::TempDir dir;
  testing::WriteFile(dir.File("task.err"), std::string(5000, 'a') + "boom\x1b[31m\nlast line\n\n");
  const std::string tail = TailOfOwnFile(dir.File("task.err"), 20);
  EXPECT_EQ(tail, "oom [31m\nlast line");  // the last 20 bytes
}

TEST(SharedFolder, AJobFolderIsPrivateAndNobodyElsesIsAccepted) {
  testing::TempDir dir;
  const std::string job = dir.File("handkin-1");
  ASSERT_TRUE(MakePrivateFolder(job).ok());
  struct stat st {};
  ASSERT_EQ(stat(job.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  EXPECT_TRUE(MakePrivateFolder(job).ok());  // an earlier attempt's, still private
  // Made by somebody else's hand first: writable by others, or a link to elsewhere.
  const std::string open_one = dir.File("handkin-2");
  fs::create_directory(open_one);
  fs::permissions(open_one, fs::perms::all);
  EXPECT_EQ(MakePrivateFolder(open_one).reason(), "shared-dir-unusable");
  fs::create_directory_symlink(job, dir.File("handkin-3"));
  EXPECT_EQ(MakePrivateFolder(dir.File("handkin-3")).reason(), "shared-dir-unusable");
  EXPECT_EQ(MakePrivateFolder(dir.File("missing/handkin-4")).reason(), "shared-dir-unusable");
}

TEST(WriteFileAtomically, WritesWholeFilesWithTheirModeAndLeavesNoTemporaryFile) {
  testing::TempDir dir;
  ASSERT_TRUE(WriteFileAtomically(dir.File("run.sh"), "#!/bin/sh\n", 0700).ok());
  ASSERT_TRUE(WriteFileAtomically(dir.File("run.sh"), "#!/bin/sh\nexit 0\n", 0700).ok());
  EXPECT_EQ(testing::ReadFile(dir.File("run.sh")), "#!/bin/sh\nexit 0\n");
  EXPECT_EQ(fs::status(dir.File("run.sh")).permissions() & fs::perms::all, fs::perms::owner_all);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);
  const Status s = WriteFileAtomically(dir.File("no/such/folder/x"), "x");
  EXPECT_EQ(s.reason(), "file-write-failed");
}

}  // namespace
}  // namespace handkin
