// The service as a client meets it: the real `handkin serve` on loopback, a real SQLite file,
// the phantom's NIfTI files uploaded over HTTP.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "core/geometry/rotation.h"
#include "core/hand/label_mapping.h"
#include "core/hand/topology.h"
#include "core/io/pose_json.h"
#include "core/phantom/truth_json.h"
#include "core/registration/label_propagation.h"
#include "core/volume/volume.h"
#include "server/store/database.h"
#include "server/store/point_store.h"
#include "tests/support/headless_browser.h"
#include "tests/support/osim_checks.h"
#include "tests/support/server_process.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

using testing::HttpResult;
using testing::ServerProcess;

// A small phantom shared by the tests: 3 postures of the middle finger's bones.
class Service : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    phantom_ = new testing::TempDir;
    const auto r = testing::RunHandkin(
        "phantom --quiet --postures 3 --voxel 0.5 --seed 2 "
        "--bones MC3,PP3,PM3,PD3 --out " +
        phantom_->File("h"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { delete phantom_; }
  static std::string PhantomFile(const std::string& name) { return phantom_->File("h/" + name); }

  void SetUp() override {
    data_ = dir_.File("data");
    alice_ = testing::AddUser(data_, "alice");
    bob_ = testing::AddUser(data_, "bob");
    server_ = std::make_unique<ServerProcess>(data_, "--lease-seconds 5");
  }

  std::string CreateHand(const std::string& token) {
    const HttpResult r = server_->Request("POST", "/v1/hands", token,
                                          R"({"name": "phantom", "reference_posture": "p00"})");
    EXPECT_EQ(r.status, 201) << r.body;
    return r.Json()["id"].get<std::string>();
  }

  void UploadAll(const std::string& hand) {
    for (const char* p : {"p00", "p01", "p02", "p03"}) {
      for (const char* kind : {"labels", "image"}) {
        const HttpResult r =
            server_->Upload("/v1/hands/" + hand + "/postures/" + p + "/" + kind, alice_,
                            PhantomFile(std::string(p) + "_" + kind + ".nii.gz"));
        ASSERT_EQ(r.status, 200) << p << " " << kind << ": " << r.body;
      }
    }
  }

  // POST .../registrations; the job's id (the test fails unless it was accepted).
  std::string StartRegistration(const std::string& hand, const std::string& body) {
    const HttpResult r =
        server_->Request("POST", "/v1/hands/" + hand + "/registrations", alice_, body);
    EXPECT_EQ(r.status, 202) << r.body;
    return r.Json().value("id", "");
  }

  // Polls a job until it ends; its last state.
  nlohmann::json Wait(const std::string& job, double seconds = 300) {
    return testing::WaitForJob(*server_, alice_, job, seconds);
  }

  // The document as the server sent it, checked against its JSON Schema in docs/schemas/
  // (scripts/check-schema.py): what docs/design.md promises is what a client gets.
  void ExpectFollowsSchema(const nlohmann::json& document, const std::string& schema) {
    const std::string file = dir_.File(schema + ".document.json");
    testing::WriteFile(file, document.dump());
    const std::string out = dir_.File(schema + ".check.log");
    const std::string command = fmt::format(
        "python3 {0}/scripts/check-schema.py {0}/docs/schemas/{1}.schema.json {2} >{3} 2>&1",
        HANDKIN_SOURCE_DIR, schema, file, out);
    EXPECT_EQ(std::system(command.c_str()), 0) << schema << ":\n" << testing::ReadFile(out);
  }

  static testing::TempDir* phantom_;
  testing::TempDir dir_;
  std::string data_, alice_, bob_;
  std::unique_ptr<ServerProcess> server_;
};
testing::TempDir* Service::phantom_ = nullptr;

TEST_F(Service, UploadRegisterFitDownload) {
  EXPECT_EQ(server_->Request("GET", "/healthz").status, 200);
  const std::string hand = CreateHand(alice_);
  UploadAll(hand);

  const HttpResult posture = server_->Request("GET", "/v1/hands/" + hand + "/postures/p01", alice_);
  ASSERT_EQ(posture.status, 200);
  EXPECT_GT(posture.Json()["ingest"]["bones"]["PP3"].get<int>(), 1000);
  EXPECT_EQ(posture.Json()["image"]["sha256"].get<std::string>().size(), 64u);

  const HttpResult started = server_->Request("POST", "/v1/hands/" + hand + "/registrations",
                                              alice_, R"({"repeats": 30})");
  ASSERT_EQ(started.status, 202) << started.body;
  const std::string job = started.Json()["id"];
  EXPECT_EQ(started.headers.at("location"), "/v1/jobs/" + job);
  const nlohmann::json done = Wait(job);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["postures"], 3);
  EXPECT_EQ(done["progress"]["done"], done["progress"]["total"]);
  // Three postures are too few for a bone to be "flagged in most" of them (five at least).
  ASSERT_TRUE(done["result"]["flagged_bones"].is_array()) << done.dump();
  EXPECT_TRUE(done["result"]["flagged_bones"].empty()) << done.dump();
  // Every upload was ingested: point counts per bone on the posture, the points stored under
  // the content hashes of the posture's label map and image.
  for (int i = 0; i < 200; ++i) {
    bool all = true;
    for (const auto& p :
         server_->Request("GET", "/v1/hands/" + hand + "/postures", alice_).Json()["postures"])
      all = all && p["ingest"].contains("points") && !p["image"].is_null();
    if (all) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (const auto& p :
       server_->Request("GET", "/v1/hands/" + hand + "/postures", alice_).Json()["postures"]) {
    EXPECT_GE(p["ingest"]["points"]["PP3"].get<int>(), 2000) << p.dump();
    EXPECT_TRUE(
        std::filesystem::exists(PointSetPath(data_, p["labels"]["sha256"], p["image"]["sha256"])))
        << p["name"];
  }

  const nlohmann::json poses =
      server_->Request("GET", "/v1/hands/" + hand + "/poses", alice_).Json();
  ASSERT_EQ(poses["poses"].size(), 12u);  // 3 postures x 4 bones
  ExpectFollowsSchema(done, "job");
  ExpectFollowsSchema(poses, "pose");

  const HttpResult fit = server_->Request("POST", "/v1/hands/" + hand + "/models", alice_,
                                          R"({"preset": "complex", "bootstrap_resamples": 50})");
  ASSERT_EQ(fit.status, 202) << fit.body;
  const nlohmann::json fitted = Wait(fit.Json()["id"]);
  ASSERT_EQ(fitted["state"], "succeeded") << fitted.dump();
  const std::string model_id = fitted["result"]["model"];
  const HttpResult model = server_->Request("GET", "/v1/models/" + model_id, alice_);
  ASSERT_EQ(model.status, 200);
  const nlohmann::json m = model.Json();
  EXPECT_EQ(m["hand"], hand);
  ExpectFollowsSchema(fitted, "job");
  ExpectFollowsSchema(m, "model");
  int fitted_joints = 0;
  for (const auto& j : m["joints"]) fitted_joints += j["fitted"].get<bool>();
  // MCP3, PIP3 and DIP3: the bones uploaded. Every bone has a pose in every posture (p01's
  // PD3 is a fallback from a cluster too small to be a pose), so DIP3 has its three postures.
  EXPECT_EQ(fitted_joints, 3);
  // The report, as JSON, CSV and HTML.
  const HttpResult report =
      server_->Request("GET", "/v1/models/" + model_id + "/report?format=json", alice_);
  ASSERT_EQ(report.status, 200) << report.body;
  EXPECT_EQ(report.Json()["postures"].size(), 12u);
  const HttpResult csv =
      server_->Request("GET", "/v1/models/" + model_id + "/report?format=csv", alice_);
  EXPECT_EQ(csv.headers.at("content-type"), "text/csv; charset=utf-8");
  EXPECT_EQ(csv.body.rfind("section,name,posture,field,value\n", 0), 0u);
  const HttpResult html =
      server_->Request("GET", "/v1/models/" + model_id + "/report?format=html", alice_);
  EXPECT_EQ(html.headers.at("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(html.body.find("<svg"), std::string::npos);
  // The picture of the hand from the reference label map: the four bones in two views, made
  // once and kept beside the bundles.
  EXPECT_NE(html.body.find("<figure><svg"), std::string::npos);
  EXPECT_NE(html.body.find("<title>PD3</title>"), std::string::npos);
  EXPECT_EQ(html.body.find("<title>PP2</title>"), std::string::npos);
  std::filesystem::path kept;
  for (const auto& e : std::filesystem::directory_iterator(data_ + "/exports"))
    if (e.path().string().find(".figure-v1.svg") != std::string::npos) kept = e.path();
  ASSERT_FALSE(kept.empty());
  const auto made = std::filesystem::last_write_time(kept);
  EXPECT_EQ(server_->Request("GET", "/v1/models/" + model_id + "/report?format=html", alice_).body,
            html.body);
  EXPECT_EQ(std::filesystem::last_write_time(kept), made);  // served from the file
  EXPECT_EQ(server_->Request("GET", "/v1/models/" + model_id + "/report?format=xml", alice_).status,
            400);
  // The .osim bundle: a zip with the model, which passes the structural checks, and a mesh
  // for each of the four bones; built once, then served from the store.
  const HttpResult osim = server_->Request("GET", "/v1/models/" + model_id + "/osim", alice_);
  ASSERT_EQ(osim.status, 200) << osim.body;
  EXPECT_EQ(osim.headers.at("content-type"), "application/zip");
  EXPECT_NE(osim.headers.at("content-disposition").find(".osim.zip"), std::string::npos);
  const std::string zip_path = dir_.File("bundle.zip");
  testing::WriteFile(zip_path, osim.body);
  ASSERT_EQ(osim.body.rfind("PK", 0), 0u) << osim.body.size() << " " << osim.body.substr(0, 200);
  const auto entries = testing::ReadZip(zip_path);
  const std::string folder = "handkin_" + model_id + "/";
  ASSERT_TRUE(entries.count(folder + "handkin_" + model_id + ".osim")) << entries.size();
  std::set<std::string> files;
  for (const auto& [name, bytes] : entries)
    if (name.rfind(folder, 0) == 0) files.insert(name.substr(folder.size()));
  for (const char* bone : {"MC3", "PP3", "PM3", "PD3"})
    EXPECT_TRUE(files.count(fmt::format("Geometry/{}.vtp", bone))) << bone;
  const auto problems =
      testing::ValidateOsim(entries.at(folder + "handkin_" + model_id + ".osim"), &files);
  EXPECT_TRUE(problems.empty()) << ::testing::PrintToString(problems);
  EXPECT_EQ(server_->Request("GET", "/v1/models/" + model_id + "/osim", alice_).body, osim.body);
  EXPECT_EQ(server_->Request("GET", "/v1/models/" + model_id + "/osim", bob_).status, 404);
  // Forward kinematics from the model: flexing PIP3 by 40 degrees turns PM3 by 40 degrees.
  const HttpResult fk = server_->Request("POST", "/v1/models/" + model_id + "/pose", alice_,
                                         R"({"coordinates": {"PIP3_flexion": 40}})");
  ASSERT_EQ(fk.status, 200) << fk.body;
  // Only the bones the model knows (the four scanned), every number finite.
  EXPECT_EQ(fk.Json()["poses"].size(), 4u) << fk.body;
  ExpectFollowsSchema(fk.Json(), "pose");
  for (const auto& pose : fk.Json()["poses"]) {
    if (pose["bone"] != "PM3") continue;
    const double w = pose["quaternion"][0].get<double>();
    EXPECT_NEAR(2 * std::acos(std::min(1.0, std::abs(w))) * 180 / M_PI, 40, 1e-6);
  }
  EXPECT_EQ(server_
                ->Request("POST", "/v1/models/" + model_id + "/pose", alice_,
                          R"({"coordinates": {"PIP9_flexion": 40}})")
                .status,
            400);
  EXPECT_EQ(server_
                ->Request("POST", "/v1/models/" + model_id + "/pose", alice_,
                          R"({"coordinates": {"PIP3_flexion": 1e308}})")
                .status,
            400)
      << "no hand turns a joint by 1e308 degrees";
  // Review: discard a pose, then take it back with its first cluster.
  const std::string review = "/v1/hands/" + hand + "/poses/p02/PD3";
  HttpResult reviewed = server_->Request("PUT", review, alice_, R"({"discard": true})");
  ASSERT_EQ(reviewed.status, 200) << reviewed.body;
  EXPECT_EQ(reviewed.Json()["status"], "discarded");
  reviewed = server_->Request("PUT", review, alice_, R"({"cluster": 0})");
  EXPECT_EQ(reviewed.Json()["status"], "reviewed");
  // Bone names match without regard to case, as everywhere.
  EXPECT_EQ(
      server_->Request("PUT", "/v1/hands/" + hand + "/poses/p02/pd3", alice_, R"({"cluster": 0})")
          .status,
      200);
  EXPECT_EQ(server_->Request("PUT", review, alice_, R"({"cluster": 99})").status, 400);
  EXPECT_EQ(
      server_
          ->Request("PUT", "/v1/hands/" + hand + "/poses/p02/PD9", alice_, R"({"discard": true})")
          .status,
      404);
  // Bob sees none of it.
  EXPECT_EQ(server_->Request("PUT", review, bob_, R"({"discard": true})").status, 404);
  EXPECT_EQ(server_->Request("GET", "/v1/models/" + model_id, bob_).status, 404);
  EXPECT_EQ(server_->Request("GET", "/v1/jobs/" + job, bob_).status, 404);
}

// Poses are derived from stored files and a reference: replacing a posture's file drops its
// poses, replacing the reference's drops them all, and registering against another
// reference registers every posture again - no fit ever mixes old and new.
TEST_F(Service, StalePosesAreDroppedAndRegisteredAgain) {
  const std::string hand = CreateHand(alice_);
  UploadAll(hand);
  const auto poses = [&] {
    return server_->Request("GET", "/v1/hands/" + hand + "/poses", alice_).Json()["poses"].size();
  };
  ASSERT_EQ(Wait(StartRegistration(hand, R"({"repeats": 20})"))["state"], "succeeded");
  ASSERT_EQ(poses(), 12u);
  const HttpResult again = server_->Upload("/v1/hands/" + hand + "/postures/p02/labels", alice_,
                                           PhantomFile("p02_labels.nii.gz"));
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.Json()["registered_bones"], 0);
  EXPECT_EQ(poses(), 8u) << "p02's four poses were computed from the replaced label map";
  nlohmann::json done = Wait(StartRegistration(hand, R"({"repeats": 20})"));
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["postures"], 1) << "only p02 is registered again";
  EXPECT_EQ(poses(), 12u);
  // Another reference: every other posture again.
  done = Wait(StartRegistration(hand, R"({"repeats": 20, "reference_posture": "p01"})"));
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["postures"], 3);
  EXPECT_EQ(poses(), 12u) << "p00, p02, p03 against p01";
  // The reference's image replaced: nothing of the old registration is left.
  ASSERT_EQ(server_
                ->Upload("/v1/hands/" + hand + "/postures/p01/image", alice_,
                         PhantomFile("p01_image.nii.gz"))
                .status,
            200);
  EXPECT_EQ(poses(), 0u);
}

// Segment one posture (issue 18): the reference uploaded with its label map and image, the
// other postures with their images alone. One registration finds their bones in the images,
// gives each a propagated label map to download, and a corrected label map uploaded for one of
// them replaces its propagated map and registers it again from the labels.
TEST_F(Service, PosturesUploadedWithAnImageAloneAreRegisteredIntoIt) {
  const std::string hand = CreateHand(alice_);
  const std::string postures = "/v1/hands/" + hand + "/postures/";
  const auto put = [&](const std::string& p, const std::string& kind) {
    const HttpResult r =
        server_->Upload(postures + p + "/" + kind, alice_, PhantomFile(p + "_" + kind + ".nii.gz"));
    EXPECT_EQ(r.status, 200) << p << " " << kind << ": " << r.body;
    return r;
  };
  put("p00", "labels");
  put("p01", "image");
  put("p02", "image");
  put("p03", "labels");
  put("p03", "image");
  // Without the reference's image nothing can find p01's bones: refused when asked.
  HttpResult refused =
      server_->Request("POST", "/v1/hands/" + hand + "/registrations", alice_, "{}");
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_EQ(refused.Json()["reason"], "reference-image-missing") << refused.body;
  put("p00", "image");

  // Polled as a script would: the labelled posture, then the images' searches, in one count.
  const std::string job = StartRegistration(hand, "{}");
  nlohmann::json done;
  double fraction = 0;
  for (int i = 0; i < 1500; ++i) {  // 300 s, as Wait allows
    done = server_->Request("GET", "/v1/jobs/" + job, alice_).Json();
    const nlohmann::json& p = done["progress"];
    if (p["total"].get<int64_t>() > 0) {
      const double now = p["done"].get<double>() / p["total"].get<double>();
      EXPECT_GE(now, fraction) << "progress went back: " << p.dump();
      fraction = now;
    }
    if (done["state"] != "queued" && done["state"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["postures"], 3) << done.dump();
  EXPECT_EQ(done["result"]["from_images"], 2) << done.dump();
  ExpectFollowsSchema(done, "job");

  // The poses found in the images, against the phantom's truth.
  const PhantomTruth truth = ReadPhantomTruth(PhantomFile("truth.json")).value();
  const auto truth_of = [&](const std::string& posture, Bone bone) {
    for (const TruthPosture& t : truth.postures)
      if (t.name == posture) return t.poses[Index(bone)];
    ADD_FAILURE() << "no truth for " << posture;
    return RigidTransform();
  };
  const nlohmann::json poses =
      server_->Request("GET", "/v1/hands/" + hand + "/poses", alice_).Json()["poses"];
  ASSERT_EQ(poses.size(), 12u) << poses.dump();
  int from_image = 0;
  for (const nlohmann::json& doc : poses) {
    const PoseRecord pose = PoseRecordFromJson(doc).value();
    const bool imaged =
        std::find(pose.notes.begin(), pose.notes.end(), "from-image") != pose.notes.end();
    EXPECT_EQ(imaged, pose.posture != "p03") << doc.dump();
    from_image += imaged;
    if (pose.status != PoseStatus::kOk) continue;
    // The issue's bound for what is not flagged (5 deg) for the small distal phalanx, the
    // segmented postures' accuracy for the rest.
    const RigidTransform t = truth_of(pose.posture, pose.bone);
    EXPECT_LT(RadToDeg(AngDist(pose.motion.rotation, t.rotation)),
              pose.bone == Bone::kPD3 ? 5.0 : 2.0)
        << doc.dump();
  }
  EXPECT_EQ(from_image, 8);

  // p01's propagated label map: NIfTI on p01's grid, each bone where the phantom has it.
  const nlohmann::json p01 = server_->Request("GET", postures + "p01", alice_).Json();
  ASSERT_TRUE(p01["propagated_labels"].is_object()) << p01.dump();
  EXPECT_TRUE(p01["labels"].is_null());
  const HttpResult propagated =
      server_->Request("GET", postures + "p01/labels?propagated=1", alice_);
  ASSERT_EQ(propagated.status, 200) << propagated.body;
  EXPECT_NE(propagated.headers.at("content-disposition").find("p01_propagated_labels.nii.gz"),
            std::string::npos);
  const std::string file = dir_.File("p01_propagated.nii.gz");
  testing::WriteFile(file, propagated.body);
  const LabelVolume carried = ReadLabelVolume(file, {.require_all_bones = false}).value();
  const LabelVolume drawn =
      ReadLabelVolume(PhantomFile("p01_labels.nii.gz"), {.require_all_bones = false}).value();
  const auto dice = DiceByBone(carried, drawn);
  for (Bone b : {Bone::kMC3, Bone::kPP3, Bone::kPM3, Bone::kPD3}) {
    ASSERT_TRUE(dice[Index(b)].has_value()) << NameOf(b);
    EXPECT_GT(*dice[Index(b)], b == Bone::kPD3 ? 0.6 : 0.75) << NameOf(b);
  }
  // What there is not: p03's own labels leave nothing propagated, p01 has no upload.
  HttpResult missing = server_->Request("GET", postures + "p03/labels?propagated=1", alice_);
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(missing.Json()["reason"], "propagated-labels-missing");
  missing = server_->Request("GET", postures + "p01/labels", alice_);
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(missing.Json()["reason"], "labels-missing");
  EXPECT_EQ(server_->Request("GET", postures + "p01/labels?propagated=maybe", alice_).status, 400);
  EXPECT_EQ(server_->Request("GET", postures + "p01/labels?propagated=1", bob_).status, 404);
  const HttpResult own = server_->Request("GET", postures + "p03/labels", alice_);
  ASSERT_EQ(own.status, 200);
  EXPECT_EQ(own.body, testing::ReadFile(PhantomFile("p03_labels.nii.gz")));
  EXPECT_NE(own.headers.at("content-disposition").find("p03_labels.nii.gz"), std::string::npos);

  // A person discards p02's PD3: its propagated map, drawn with the old pose, is dropped and
  // drawn again from the reviewed poses by a registration the review queued - without PD3.
  const auto propagated_of = [&](const std::string& posture) {
    const HttpResult r =
        server_->Request("GET", postures + posture + "/labels?propagated=1", alice_);
    EXPECT_EQ(r.status, 200) << r.body;
    const std::string path = dir_.File(posture + "_propagated_again.nii.gz");
    testing::WriteFile(path, r.body);
    return ReadLabelVolume(path, {.require_all_bones = false}).value();
  };
  const LabelVolume before_review = propagated_of("p02");
  ASSERT_GT(before_review.voxel_counts[Index(Bone::kPD3)], 0);
  const HttpResult reviewed = server_->Request("PUT", "/v1/hands/" + hand + "/poses/p02/PD3",
                                               alice_, R"({"discard": true})");
  ASSERT_EQ(reviewed.status, 200) << reviewed.body;
  EXPECT_TRUE(
      server_->Request("GET", postures + "p02", alice_).Json()["propagated_labels"].is_null());
  nlohmann::json redrawn;
  for (int i = 0; i < 1500; ++i) {  // 300 s, as Wait allows
    redrawn = server_->Request("GET", postures + "p02", alice_).Json();
    if (redrawn["propagated_labels"].is_object()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_TRUE(redrawn["propagated_labels"].is_object()) << redrawn.dump();
  const LabelVolume after_review = propagated_of("p02");
  EXPECT_EQ(after_review.voxel_counts[Index(Bone::kPD3)], 0);
  // The other bones as before (a neighbour may take the voxels PD3 contested).
  for (Bone b : {Bone::kMC3, Bone::kPP3, Bone::kPM3}) {
    EXPECT_GE(after_review.voxel_counts[Index(b)], before_review.voxel_counts[Index(b)])
        << NameOf(b);
    EXPECT_LE(after_review.voxel_counts[Index(b)], before_review.voxel_counts[Index(b)] * 1.01)
        << NameOf(b);
  }

  // The lab corrects p01: its label map replaces the propagated one, and p01 is registered
  // again (a job of its own, queued by the upload) from the labels.
  const nlohmann::json corrected = put("p01", "labels").Json();
  EXPECT_TRUE(corrected["propagated_labels"].is_null()) << corrected.dump();
  EXPECT_EQ(corrected["registered_bones"], 0);
  nlohmann::json again;
  for (int i = 0; i < 1500; ++i) {  // 300 s, as Wait allows
    again = server_->Request("GET", postures + "p01", alice_).Json();
    if (again["registered_bones"] == 4) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(again["registered_bones"], 4) << again.dump();
  for (const nlohmann::json& doc :
       server_->Request("GET", "/v1/hands/" + hand + "/poses", alice_).Json()["poses"]) {
    if (doc["posture"] != "p01") continue;
    const PoseRecord pose = PoseRecordFromJson(doc).value();
    EXPECT_EQ(std::find(pose.notes.begin(), pose.notes.end(), "from-image"), pose.notes.end())
        << doc.dump();
  }
  EXPECT_EQ(server_->Request("GET", postures + "p01/labels?propagated=1", alice_).status, 404);
}

TEST_F(Service, AuthenticationAndOwnership) {
  const std::string hand = CreateHand(alice_);
  HttpResult r = server_->Request("GET", "/v1/hands");
  EXPECT_EQ(r.status, 401);
  EXPECT_EQ(r.headers["content-type"], "application/problem+json");
  EXPECT_EQ(r.Json()["type"], "https://handkin.dev/problems/token-missing");
  EXPECT_EQ(server_->Request("GET", "/v1/hands", "hk_wrong").status, 401);
  EXPECT_EQ(server_->Request("GET", "/v1/hands/" + hand, bob_).status, 404);
  EXPECT_EQ(server_->Request("DELETE", "/v1/hands/" + hand, bob_).status, 404);
  EXPECT_EQ(server_->Request("GET", "/v1/hands", bob_).Json()["hands"].size(), 0u);
  EXPECT_EQ(server_->Request("GET", "/v1/hands", alice_).Json()["hands"].size(), 1u);
  const std::string admin = testing::AddUser(data_, "root", true);
  EXPECT_EQ(server_->Request("GET", "/v1/hands/" + hand, admin).status, 200);
}

TEST_F(Service, ListsPaginate) {
  std::set<std::string> created;
  for (int i = 0; i < 3; ++i) created.insert(CreateHand(alice_));
  const nlohmann::json first = server_->Request("GET", "/v1/hands?page_size=2", alice_).Json();
  ASSERT_EQ(first["hands"].size(), 2u);
  ASSERT_TRUE(first["next_page_token"].is_string());
  const nlohmann::json second = server_
                                    ->Request("GET",
                                              "/v1/hands?page_size=2&page_token=" +
                                                  first["next_page_token"].get<std::string>(),
                                              alice_)
                                    .Json();
  ASSERT_EQ(second["hands"].size(), 1u);
  EXPECT_TRUE(second["next_page_token"].is_null());
  std::set<std::string> seen;
  for (const auto* page : {&first, &second})
    for (const auto& h : (*page)["hands"]) seen.insert(h["id"].get<std::string>());
  EXPECT_EQ(seen, created);
  EXPECT_EQ(server_->Request("GET", "/v1/hands?page_token=zz", alice_).status, 400);
}

TEST_F(Service, BadInputGetsProblemsAndChangesNothing) {
  const std::string hand = CreateHand(alice_);
  const std::string postures = "/v1/hands/" + hand + "/postures";
  testing::WriteFile(dir_.File("junk.nii"), std::string(400, 'x'));
  testing::WriteFile(dir_.File("empty"), "");
  struct Case {
    std::string method, target, body;
    int status;
    std::string type;
  };
  const std::vector<Case> cases = {
      {"POST", "/v1/hands", "{not json", 400, "json-malformed"},
      {"POST", "/v1/hands", R"({"name": 5})", 400, "hand-invalid"},
      {"POST", "/v1/hands", R"([1, 2])", 400, "json-malformed"},
      {"GET", "/v1/hands?page_size=0", "", 400, "query-invalid"},
      {"GET", "/v1/nowhere", "", 404, "route-not-found"},
      {"PATCH", "/v1/hands", "", 405, "method-not-allowed"},
      {"POST", "/v1/hands/" + hand + "/models", R"({"preset": "huge"})", 400, "preset-unknown"},
      {"POST", "/v1/hands/" + hand + "/models", R"({"joint_types": {"XY1": "1a"}})", 400,
       "fit-options-invalid"},
      {"POST", "/v1/hands/" + hand + "/models", "{}", 409, "poses-missing"},
      {"POST", "/v1/hands/" + hand + "/registrations", "{}", 409, "reference-posture-missing"},
      {"GET", "/v1/jobs/nope", "", 404, "job-not-found"},
  };
  for (const Case& c : cases) {
    const HttpResult r = server_->Request(c.method, c.target, alice_, c.body);
    EXPECT_EQ(r.status, c.status) << c.method << " " << c.target << ": " << r.body;
    EXPECT_EQ(r.Json()["type"], "https://handkin.dev/problems/" + c.type) << r.body;
  }
  // Uploads: wrong bytes, an empty body, a bad posture name, an image on the wrong grid.
  EXPECT_EQ(server_->Upload(postures + "/p00/labels", alice_, dir_.File("junk.nii")).Json()["type"],
            "https://handkin.dev/problems/volume-wrong-magic");
  EXPECT_EQ(server_->Upload(postures + "/p00/labels", alice_, dir_.File("empty")).status, 400);
  EXPECT_EQ(
      server_->Upload(postures + "/p..0/labels", alice_, PhantomFile("p00_labels.nii.gz")).status,
      200);  // dots are fine in names...
  EXPECT_EQ(
      server_->Upload(postures + "/p%2F0/labels", alice_, PhantomFile("p00_labels.nii.gz")).status,
      400);  // ...slashes are not
  ASSERT_EQ(
      server_->Upload(postures + "/p01/labels", alice_, PhantomFile("p01_labels.nii.gz")).status,
      200);
  const HttpResult wrong_grid =
      server_->Upload(postures + "/p01/image", alice_, PhantomFile("p02_image.nii.gz"));
  EXPECT_EQ(wrong_grid.status, 400) << wrong_grid.body;
  EXPECT_EQ(wrong_grid.Json()["type"], "https://handkin.dev/problems/image-grid-mismatch");

  // A checksum that does not match the body.
  EXPECT_EQ(server_
                ->Upload(postures + "/p05/labels?sha256=" + std::string(64, '0'), alice_,
                         PhantomFile("p00_labels.nii.gz"))
                .Json()["type"],
            "https://handkin.dev/problems/upload-checksum-mismatch");
  // Nothing of the refused uploads was kept.
  const nlohmann::json list = server_->Request("GET", postures, alice_).Json();
  ASSERT_EQ(list["postures"].size(), 2u);  // p..0 and p01
  EXPECT_TRUE(list["postures"][1]["image"].is_null());
  auto db = Database::Open(data_ + "/handkin.db").value();
  EXPECT_EQ(db->IntegrityCheck().value(), "ok");
}

TEST_F(Service, JobsSurviveAKilledServer) {
  const std::string hand = CreateHand(alice_);
  UploadAll(hand);
  const std::string job = StartRegistration(hand, R"({"repeats": 100})");
  // Kill it mid-registration: after the first posture's poses are stored, before the last.
  nlohmann::json seen;
  for (int i = 0; i < 400; ++i) {
    seen = server_->Request("GET", "/v1/jobs/" + job, alice_).Json();
    if (seen["state"] == "running" && seen["progress"]["done"].get<int>() >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ASSERT_EQ(seen["state"], "running") << seen.dump();
  server_->Kill();
  // A new server takes the job over once its lease has run out, and finishes it once.
  server_ = std::make_unique<ServerProcess>(data_, "--lease-seconds 5");
  const nlohmann::json done = Wait(job);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["attempts"].get<int>(), 2);
  const nlohmann::json poses =
      server_->Request("GET", "/v1/hands/" + hand + "/poses", alice_).Json();
  EXPECT_EQ(poses["poses"].size(), 12u);  // none lost, none twice
  server_->Terminate();
  auto db = Database::Open(data_ + "/handkin.db").value();
  EXPECT_EQ(db->IntegrityCheck().value(), "ok");
}

TEST_F(Service, SigtermHandsRunningJobsBack) {
  const std::string hand = CreateHand(alice_);
  UploadAll(hand);
  const std::string job = StartRegistration(hand, R"({"repeats": 100})");
  for (int i = 0; i < 400; ++i) {
    if (server_->Request("GET", "/v1/jobs/" + job, alice_).Json()["state"] == "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  EXPECT_EQ(server_->Terminate(), 0);  // a clean exit
  auto db = Database::Open(data_ + "/handkin.db").value();
  EXPECT_EQ(db->IntegrityCheck().value(), "ok");
  Statement s = db->Prepare("SELECT state, attempts FROM jobs WHERE id = ?");
  s.Bind(1, job);
  ASSERT_TRUE(s.Step().value());
  // Queued again without an attempt spent (or finished, had it been that quick).
  if (s.Text(0) == "queued") {
    EXPECT_EQ(s.Int(1), 0);
  } else {
    EXPECT_EQ(s.Text(0), "succeeded");
  }
  db.reset();
  server_ = std::make_unique<ServerProcess>(data_, "--lease-seconds 5");
  EXPECT_EQ(Wait(job)["state"], "succeeded");
}

TEST_F(Service, UploadsLargerThanTheMemoryLimitStreamToDisk) {
  // A 288 MB label map (uncompressed NIfTI) against a server that reads whole only uploads
  // under 16 MB: the body goes to disk as it arrives, and the server stays far below it.
  server_ = std::make_unique<ServerProcess>(data_, "--full-validation-limit-mb 16");
  const std::string hand = CreateHand(alice_);
  Grid grid;
  grid.dims = {800, 600, 600};
  grid.index_to_scanner = Eigen::Matrix4d::Identity();
  grid.index_to_scanner.topLeftCorner<3, 3>() *= 0.38;
  {
    std::vector<uint8_t> labels(static_cast<size_t>(grid.VoxelCount()), 0);
    labels[12345] = 4;
    ASSERT_TRUE(WriteNifti<uint8_t>(dir_.File("big.nii"), grid, labels).ok());
  }
  const int64_t before_kb = testing::PeakRssKb(server_->pid());
  const HttpResult r =
      server_->Upload("/v1/hands/" + hand + "/postures/p00/labels", alice_, dir_.File("big.nii"));
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.Json()["ingest"]["validated"], "header");
  EXPECT_EQ(r.Json()["labels"]["size_bytes"].get<int64_t>(),
            static_cast<int64_t>(std::filesystem::file_size(dir_.File("big.nii"))));
  const int64_t peak_kb = testing::PeakRssKb(server_->pid());
  RecordProperty("server_peak_rss_kb", std::to_string(peak_kb));
  EXPECT_LT(peak_kb, 64 * 1024) << "before the upload: " << before_kb << " kB";
  EXPECT_EQ(r.Json()["labels"]["sha256"].get<std::string>().size(), 64u);
}

TEST_F(Service, DescribesItselfAndServesTheWebForm) {
  const HttpResult doc = server_->Request("GET", "/openapi.json");
  ASSERT_EQ(doc.status, 200);
  const nlohmann::json api = doc.Json();
  EXPECT_EQ(api["openapi"], "3.0.3");
  for (const char* path :
       {"/v1/hands", "/v1/hands/{hand}/postures/{posture}/labels", "/v1/hands/{hand}/registrations",
        "/v1/jobs/{job}", "/v1/hands/{hand}/models", "/v1/models/{model}"}) {
    EXPECT_TRUE(api["paths"].contains(path)) << path;
  }
  EXPECT_TRUE(api["paths"]["/v1/jobs/{job}"].contains("delete"));
  const HttpResult form = server_->Request("GET", "/");
  ASSERT_EQ(form.status, 200);
  EXPECT_EQ(form.headers.at("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(form.body.find("/v1/hands"), std::string::npos);
  EXPECT_NE(form.body.find("type=\"file\""), std::string::npos);
  for (const char* path :
       {"/v1/models/{model}/osim", "/v1/hands/{hand}/mocap", "/v1/models/{model}/comparison"}) {
    EXPECT_TRUE(api["paths"].contains(path)) << path;
  }
  // The page as a browser runs it: headless Chromium loads it from the server, its script
  // runs without a console error, and every section is there.
  const std::string log = dir_.File("chromium.log"), dom = dir_.File("dom.html");
  const std::string command = fmt::format(
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --no-first-run "
      "--user-data-dir={} --enable-logging=stderr --v=0 --dump-dom http://127.0.0.1:{}/ >{} 2>{}",
      dir_.File("profile"), server_->port(), dom, log);
  ASSERT_EQ(std::system(command.c_str()), 0) << testing::ReadFile(log);
  const std::string console = testing::ReadFile(log);
  EXPECT_EQ(console.find("Uncaught"), std::string::npos) << console;
  const std::string page = testing::ReadFile(dom);
  for (const char* id : {"id=\"token\"", "id=\"files\"", "id=\"regProgress\"", "id=\"preset\"",
                         "id=\"mocapFile\""}) {
    EXPECT_NE(page.find(id), std::string::npos) << id;
  }
}

TEST_F(Service, EveryKindOfBadVolumeIsRefusedAndNothingKept) {
  const std::string hand = CreateHand(alice_);
  // Volumes made bad the ways docs/design.md lists, each from a good uncompressed label map.
  const Grid grid = testing::ObliqueGrid({24, 20, 16});
  std::vector<uint8_t> labels(static_cast<size_t>(grid.VoxelCount()), 0);
  labels[100] = 4;
  const std::string good = dir_.File("good.nii");
  ASSERT_TRUE(WriteNifti<uint8_t>(good, grid, labels).ok());
  const std::string bytes = testing::ReadFile(good);
  auto variant = [&](const std::string& name, auto patch) {
    const std::string path = dir_.File(name);
    testing::WriteFile(path, bytes);
    patch(path);
    return path;
  };
  std::vector<float> fractional(static_cast<size_t>(grid.VoxelCount()), 0.5f);
  ASSERT_TRUE(WriteNifti<float>(dir_.File("fractional.nii"), grid, fractional).ok());
  testing::WriteFile(dir_.File("truncated.nii"), bytes.substr(0, bytes.size() / 2));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {dir_.File("truncated.nii"), "volume-truncated"},
      {dir_.File("fractional.nii"), "labels-not-integer"},
      {variant("4d.nii",
               [](const std::string& p) {
                 testing::Patch<int16_t>(p, 40, 4);
                 testing::Patch<int16_t>(p, 48, 2);
               }),
       "volume-not-3d"},
      {variant("huge.nii", [](const std::string& p) { testing::Patch<int16_t>(p, 42, 30000); }),
       "volume-too-large"},
      {variant("flat.nii",
               [](const std::string& p) {
                 testing::Patch<float>(p, 80, 0.0f);
                 testing::Patch<int16_t>(p, 252, 0);  // no sform: the spacing decides
                 testing::Patch<int16_t>(p, 254, 0);
               }),
       "volume-"},
  };
  for (const auto& [path, type] : cases) {
    const HttpResult r =
        server_->Upload("/v1/hands/" + hand + "/postures/p00/labels", alice_, path);
    EXPECT_EQ(r.status, 400) << path << ": " << r.body;
    EXPECT_NE(r.Json().value("type", "").find("https://handkin.dev/problems/" + type),
              std::string::npos)
        << path << ": " << r.body;
  }
  EXPECT_EQ(
      server_->Request("GET", "/v1/hands/" + hand + "/postures", alice_).Json()["postures"].size(),
      0u);
  EXPECT_TRUE(std::filesystem::is_empty(data_ + "/files"));
  EXPECT_TRUE(std::filesystem::is_empty(data_ + "/tmp"));
}

TEST_F(Service, TheWebFormsMultipartUpload) {
  const std::string hand = CreateHand(alice_);
  const std::string boundary = "----handkinTestBoundary7MA4YWxk";
  auto part = [&](const std::string& name, const std::string& filename, const std::string& bytes) {
    std::string p = "--" + boundary + "\r\nContent-Disposition: form-data; name=\"" + name + "\"";
    if (!filename.empty()) p += "; filename=\"" + filename + "\"\r\nContent-Type: application/gzip";
    return p + "\r\n\r\n" + bytes + "\r\n";
  };
  const std::string body =
      part("posture", "", "p01") +
      part("labels", "p01_labels.nii.gz", testing::ReadFile(PhantomFile("p01_labels.nii.gz"))) +
      part("image", "p01_image.nii.gz", testing::ReadFile(PhantomFile("p01_image.nii.gz"))) + "--" +
      boundary + "--\r\n";
  const HttpResult r = server_->Request("POST", "/v1/hands/" + hand + "/postures", alice_, body,
                                        "multipart/form-data; boundary=" + boundary);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.Json()["name"], "p01");
  EXPECT_FALSE(r.Json()["labels"].is_null());
  EXPECT_FALSE(r.Json()["image"].is_null());
  // The same bytes by PUT land on the same content address.
  // (with the checksum it should have, which is accepted)
  const HttpResult put = server_->Upload("/v1/hands/" + hand + "/postures/p02/labels?sha256=" +
                                             r.Json()["labels"]["sha256"].get<std::string>(),
                                         alice_, PhantomFile("p01_labels.nii.gz"));
  ASSERT_EQ(put.status, 200) << put.body;
  EXPECT_EQ(put.Json()["labels"]["sha256"], r.Json()["labels"]["sha256"]);
  // Malformed forms.
  EXPECT_EQ(server_->Request("POST", "/v1/hands/" + hand + "/postures", alice_, "x", "text/plain")
                .Json()["type"],
            "https://handkin.dev/problems/multipart-invalid");
  EXPECT_EQ(server_
                ->Request("POST", "/v1/hands/" + hand + "/postures", alice_,
                          part("posture", "", "p03") + "--" + boundary + "--\r\n",
                          "multipart/form-data; boundary=" + boundary)
                .status,
            400);
}

TEST_F(Service, OversizedBodiesAre413) {
  server_ = std::make_unique<ServerProcess>(data_, "--upload-limit-mb 1");
  const std::string hand = CreateHand(alice_);
  // curl, as labs upload: it announces the size and waits for the go-ahead (100-continue),
  // so it hears the 413 instead of writing into a closed connection.
  testing::WriteFile(dir_.File("big.json"), std::string(2 << 20, ' '));
  auto curl = [&](const std::string& args, const std::string& path) {
    const std::string out = dir_.File("curl.out");
    const std::string command = fmt::format(
        "curl -s -o {} -w '%{{http_code}}' -H 'Authorization: Bearer {}' {} "
        "http://127.0.0.1:{}{} > {}.code",
        out, alice_, args, server_->port(), path, out);
    EXPECT_EQ(std::system(command.c_str()), 0);
    return std::make_pair(testing::ReadFile(out + ".code"), testing::ReadFile(out));
  };
  const auto json = curl(
      "-H 'Content-Type: application/json' --data-binary @" + dir_.File("big.json"), "/v1/hands");
  EXPECT_EQ(json.first, "413");
  const auto upload =
      curl("-T " + PhantomFile("p00_image.nii.gz"), "/v1/hands/" + hand + "/postures/p00/image");
  EXPECT_EQ(upload.first, "413");
  EXPECT_NE(upload.second.find("too-large"), std::string::npos) << upload.second;
  // Nothing was kept, and the server still answers.
  EXPECT_EQ(
      server_->Request("GET", "/v1/hands/" + hand + "/postures", alice_).Json()["postures"].size(),
      0u);
}

TEST_F(Service, SlowClientsAreCutOff) {
  server_ = std::make_unique<ServerProcess>(data_, "--read-timeout-seconds 1");
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::socket socket(ioc);
  // The clock starts before the connection: the server's timer starts when it accepts, so a
  // client descheduled between connecting and writing (a loaded CI machine) must not make
  // the wait look shorter than the timeout.
  const auto start = std::chrono::steady_clock::now();
  socket.connect(
      {boost::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(server_->port())});
  boost::asio::write(socket, boost::asio::buffer(std::string("GET /healthz HTTP/1.1\r\n")));
  char byte;
  boost::system::error_code ec;
  socket.read_some(boost::asio::buffer(&byte, 1), ec);  // blocks until the server gives up
  EXPECT_EQ(ec, boost::asio::error::eof);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GT(waited, 0.8);
  EXPECT_LT(waited, 5.0);
  EXPECT_EQ(server_->Request("GET", "/healthz").status, 200);  // others are still served
}

TEST_F(Service, CancellingAJob) {
  const std::string hand = CreateHand(alice_);
  UploadAll(hand);
  const std::string job = StartRegistration(hand, R"({"repeats": 100})");
  const HttpResult cancel = server_->Request("DELETE", "/v1/jobs/" + job, alice_);
  ASSERT_EQ(cancel.status, 200) << cancel.body;
  EXPECT_EQ(Wait(job)["state"], "cancelled");
  EXPECT_EQ(server_->Request("DELETE", "/v1/jobs/" + job, alice_).status, 409);
}

}  // namespace
}  // namespace handkin

namespace handkin {
namespace {

// Issue 7 through the API: marker files up, segment poses at once, a fit of Section II-F's
// MoCap joint set as a job, and the comparison of two models' residuals - which grow when the
// markers slide more over their bones.
TEST_F(Service, MotionCaptureUploadFitAndComparison) {
  testing::TempDir phantoms;
  for (const char* artefact : {"0.3", "6"}) {
    const auto r = testing::RunHandkin(fmt::format(
        "phantom --quiet --truth-only --postures 19 --seed 3 --skin-artefact-mm {} --out {}",
        artefact, phantoms.File(artefact)));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  std::map<std::string, std::string> models;
  for (const char* artefact : {"0.3", "6"}) {
    const std::string hand = CreateHand(alice_);
    const std::string mocap = "/v1/hands/" + hand + "/mocap";
    const HttpResult up = server_->Upload(mocap + "?reference_frame=1", alice_,
                                          phantoms.File(std::string(artefact) + "/mocap.trc"));
    ASSERT_EQ(up.status, 200) << up.body;
    EXPECT_EQ(up.Json()["segments"].size(), 17u);  // the palm is one segment
    EXPECT_EQ(up.Json()["postures"].size(), 19u);
    EXPECT_EQ(up.Json()["markers"], 51);
    // Bad files and bad frames are refused and the recording stays as it was.
    const std::string junk = dir_.File("junk.trc");
    testing::WriteFile(junk, "PathFileType\t4\t(X/Y/Z)\tjunk.trc\nnonsense\n");
    HttpResult bad = server_->Upload(mocap, alice_, junk);
    EXPECT_EQ(bad.status, 400);
    EXPECT_NE(bad.Json()["type"].get<std::string>().find("mocap-invalid"), std::string::npos);
    bad = server_->Upload(mocap + "?frames=2,999", alice_,
                          phantoms.File(std::string(artefact) + "/mocap.trc"));
    EXPECT_EQ(bad.status, 400) << bad.body;
    EXPECT_EQ(server_->Upload(mocap + "?frames=2,x", alice_, junk).status, 400);
    const HttpResult got = server_->Request("GET", mocap, alice_);
    ASSERT_EQ(got.status, 200);
    EXPECT_EQ(got.Json()["sha256"], up.Json()["sha256"]);
    EXPECT_EQ(got.Json()["poses"].size(), 19u * 19u);
    EXPECT_EQ(server_->Request("GET", mocap, bob_).status, 404);

    const HttpResult fit =
        server_->Request("POST", "/v1/hands/" + hand + "/models", alice_, R"({"source": "mocap"})");
    ASSERT_EQ(fit.status, 202) << fit.body;
    const nlohmann::json done = Wait(fit.Json()["id"]);
    ASSERT_EQ(done["state"], "succeeded") << done.dump();
    models[artefact] = done["result"]["model"];
    const nlohmann::json m =
        server_->Request("GET", "/v1/models/" + models[artefact], alice_).Json();
    EXPECT_EQ(m["source"], "mocap");
    for (const auto& j : m["joints"]) {
      if (j["name"] == "CMC1") {
        EXPECT_EQ(j["type"], "2na");
      }
      if (j["name"] == "IMC3") {
        EXPECT_FALSE(j["fitted"].get<bool>());
      }
    }
  }
  EXPECT_EQ(server_
                ->Request("POST", "/v1/hands/" + CreateHand(alice_) + "/models", alice_,
                          R"({"source": "mocap"})")
                .status,
            409);  // no recording yet

  const std::string url = "/v1/models/" + models["0.3"] + "/comparison?mocap=" + models["6"];
  const HttpResult c = server_->Request("GET", url, alice_);
  ASSERT_EQ(c.status, 200) << c.body;
  const nlohmann::json comparison = c.Json();
  ASSERT_EQ(comparison["comparisons"].size(), 4u);
  const auto& joints_rot = comparison["comparisons"][0];
  EXPECT_EQ(joints_rot["residuals"], "single joints");
  EXPECT_GT(joints_rot["mocap"]["mean"].get<double>(), joints_rot["mri"]["mean"].get<double>());
  EXPECT_LT(joints_rot["p"].get<double>(), 0.05);
  EXPECT_TRUE(joints_rot["significant"].get<bool>());
  EXPECT_EQ(comparison["joints"].size(), 15u);
  const HttpResult html = server_->Request("GET", url + "&format=html", alice_);
  EXPECT_EQ(html.headers.at("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(html.body.find("<svg"), std::string::npos);
  const HttpResult report = server_->Request(
      "GET", "/v1/models/" + models["0.3"] + "/report?format=html&mocap=" + models["6"], alice_);
  ASSERT_EQ(report.status, 200) << report.body;
  EXPECT_NE(report.body.find("MRI versus motion capture"), std::string::npos);
  // A MoCap model has no segmentation to mesh: its bundle is refused with a reason.
  const HttpResult osim = server_->Request("GET", "/v1/models/" + models["6"] + "/osim", alice_);
  EXPECT_EQ(osim.status, 409);
  EXPECT_NE(osim.Json()["type"].get<std::string>().find("osim-needs-mri"), std::string::npos);
  EXPECT_EQ(server_->Request("GET", url, bob_).status, 404);
  EXPECT_EQ(
      server_
          ->Request("GET", "/v1/models/" + models["0.3"] + "/comparison?mocap=" + models["0.3"],
                    alice_)
          .status,
      400)
      << "a model compared with itself";
  EXPECT_EQ(server_->Request("GET", "/v1/models/" + models["0.3"] + "/comparison", alice_).status,
            400);
}

}  // namespace
}  // namespace handkin

namespace handkin {
namespace {

// The web form as a person uses it, in a real browser (headless Chromium over the DevTools
// Protocol): token, a new hand, the files chosen in the file input and uploaded, registration
// and fitting with their progress bars run to the end, the model shown, the bundle fetched.
TEST_F(Service, TheWebFormDrivenInABrowser) {
  testing::HeadlessBrowser browser(dir_.File("chromium"));
  browser.Open(fmt::format("http://127.0.0.1:{}/", server_->port()));
  const auto field = [&](const char* id) {
    return browser.Evaluate(fmt::format("document.getElementById('{}').textContent", id));
  };
  browser.Evaluate(
      fmt::format("document.getElementById('token').value = '{}'; saveToken()", alice_));
  browser.Evaluate("document.getElementById('handName').value = 'from the browser'");
  const std::string hand =
      browser.Evaluate("createHand().then(() => document.getElementById('hand').value)");
  ASSERT_EQ(hand.size(), 32u) << field("error");
  EXPECT_EQ(server_->Request("GET", "/v1/hands/" + hand, alice_).Json()["name"],
            "from the browser");

  // A mapping typed once for the hand (the phantom's values, other structures allowed).
  browser.Evaluate(
      fmt::format("document.getElementById('mapping').value = '{}'; "
                  "document.getElementById('otherBackground').checked = true",
                  LabelMapping::Default().ToString()));
  browser.Evaluate("useMapping()");
  EXPECT_EQ(field("error"), "");
  EXPECT_EQ(server_->Request("GET", "/v1/hands/" + hand, alice_).Json()["label_mapping"],
            LabelMapping::Default().ToString() + ";other=background");
  EXPECT_NE(field("mappingInfo").get<std::string>().find("0 postures read again"),
            std::string::npos)
      << field("mappingInfo");
  browser.Evaluate(
      "document.getElementById('mapping').value = ''; "
      "document.getElementById('otherBackground').checked = false");

  // The lab's label table, names as its tool writes them ("Left index proximal phalanx"),
  // for the phantom's values: set for the hand, matched, shown; the uploads then read by it.
  std::string table = "# ITK-SnAP Label Description File\n    0 0 0 0 0 0 0 \"Clear Label\"\n";
  const char* fingers[] = {"", "thumb", "index", "middle finger", "ring", "little"};
  for (const BoneInfo& b : AllBones()) {
    const std::string code(b.name);
    const char* kind = code[0] == 'M'   ? "metacarpal"
                       : code[1] == 'P' ? "proximal phalanx"
                       : code[1] == 'M' ? "middle phalanx"
                                        : "distal phalanx";
    table += fmt::format("  {} 1 2 3 1 1 1 \"Left {} {}\"\n", b.default_label,
                         fingers[code[2] - '0'], kind);
  }
  testing::WriteFile(dir_.File("labels.txt"), table);
  browser.SetFiles("#labelTable", {dir_.File("labels.txt")});
  browser.Evaluate("useLabelTable()");
  EXPECT_EQ(field("error"), "");
  EXPECT_NE(field("tableInfo").get<std::string>().find("Left index proximal phalanx = PP2"),
            std::string::npos)
      << field("tableInfo");
  EXPECT_EQ(server_->Request("GET", "/v1/hands/" + hand, alice_).Json()["label_mapping"],
            LabelMapping::Default().ToString());

  std::vector<std::string> files;
  for (const char* p : {"p00", "p01", "p02", "p03"})
    for (const char* kind : {"labels", "image"})
      files.push_back(PhantomFile(std::string(p) + "_" + kind + ".nii.gz"));
  browser.SetFiles("#files", files);
  browser.Evaluate("uploadAll()");
  EXPECT_EQ(field("error"), "");
  EXPECT_EQ(field("upStatus"), "done");
  EXPECT_EQ(browser.Evaluate("document.getElementById('postures').rows.length"), 5);  // + header
  for (const auto& p :
       server_->Request("GET", "/v1/hands/" + hand + "/postures", alice_).Json()["postures"]) {
    EXPECT_FALSE(p["labels"].is_null()) << p["name"];
    EXPECT_FALSE(p["image"].is_null()) << p["name"];
  }

  browser.Evaluate("startJob('registrations', {})");
  EXPECT_EQ(field("regStatus").get<std::string>().rfind("succeeded", 0), 0u) << field("regStatus");
  EXPECT_EQ(browser.Evaluate(
                "(b => b.value > 0 && b.value === b.max)(document.getElementById('regProgress'))"),
            true);
  EXPECT_EQ(server_->Request("GET", "/v1/hands/" + hand + "/poses", alice_).Json()["poses"].size(),
            12u);

  browser.Evaluate("document.getElementById('preset').value = 'complex'; startFit()");
  EXPECT_EQ(field("fitStatus").get<std::string>().rfind("succeeded", 0), 0u) << field("fitStatus");
  const std::string model = browser.Evaluate("document.getElementById('model').innerHTML");
  EXPECT_NE(model.find("DoF"), std::string::npos) << model;
  EXPECT_NE(model.find("<td>PIP3</td>"), std::string::npos) << model;
  EXPECT_NE(model.find("Download the OpenSim bundle"), std::string::npos);
  EXPECT_EQ(browser.Evaluate("document.getElementById('viewer').getAttribute('href')"),
            "/v1/models/" + browser.Evaluate("mriModel").get<std::string>() + "/viewer");
  EXPECT_EQ(browser.Evaluate("fetch('/v1/models/' + mriModel + '/osim', {headers: headers()})"
                             ".then(r => r.status + ' ' + r.headers.get('content-type'))"),
            "200 application/zip");
  // Motion capture of the same postures (the phantom's mocap.trc), fitted and compared.
  browser.SetFiles("#mocapFile", {PhantomFile("mocap.trc")});
  browser.Evaluate("uploadMocap()");
  EXPECT_EQ(field("mocapStatus").get<std::string>().rfind("succeeded", 0), 0u)
      << field("mocapStatus") << field("error");
  const std::string comparison =
      browser.Evaluate("document.getElementById('comparison').innerHTML");
  EXPECT_NE(comparison.find("MRI versus motion capture"), std::string::npos) << comparison;
  EXPECT_NE(comparison.find("<svg"), std::string::npos);
  EXPECT_EQ(field("error"), "");
}

}  // namespace
}  // namespace handkin
