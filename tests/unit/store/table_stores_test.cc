// One store per table: what each promises about its rows, on a real SQLite file.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include "server/store/database.h"
#include "server/store/executor_task_store.h"
#include "server/store/file_store.h"
#include "server/store/hand_store.h"
#include "server/store/job_store.h"
#include "server/store/pose_store.h"
#include "server/store/posture_store.h"
#include "server/store/user_store.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

class TableStores : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(dir_.File("data/files"));
    db_ = Database::Open(dir_.File("data/handkin.db")).value();
    alice_ = UserStore(*db_).Create("alice", false).value().user.id;
    bob_ = UserStore(*db_).Create("bob", false).value().user.id;
  }
  // A temporary file with these bytes, as an upload leaves it.
  std::string Upload(const std::string& name, const std::string& bytes) {
    const std::string path = dir_.File(name);
    testing::WriteFile(path, bytes);
    return path;
  }

  testing::TempDir dir_;
  std::unique_ptr<Database> db_;
  std::string alice_, bob_;
};

TEST_F(TableStores, AHandIsVisibleToItsOwnerAndAdministratorsOnly) {
  HandStore hands(*db_);
  const Hand h =
      hands
          .Create(
              {.owner_id = alice_, .name = "left", .description = "", .reference_posture = "p00"})
          .value();
  EXPECT_EQ(h.reference_posture, "p00");
  EXPECT_TRUE(hands.Visible(h.id, {alice_, false}).ok());
  const StatusOr<Hand> other = hands.Visible(h.id, {bob_, false});
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.status().reason(), "hand-not-found");
  EXPECT_TRUE(hands.Visible(h.id, {bob_, true}).ok()) << "an administrator sees every hand";
  EXPECT_EQ(hands.ListVisible({bob_, false}, 10, 0).value().size(), 0u);
  ASSERT_TRUE(hands.Create({.owner_id = alice_, .name = "right"}).ok());
  const auto page = hands.ListVisible({alice_, false}, 1, 1).value();
  ASSERT_EQ(page.size(), 1u);
  EXPECT_EQ(page[0].name, "right") << "oldest first, paged by offset";
}

TEST_F(TableStores, APostureCollectsItsLabelsAndImageInOneRow) {
  const Hand h = HandStore(*db_).Create({.owner_id = alice_, .name = "h"}).value();
  FileStore files(*db_, dir_.File("data"));
  ASSERT_TRUE(files.Keep(Upload("l", "labels"), "aa", 6, 1.0).ok());
  ASSERT_TRUE(files.Keep(Upload("i", "image"), "bb", 5, 1.0).ok());
  PostureStore postures(*db_);
  ASSERT_TRUE(postures.PutImage(h.id, "p01", "bb", 2.0).ok());
  EXPECT_FALSE(postures.HasLabels(h.id, "p01").value());
  EXPECT_TRUE(postures.WithLabels(h.id).value().empty());
  ASSERT_TRUE(postures.PutLabels(h.id, "p01", "aa", "MC1:1", false, R"({"bones": {}})", 3.0).ok());
  const Posture p = postures.Get(h.id, "p01").value();
  ASSERT_TRUE(p.labels && p.image);
  EXPECT_EQ(p.labels->sha256, "aa");
  EXPECT_EQ(p.labels->size_bytes, 6);
  EXPECT_EQ(p.image->sha256, "bb");
  EXPECT_EQ(p.label_mapping, "MC1:1");
  EXPECT_EQ(p.updated_at, 3.0);
  EXPECT_EQ(postures.WithLabels(h.id).value().size(), 1u);
  ASSERT_TRUE(postures.SetIngestedPoints(h.id, "p01", R"({"MC1": 12})", 4.0).ok());
  EXPECT_NE(postures.Get(h.id, "p01").value().ingest.find("\"MC1\":12"), std::string::npos);
  // Its poses are counted on it.
  PoseStore poses(*db_);
  ASSERT_TRUE(poses.Put(h.id, {"p01", "MC1", "{}"}, "job1", 5.0).ok());
  ASSERT_TRUE(poses.Put(h.id, {"p01", "MC1", R"({"again": 1})"}, "job2", 6.0).ok());
  EXPECT_EQ(postures.Get(h.id, "p01").value().registered_bones, 1) << "a pose is replaced";
  EXPECT_EQ(poses.Get(h.id, "p01", "MC1").value().document, R"({"again": 1})");
  EXPECT_EQ(poses.Get(h.id, "p01", "PD5").status().reason(), "pose-not-found");
  // A posture's poses by bone, and no other posture's.
  ASSERT_TRUE(poses.Put(h.id, {"p02", "MC1", "{}"}, "job2", 7.0).ok());
  ASSERT_TRUE(poses.Put(h.id, {"p01", "MC2", "{}"}, "job2", 7.0).ok());
  const std::vector<PoseRow> p01 = poses.ListInPosture(h.id, "p01").value();
  ASSERT_EQ(p01.size(), 2u);
  EXPECT_EQ(p01[0].bone, "MC1");
  EXPECT_EQ(p01[0].document, R"({"again": 1})");
  EXPECT_EQ(p01[1].bone, "MC2");
  EXPECT_TRUE(poses.ListInPosture(h.id, "p03").value().empty());
}

TEST_F(TableStores, FilesAreSharedByContentAndCollectedWhenNothingRefersToThem) {
  const Hand h = HandStore(*db_).Create({.owner_id = alice_, .name = "h"}).value();
  FileStore files(*db_, dir_.File("data"));
  const std::string first = Upload("u1", "bytes"), second = Upload("u2", "bytes");
  ASSERT_TRUE(files.Keep(first, "cc", 5, 1.0).ok());
  ASSERT_TRUE(files.Keep(second, "cc", 5, 2.0).ok());
  EXPECT_FALSE(std::filesystem::exists(first));
  EXPECT_FALSE(std::filesystem::exists(second)) << "the same bytes are kept once";
  EXPECT_TRUE(std::filesystem::exists(files.PathOf("cc")));
  ASSERT_TRUE(files.Keep(Upload("u3", "other"), "dd", 5, 3.0).ok());
  ASSERT_TRUE(PostureStore(*db_).PutLabels(h.id, "p00", "cc", std::nullopt, true, "{}", 4.0).ok());
  const std::vector<std::string> dropped = files.DropUnreferenced().value();
  EXPECT_EQ(dropped, std::vector<std::string>{"dd"});
  EXPECT_TRUE(files.IsRecorded("cc").value());
  EXPECT_FALSE(files.IsRecorded("dd").value());
  files.RemoveBytes(dropped);
  EXPECT_FALSE(std::filesystem::exists(files.PathOf("dd")));
  // printf bytes | sha256sum
  EXPECT_EQ(FileStore::HashOf(files.PathOf("cc")),
            "277089d91c0bdf4f2e6862ba7e4a07605119431f5d13f726dd352b06f1b206a9");
  // Deleting the hand leaves its label map unreferenced.
  ASSERT_TRUE(HandStore(*db_).Delete(h.id).ok());
  EXPECT_EQ(files.DropUnreferenced().value(), std::vector<std::string>{"cc"});
  // A file without a row (a crash between rename and commit) goes at start; recorded ones
  // stay.
  ASSERT_TRUE(files.Keep(Upload("u4", "kept"), "ff", 4, 5.0).ok());
  testing::WriteFile(files.PathOf("ee"), "orphan");
  ASSERT_TRUE(files.RemoveUnrecorded().ok());
  EXPECT_FALSE(std::filesystem::exists(files.PathOf("ee")));
  EXPECT_FALSE(std::filesystem::exists(files.PathOf("cc"))) << "its row was dropped above";
  EXPECT_TRUE(std::filesystem::exists(files.PathOf("ff")));
}

// A posture uploaded with an image alone (issue 18): listed for registration into its image,
// its propagated label map kept like an upload while it has no labels of its own, dropped with
// its poses or when the lab's label map arrives.
TEST_F(TableStores, APropagatedLabelMapLivesUntilTheLabsOwnArrives) {
  const Hand h = HandStore(*db_).Create({.owner_id = alice_, .name = "h"}).value();
  FileStore files(*db_, dir_.File("data"));
  for (const char* sha : {"im", "pr", "lb"})
    ASSERT_TRUE(files.Keep(Upload(sha, sha), sha, 2, 1).ok());
  PostureStore postures(*db_);
  ASSERT_TRUE(postures.PutImage(h.id, "p01", "im", 2.0).ok());
  ASSERT_EQ(postures.ImageOnly(h.id).value().size(), 1u);
  ASSERT_TRUE(postures.SetPropagated(h.id, "p01", "pr", 3.0).ok());
  Posture p = postures.Get(h.id, "p01").value();
  ASSERT_TRUE(p.propagated.has_value());
  EXPECT_EQ(p.propagated->sha256, "pr");
  EXPECT_EQ(p.propagated->size_bytes, 2);
  EXPECT_EQ(files.DropUnreferenced().value(), std::vector<std::string>{"lb"})
      << "the propagated map is referenced";
  ASSERT_TRUE(files.Keep(Upload("lb2", "lb"), "lb", 2, 4.0).ok());
  ASSERT_TRUE(postures.ClearPropagated(h.id, std::string("p02"), 4.0).ok());
  EXPECT_TRUE(postures.Get(h.id, "p01").value().propagated) << "another posture's";
  ASSERT_TRUE(postures.PutLabels(h.id, "p01", "lb", std::nullopt, true, "{}", 5.0).ok());
  p = postures.Get(h.id, "p01").value();
  EXPECT_FALSE(p.propagated) << "the lab's label map replaces it";
  EXPECT_TRUE(postures.ImageOnly(h.id).value().empty());
  ASSERT_TRUE(postures.SetPropagated(h.id, "p01", "pr", 6.0).ok());
  EXPECT_FALSE(postures.Get(h.id, "p01").value().propagated)
      << "a posture with labels takes no propagated map (a registration that finished late)";
  EXPECT_EQ(files.DropUnreferenced().value(), std::vector<std::string>{"pr"});
  // Cleared for the whole hand (its poses went).
  ASSERT_TRUE(postures.PutImage(h.id, "p02", "im", 7.0).ok());
  ASSERT_TRUE(files.Keep(Upload("pr2", "pr"), "pr", 2, 7.0).ok());
  ASSERT_TRUE(postures.SetPropagated(h.id, "p02", "pr", 7.0).ok());
  ASSERT_TRUE(postures.ClearPropagated(h.id, std::nullopt, 8.0).ok());
  EXPECT_FALSE(postures.Get(h.id, "p02").value().propagated);
}

TEST_F(TableStores, ExecutorTasksRememberTheirArraysAndGoWithTheirJob) {
  NewJob queued;
  queued.kind = "registration";
  queued.owner_id = alice_;
  const Job job = JobStore(*db_).Enqueue(queued).value();
  ExecutorTaskStore tasks(*db_);
  EXPECT_TRUE(tasks.OfJob(job.id).value().empty());
  ExecutorTask a, b;
  a.task = 0, a.posture = "p01", a.inputs_key = "r|1";
  b.task = 1, b.posture = "p02", b.inputs_key = "r|2";
  ASSERT_TRUE(tasks.Insert(job.id, {a, b}, 1.0).ok());
  EXPECT_FALSE(tasks.Insert(job.id, {a}, 1.0).ok());  // one row per task
  ASSERT_TRUE(tasks.MarkSubmitted(job.id, {0, 1}, "41", 2.0).ok());
  ASSERT_TRUE(tasks.MarkSubmitted(job.id, {1}, "43", 3.0).ok());  // not pending: unchanged
  ASSERT_TRUE(tasks.MarkPending(job.id, {1}, 3.0).ok());
  ASSERT_TRUE(tasks.MarkSubmitted(job.id, {1}, "42", 3.0).ok());  // task 1 ran again
  ASSERT_TRUE(tasks.SetState(job.id, 0, "ingested", 4.0).ok());
  const std::vector<ExecutorTask> rows = tasks.OfJob(job.id).value();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].state, "ingested");
  EXPECT_TRUE(rows[0].Finished());
  EXPECT_EQ(rows[0].external_id, "41");
  EXPECT_EQ(rows[0].attempts, 1);
  EXPECT_EQ(rows[1].state, "submitted");
  EXPECT_EQ(rows[1].external_id, "42");
  EXPECT_EQ(rows[1].attempts, 2);
  EXPECT_EQ(rows[1].posture, "p02");
  EXPECT_FALSE(tasks.SetState(job.id, 1, "lost", 5.0).ok());  // not a state
  // The job ends with task 1 out: found once, then abandoned, then no longer found.
  EXPECT_TRUE(tasks.Abandoned(10).value().empty());
  ASSERT_TRUE(db_->Exec("UPDATE jobs SET state = 'failed'").ok());
  const auto abandoned = tasks.Abandoned(10).value();
  ASSERT_EQ(abandoned.size(), 1u);
  EXPECT_EQ(abandoned[0].job, job.id);
  EXPECT_EQ(abandoned[0].job_state, "failed");
  ASSERT_TRUE(tasks.MarkAbandoned(job.id, 6.0).ok());
  EXPECT_TRUE(tasks.Abandoned(10).value().empty());
  ASSERT_TRUE(tasks.SetState(job.id, 1, "ingested", 7.0).ok());  // abandoned stays abandoned
  EXPECT_EQ(tasks.OfJob(job.id).value()[1].state, "abandoned");
  EXPECT_EQ(tasks.OfJob(job.id).value()[0].state, "ingested");
  ASSERT_TRUE(db_->Exec("DELETE FROM jobs").ok());
  EXPECT_TRUE(tasks.OfJob(job.id).value().empty());
}

}  // namespace
}  // namespace handkin
