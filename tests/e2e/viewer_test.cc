// The model viewer in a real browser (issue 17): headless Chromium (software WebGL) loads
// GET /v1/models/{id}/viewer for a model fitted through the service to a whole phantom hand.
// The page shows the bones (pixels of bone colour where the hand projects), its forward
// kinematics agree with the API's, a slider moves its own finger and no other, a posture shows
// its measured poses, and nothing is logged as an error. A screenshot of the viewer and of the
// HTML report is kept in test-artifacts/ (the README's pictures come from there).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "core/fitting/model.h"
#include "core/io/model_json.h"
#include "core/kinematics/joint_type.h"
#include "tests/support/headless_browser.h"
#include "tests/support/server_process.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

using testing::HttpResult;

class Viewer : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = dir_.File("data");
    alice_ = testing::AddUser(data_, "alice");
    server_ = std::make_unique<testing::ServerProcess>(data_, "");
  }

  nlohmann::json Wait(const std::string& job) { return testing::WaitForJob(*server_, alice_, job); }

  // A whole phantom hand of 9 postures (enough for the axes' uncertainty) made, uploaded,
  // registered and fitted; the model's id.
  std::string FittedModel() {
    const auto made = testing::RunHandkin(
        "phantom --quiet --postures 8 --voxel 0.76 --acq-voxel 0.76 --seed 4 --no-mocap --out " +
        dir_.File("h"));
    EXPECT_EQ(made.exit_code, 0) << made.err;
    const HttpResult hand = server_->Request(
        "POST", "/v1/hands", alice_, R"({"name": "viewer phantom", "reference_posture": "p00"})");
    EXPECT_EQ(hand.status, 201) << hand.body;
    const std::string id = hand.Json()["id"];
    for (int p = 0; p <= 8; ++p)
      for (const char* kind : {"labels", "image"}) {
        const HttpResult r =
            server_->Upload(fmt::format("/v1/hands/{}/postures/p{:02}/{}", id, p, kind), alice_,
                            dir_.File(fmt::format("h/p{:02}_{}.nii.gz", p, kind)));
        EXPECT_EQ(r.status, 200) << r.body;
      }
    const HttpResult reg =
        server_->Request("POST", "/v1/hands/" + id + "/registrations", alice_, "{}");
    EXPECT_EQ(reg.status, 202) << reg.body;
    EXPECT_EQ(Wait(reg.Json()["id"])["state"], "succeeded");
    const HttpResult fit = server_->Request("POST", "/v1/hands/" + id + "/models", alice_,
                                            R"({"preset": "complex", "bootstrap_resamples": 50})");
    EXPECT_EQ(fit.status, 202) << fit.body;
    const nlohmann::json done = Wait(fit.Json()["id"]);
    EXPECT_EQ(done["state"], "succeeded") << done.dump();
    return done["result"].value("model", "");
  }

  // A box of canvas pixels around bones (x0, y0, x1, y1) at their current pose.
  nlohmann::json BoxOf(testing::HeadlessBrowser& b, const std::vector<std::string>& bones) {
    return b.Evaluate(
        fmt::format("(() => {{ const boxes = {}.map(n => handkinViewer.boneScreenBox(n)); return ["
                    "Math.min(...boxes.map(x => x[0])), Math.min(...boxes.map(x => x[1])), "
                    "Math.max(...boxes.map(x => x[2])), Math.max(...boxes.map(x => x[3]))]; }})()",
                    nlohmann::json(bones).dump()));
  }

  static std::filesystem::path Artifacts() {
    const std::filesystem::path dir = std::filesystem::current_path() / "test-artifacts";
    std::filesystem::create_directories(dir);
    return dir;
  }

  testing::TempDir dir_;
  std::string data_, alice_;
  std::unique_ptr<testing::ServerProcess> server_;
};

TEST_F(Viewer, DrawsTheModelMovesItByItsOwnKinematicsAndShowsPostures) {
  const std::string model_id = FittedModel();
  ASSERT_EQ(model_id.size(), 32u);
  const nlohmann::json model = server_->Request("GET", "/v1/models/" + model_id, alice_).Json();

  testing::HeadlessBrowser browser(dir_.File("chromium"));
  browser.SetViewport(1280, 800);
  const std::string base = fmt::format("http://127.0.0.1:{}", server_->port());
  browser.Open(base + "/");  // the web form keeps the token for the origin
  browser.Evaluate(fmt::format("localStorage.setItem('handkin-token', '{}')", alice_));
  browser.Open(base + "/v1/models/" + model_id + "/viewer");
  // Ready within a minute, or the reason (a module that failed to load never sets the handle).
  const nlohmann::json ready = browser.Evaluate(
      "new Promise(resolve => { const until = Date.now() + 60000; const wait = () => "
      "window.handkinViewer ? handkinViewer.ready.then(() => resolve('ready'), "
      "e => resolve('failed: ' + e)) : Date.now() > until ? resolve('no viewer: ' + "
      "JSON.stringify(window.viewerErrors)) : setTimeout(wait, 50); wait(); })");
  ASSERT_EQ(ready, "ready") << browser.Evaluate("document.getElementById('status').textContent");
  EXPECT_EQ(browser.Evaluate("JSON.stringify(window.viewerErrors)"), "[]");
  EXPECT_EQ(browser.Evaluate("Object.keys(handkinViewer.state.bones).length"), 19);
  EXPECT_NE(browser.Evaluate("document.title").get<std::string>().find("viewer phantom"),
            std::string::npos);

  // Not blank: the hand's projection holds pixels of bone colour.
  std::vector<std::string> all;
  for (const auto& b : model["bones"]) all.push_back(b["name"]);
  const nlohmann::json hand_box = BoxOf(browser, all);
  const nlohmann::json whole =
      browser.Evaluate(fmt::format("handkinViewer.countPixels({})", hand_box.dump()));
  EXPECT_GT(whole["bone"].get<double>(), 0.05 * whole["total"].get<double>()) << whole.dump();
  EXPECT_GT(whole["bone"].get<int>(), 5000) << whole.dump();

  // The page's forward kinematics is the API's, to 1e-6 mm, for 10 random coordinate sets
  // within the fitted ranges.
  std::mt19937 rng(7);
  for (int set = 0; set < 10; ++set) {
    nlohmann::json degrees = nlohmann::json::object();
    for (const auto& j : model["joints"]) {
      if (!j["fitted"].get<bool>()) continue;
      for (const auto& c : j["coordinates"]) {
        std::uniform_real_distribution<double> in(c["range_deg"][0], c["range_deg"][1]);
        degrees[c["name"].get<std::string>()] = in(rng);
      }
    }
    const nlohmann::json check =
        browser.Evaluate(fmt::format("handkinViewer.checkAgainstApi({})", degrees.dump()));
    EXPECT_EQ(check["bones"], 19) << check.dump();
    EXPECT_LT(check["translation_mm"].get<double>(), 1e-6) << check.dump();
    EXPECT_LT(check["rotation"].get<double>(), 1e-9) << check.dump();
  }

  // Every axis with an uncertainty carries its 95 % cone, both halves.
  int uncertain = 0;
  for (const auto& j : model["joints"])
    if (j["fitted"].get<bool>())
      for (const auto& a : j["axes"])
        uncertain += a.contains("uncertainty") && a["uncertainty"].is_object() &&
                     a["uncertainty"]["direction_deg_95"].get<double>() > 0;
  EXPECT_GT(uncertain, 0);
  EXPECT_EQ(browser.Evaluate("handkinViewer.state.axisFrames.reduce((n, f) => n + "
                             "f.frame.children.filter(o => o.name.endsWith(' cone')).length, 0)"),
            2 * uncertain);

  // Each axis is drawn in its own frame: the first turns with the parent bone, the last with
  // the child (Motion = R1 R2 ...), checked against the API's bone poses at the last set.
  {
    nlohmann::json degrees = nlohmann::json::object();
    for (const auto& j : model["joints"])
      if (j["fitted"].get<bool>())
        for (const auto& c : j["coordinates"])
          degrees[c["name"].get<std::string>()] =
              0.5 * (c["range_deg"][0].get<double>() + c["range_deg"][1].get<double>());
    browser.Evaluate(fmt::format("handkinViewer.setCoordinates({})", degrees.dump()));
    const nlohmann::json poses = server_
                                     ->Request("POST", "/v1/models/" + model_id + "/pose", alice_,
                                               nlohmann::json{{"coordinates", degrees}}.dump())
                                     .Json()["poses"];
    auto rotation_of = [&](const std::string& bone) {
      Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
      for (const auto& p : poses)
        if (p["bone"] == bone)
          for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) r(i, k) = p["rotation"][i][k];
      return r;
    };
    int checked = 0;
    for (const auto& j : model["joints"]) {
      if (!j["fitted"].get<bool>() || j["axes"].size() < 2) continue;
      const size_t last = j["axes"].size() - 1;
      for (const auto& [k, bone] :
           {std::pair{size_t{0}, j["parent"]}, std::pair{last, j["child"]}}) {
        const auto& d = j["axes"][k]["direction"];
        const Eigen::Vector3d want =
            rotation_of(bone) * Eigen::Vector3d(d[0], d[1], d[2]).normalized();
        const nlohmann::json got = browser.Evaluate(
            fmt::format("handkinViewer.axisDirection('{}', {})", j["name"].get<std::string>(), k));
        ASSERT_TRUE(got.is_array()) << j["name"];
        EXPECT_LT((Eigen::Vector3d(got[0], got[1], got[2]) - want).norm(), 1e-5)
            << j["name"] << " axis " << k;
        ++checked;
      }
    }
    EXPECT_GT(checked, 0);
  }

  // PIP2's slider moves the index finger's pixels, not the little finger's.
  browser.Evaluate("handkinViewer.setCoordinates({})");
  const nlohmann::json index_box = BoxOf(browser, {"PM2", "PD2"});
  const nlohmann::json little_box = BoxOf(browser, {"PP5", "PM5", "PD5"});
  browser.Evaluate("handkinViewer.snapshot('reference')");
  ASSERT_EQ(browser.Evaluate("!!document.getElementById('coord-PIP2_flexion')"), true);
  browser.Evaluate(
      "(s => { s.value = 60; s.dispatchEvent(new Event('input')); })"
      "(document.getElementById('coord-PIP2_flexion'))");
  const nlohmann::json index =
      browser.Evaluate(fmt::format("handkinViewer.countPixels({}, 'reference')", index_box.dump()));
  const nlohmann::json little = browser.Evaluate(
      fmt::format("handkinViewer.countPixels({}, 'reference')", little_box.dump()));
  EXPECT_GT(index["changed"].get<int>(), 500) << index.dump();
  EXPECT_EQ(little["changed"], 0) << little.dump();
  EXPECT_EQ(browser.Evaluate("document.getElementById('value-PIP2_flexion').textContent"), "60.0");

  // A posture: its measured poses drawn beside the modelled ones, bones coloured by their
  // joint's discrepancy there.
  browser.Evaluate(
      "(s => { s.value = 'p02'; s.dispatchEvent(new Event('change')); })"
      "(document.getElementById('posture'))");
  EXPECT_EQ(browser.Evaluate("handkinViewer.state.bones.PM2.ghost.visible"), true);
  // Relative to the posture's own MC2, as the model is: MC2's wire frame is MC2 itself.
  const nlohmann::json mc2 =
      browser.Evaluate("Array.from(handkinViewer.state.bones.MC2.ghost.matrix.elements)");
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(mc2[i].get<double>(), i % 5 == 0 ? 1.0 : 0.0, 1e-6) << i;
  EXPECT_EQ(browser.Evaluate("handkinViewer.state.bones.PM2.mesh.material.color.getHex() !== "
                             "0xe8dcc8"),
            true);
  for (const auto& j : model["joints"]) {
    if (j["name"] != "PIP2") continue;
    EXPECT_NEAR(browser.Evaluate("handkinViewer.state.degrees.PIP2_flexion").get<double>(),
                j["angles_deg"]["p02"][0].get<double>(), 1e-9);
  }
  EXPECT_EQ(browser.Evaluate("JSON.stringify(window.viewerErrors)"), "[]");
  const std::string png = browser.Screenshot();
  ASSERT_EQ(png.rfind("\x89PNG", 0), 0u);
  testing::WriteFile((Artifacts() / "viewer.png").string(), png);

  // The HTML report with its picture of the hand, as a page (a browser sends no token to the
  // route itself).
  const HttpResult report =
      server_->Request("GET", "/v1/models/" + model_id + "/report?format=html", alice_);
  ASSERT_EQ(report.status, 200);
  EXPECT_NE(report.body.find("<figure><svg"), std::string::npos);
  testing::WriteFile(dir_.File("report.html"), report.body);
  browser.Open("file://" + dir_.File("report.html"));
  testing::WriteFile((Artifacts() / "report.png").string(), browser.Screenshot());
}

// The page's forward kinematics against the C++'s (ModelPoseJson, what POST .../pose answers)
// on a made-up model holding every joint type - a 2cia with its coupling, an unfitted joint -
// with random axes and coordinates.
TEST_F(Viewer, ForwardKinematicsOfEveryJointTypeIsTheServers) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  auto random_vector = [&] { return Eigen::Vector3d(n(rng), n(rng), n(rng)); };
  ModelKinematics k;
  nlohmann::json joints = nlohmann::json::array();
  nlohmann::json degrees = nlohmann::json::object();
  for (const BoneInfo& b : AllBones()) {
    k.centroids[Index(b.bone)] = 30 * random_vector();
    k.has_centroid[Index(b.bone)] = true;
  }
  for (const JointInfo& info : AllJoints()) {
    const int j = Index(info.joint);
    const bool fitted = info.joint != Joint::kDIP5;
    const JointTypeInfo& type = InfoOf(static_cast<JointType>(j % kJointTypeCount));
    JointAxes& axes = k.axes[j];
    axes.type = fitted ? type.type : JointType::k1a;
    axes.coupling = axes.type == JointType::k2cia ? 0.4 : 0;
    nlohmann::json axes_json = nlohmann::json::array(), coordinates = nlohmann::json::array();
    for (int a = 0; a < InfoOf(axes.type).axes; ++a) {
      axes.axes.push_back({random_vector().normalized(), 20 * random_vector()});
      axes_json.push_back(
          {{"direction",
            {axes.axes[a].direction.x(), axes.axes[a].direction.y(), axes.axes[a].direction.z()}},
           {"point_mm", {axes.axes[a].point.x(), axes.axes[a].point.y(), axes.axes[a].point.z()}}});
    }
    if (fitted) {
      k.fitted[j] = true;
      for (int c = 0; c < type.dof; ++c) {
        const std::string name = fmt::format("{}_q{}", info.name, c);
        k.coordinates[name] = {info.joint, c};
        coordinates.push_back({{"name", name}});
        degrees[name] = 60 * n(rng);
      }
    }
    joints.push_back({{"name", std::string(info.name)},
                      {"parent", std::string(NameOf(info.parent))},
                      {"child", std::string(NameOf(info.child))},
                      {"fitted", fitted},
                      {"type", std::string(InfoOf(axes.type).name)},
                      {"coupling", axes.coupling},
                      {"axes", axes_json},
                      {"coordinates", coordinates}});
  }
  const nlohmann::json want = ModelPoseJson(k, {{"coordinates", degrees}}).value()["poses"];

  testing::HeadlessBrowser browser(dir_.File("chromium"));
  const std::string base = fmt::format("http://127.0.0.1:{}", server_->port());
  browser.Open(base + "/v1/models/none/viewer");  // no token, no model: the functions load
  const nlohmann::json got = browser.Evaluate(fmt::format(
      "new Promise(resolve => {{ const until = Date.now() + 60000; const wait = () => "
      "window.handkinViewer ? resolve(handkinViewer.forwardKinematics({{joints: {}}}, {})) : "
      "Date.now() > until ? resolve(null) : setTimeout(wait, 50); wait(); }})",
      joints.dump(), degrees.dump()));
  ASSERT_TRUE(got.is_object()) << got.dump();
  ASSERT_EQ(want.size(), size_t{kBoneCount});
  for (const auto& p : want) {
    const std::string bone = p["bone"];
    ASSERT_TRUE(got.contains(bone)) << bone;
    const auto& m = got[bone];
    for (int i = 0; i < 3; ++i) {
      double moved = m["t"][i].get<double>() - p["centroid_mm"][i].get<double>();
      for (int c = 0; c < 3; ++c) {
        moved += m["R"][i][c].get<double>() * p["centroid_mm"][c].get<double>();
        EXPECT_NEAR(m["R"][i][c].get<double>(), p["rotation"][i][c].get<double>(), 1e-12) << bone;
      }
      EXPECT_NEAR(moved, p["translation_mm"][i].get<double>(), 1e-9) << bone;
    }
  }
}

TEST_F(Viewer, FilesAreServedFromTheBinaryAndMeshesNeedAToken) {
  const std::string base = "/v1/viewer/";
  const HttpResult three = server_->Request("GET", base + "three.module.min.js", "");
  EXPECT_EQ(three.status, 200);
  EXPECT_EQ(three.headers.at("content-type"), "text/javascript; charset=utf-8");
  EXPECT_NE(three.body.find("REVISION"), std::string::npos);
  EXPECT_EQ(server_->Request("GET", base + "LICENSE.three.txt", "").status, 200);
  EXPECT_EQ(three.headers.at("cache-control"), "public, max-age=3600");
  EXPECT_EQ(server_->Request("GET", base + "viewer.js", "").headers.at("cache-control"),
            "no-cache");
  for (const char* bad : {"nothing.js", "..%2Fviewer.js", "viewer.html"})
    EXPECT_EQ(server_->Request("GET", base + bad, "").status, 404) << bad;
  // The page itself needs no token; the data do.
  EXPECT_EQ(server_->Request("GET", "/v1/models/x/viewer", "").status, 200);
  EXPECT_EQ(server_->Request("GET", "/v1/models/x/meshes", "").status, 401);
  EXPECT_EQ(server_->Request("GET", "/v1/models/x/meshes", alice_).status, 404);
}

}  // namespace
}  // namespace handkin
