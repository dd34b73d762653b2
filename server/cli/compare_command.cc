// `handkin compare POSES.json --truth truth.json`: registration results against the phantom's
// truth, bone by bone.
#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/io/model_json.h"
#include "core/kinematics/joint_axes.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/util/statistics.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"
#include "server/cli/truth_report.h"

namespace handkin::cli {
namespace {

struct CompareArgs {
  std::vector<std::string> poses;
  std::string truth;
  std::string model;
  bool json = false;
  bool per_pose = false;
};

int CompareModel(const std::string& path, const PhantomTruth& truth) {
  std::ifstream f(path);
  const nlohmann::json m = nlohmann::json::parse(f, nullptr, false);
  if (m.is_discarded()) {
    return ReportError(InvalidArgumentError(
        "model-invalid", fmt::format("{} is not a model JSON (no joints)", path)));
  }
  const StatusOr<Model> model = ModelFromJson(m);
  if (!model.ok()) return ReportError(model.status().WithContext(path));
  PrintModelAgainstTruth(*model, truth);
  return 0;
}

int RunCompare(const CompareArgs& a) {
  auto truth = ReadPhantomTruth(a.truth);
  if (!truth.ok()) return ReportError(truth.status());
  if (!a.model.empty()) return CompareModel(a.model, *truth);
  if (a.poses.empty()) {
    return ReportError(InvalidArgumentError("compare-invalid", "give POSES.json or --model"));
  }
  std::map<std::string, const TruthPosture*> postures;
  for (const auto& p : truth->postures) postures[p.name] = &p;

  std::vector<double> rot, trans;
  int wrong = 0, wrong_unflagged = 0, discarded = 0;
  nlohmann::json rows = nlohmann::json::array();
  for (const std::string& path : a.poses) {
    std::ifstream f(path);
    const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
    if (j.is_discarded() || !j.contains("poses")) {
      return ReportError(InvalidArgumentError(
          "poses-invalid", fmt::format("{} is not a {{\"poses\": [...]}} document", path)));
    }
    for (const auto& pose : j["poses"]) {
      const std::string posture = pose.value("posture", "");
      const auto bone = BoneFromName(pose.value("bone", ""));
      const auto it = postures.find(posture);
      if (!bone || it == postures.end()) {
        return ReportError(InvalidArgumentError(
            "poses-invalid", fmt::format("{}: pose of {} {} has no counterpart in the truth", path,
                                         posture, pose.value("bone", ""))));
      }
      const std::string status = pose.value("status", "ok");
      if (status == "discarded") {
        ++discarded;
        continue;
      }
      auto motion = MotionFromBonePoseJson(pose);
      if (!motion.ok()) return ReportError(motion.status().WithContext(path));
      const RigidTransform& t = it->second->poses[Index(*bone)];
      const Eigen::Vector3d c = *Vector3FromJson(pose["centroid_mm"]);
      const double r = RadToDeg(AngDist(motion->rotation, t.rotation));
      const double d = (motion->CentroidDisplacement(c) - t.CentroidDisplacement(c)).norm();
      rot.push_back(r);
      trans.push_back(d);
      if (r > 5) {
        ++wrong;
        wrong_unflagged += status == "ok";
      }
      rows.push_back({{"posture", posture},
                      {"bone", std::string(NameOf(*bone))},
                      {"status", status},
                      {"rotation_error_deg", r},
                      {"centroid_error_mm", d}});
    }
  }
  const nlohmann::json summary = {{"poses", rot.size()},
                                  {"discarded", discarded},
                                  {"rotation_error_median_deg", Percentile(rot, 0.5)},
                                  {"rotation_error_p90_deg", Percentile(rot, 0.9)},
                                  {"centroid_error_median_mm", Percentile(trans, 0.5)},
                                  {"off_by_more_than_5_deg", wrong},
                                  {"off_by_more_than_5_deg_unflagged", wrong_unflagged}};
  if (a.json) {
    fmt::print("{}\n", nlohmann::json{{"summary", summary}, {"poses", rows}}.dump(2));
    return 0;
  }
  if (a.per_pose) {
    fmt::print("{:<8} {:<5} {:<10} {:>12} {:>12}\n", "posture", "bone", "status", "rot_err_deg",
               "centroid_mm");
    for (const auto& r : rows) {
      fmt::print("{:<8} {:<5} {:<10} {:>12.3f} {:>12.3f}\n", r["posture"].get<std::string>(),
                 r["bone"].get<std::string>(), r["status"].get<std::string>(),
                 r["rotation_error_deg"].get<double>(), r["centroid_error_mm"].get<double>());
    }
  }
  fmt::print("{} poses against the truth ({} discarded):\n", rot.size(), discarded);
  fmt::print("  rotation error   median {:.3f} deg, 90th percentile {:.3f} deg\n",
             Percentile(rot, 0.5), Percentile(rot, 0.9));
  fmt::print("  centroid error   median {:.3f} mm\n", Percentile(trans, 0.5));
  fmt::print("  off by > 5 deg   {} ({} of them not flagged)\n", wrong, wrong_unflagged);
  return 0;
}

}  // namespace

void RegisterCompareCommand(CLI::App& app) {
  auto a = std::make_shared<CompareArgs>();
  CLI::App* cmd =
      app.add_subcommand("compare", "Compare registered poses (pose JSON) with a phantom's truth");
  cmd->add_option("POSES", a->poses,
                  "pose JSON files ({\"poses\": [...]}, as handkin register --json prints)");
  cmd->add_option("--model", a->model,
                  "a model JSON (handkin fit --out, GET /v1/models/ID): its joint types and "
                  "axes against the truth");
  cmd->add_option("--truth", a->truth, "the phantom's truth.json")->required();
  cmd->add_flag("--json", a->json, "print JSON");
  cmd->add_flag("--per-pose", a->per_pose, "also print every pose's errors");
  cmd->callback([a] { ExitCode() = RunCompare(*a); });
}

}  // namespace handkin::cli
