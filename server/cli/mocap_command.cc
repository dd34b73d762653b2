// Motion capture on the command line (issue 7), the same steps as the service's:
//   handkin mocap MARKERS.trc [--reference-frame 1 | --reference-time S] [--frames 2,3 |
//                 --times ...] [--markers PP2=a,b,c;...] [--out poses.json]
//     segment poses as docs/design.md's pose JSON, for `handkin fit --preset mocap`;
//   handkin compare-sources MRI_MODEL.json MOCAP_MODEL.json [--html page.html]
//     the MRI-versus-MoCap comparison of two fitted models (JSON on stdout).
#include <fmt/format.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "api/json/report_json.h"
#include "core/io/model_json.h"
#include "core/mocap/comparison.h"
#include "core/mocap/marker_trajectories.h"
#include "core/mocap/segment_poses.h"
#include "core/mocap/segment_poses_json.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"

namespace handkin::cli {
namespace {

struct MocapArgs {
  std::string file;
  std::optional<int64_t> reference_frame;
  std::optional<double> reference_time;
  std::vector<int64_t> frames;
  std::vector<double> times;
  std::string markers;
  std::string out;
};

StatusOr<std::string> ReadText(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return NotFoundError("file-unreadable", fmt::format("cannot open {}", path));
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

StatusOr<nlohmann::json> ReadJson(const std::string& path) {
  HANDKIN_ASSIGN_OR_RETURN(const std::string text, ReadText(path));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded())
    return InvalidArgumentError("model-invalid", fmt::format("{} is not JSON", path));
  return j;
}

int RunMocap(const MocapArgs& a) {
  auto text = ReadText(a.file);
  if (!text.ok()) return ReportError(text.status());
  auto markers = ParseMarkerFile(*text);
  if (!markers.ok()) return ReportError(markers.status().WithContext(a.file));
  SegmentPoseOptions o;
  o.reference = {a.reference_frame, a.reference_time};
  for (int64_t f : a.frames) o.postures.push_back({.frame = f, .time = std::nullopt});
  for (double t : a.times) o.postures.push_back({.frame = std::nullopt, .time = t});
  if (!a.markers.empty()) {
    auto set = MarkerSet::Parse(a.markers);
    if (!set.ok()) return ReportError(set.status());
    o.markers = *set;
  }
  auto poses = ComputeSegmentPoses(*markers, o);
  if (!poses.ok()) return ReportError(poses.status());
  const nlohmann::json doc = SegmentPosesJson(*poses);
  const std::string text_out = doc.dump(1) + "\n";
  if (a.out.empty()) {
    fmt::print("{}", text_out);
  } else {
    std::ofstream f(a.out);
    f << text_out;
    if (!f) return ReportError(UnavailableError("write-failed", "cannot write " + a.out));
  }
  fmt::print(stderr, "{}: {} markers, {} frames -> {} segments, {} postures, {} skipped\n", a.file,
             markers->markers.size(), markers->frames.size(), poses->segments.size(),
             poses->postures, poses->skipped.size());
  for (const std::string& s : poses->skipped) fmt::print(stderr, "  skipped {}\n", s);
  return 0;
}

struct CompareSourcesArgs {
  std::string mri, mocap, html;
};

int RunCompareSources(const CompareSourcesArgs& a) {
  auto mri = ReadJson(a.mri);
  if (!mri.ok()) return ReportError(mri.status());
  auto mocap = ReadJson(a.mocap);
  if (!mocap.ok()) return ReportError(mocap.status());
  const StatusOr<Model> mri_model = ModelFromJson(*mri);
  if (!mri_model.ok()) return ReportError(mri_model.status().WithContext(a.mri));
  const StatusOr<Model> mocap_model = ModelFromJson(*mocap);
  if (!mocap_model.ok()) return ReportError(mocap_model.status().WithContext(a.mocap));
  auto c = CompareModels(*mri_model, *mocap_model);
  if (!c.ok()) return ReportError(c.status());
  if (!a.html.empty()) {
    std::ofstream f(a.html);
    f << ComparisonPage(*c);
    if (!f) return ReportError(UnavailableError("write-failed", "cannot write " + a.html));
  }
  fmt::print("{}\n", ComparisonJson(*c).dump(1));
  return 0;
}

}  // namespace

void RegisterMocapCommands(CLI::App& app) {
  auto a = std::make_shared<MocapArgs>();
  CLI::App* cmd = app.add_subcommand(
      "mocap", "Segment poses from a marker file (TRC or CSV), as pose JSON for handkin fit");
  cmd->add_option("MARKERS", a->file, "TRC or CSV marker trajectories")->required();
  cmd->add_option("--reference-frame", a->reference_frame, "frame number of the reference");
  cmd->add_option("--reference-time", a->reference_time, "or its time (s); default: first frame");
  cmd->add_option("--frames", a->frames, "posture frames, e.g. --frames 120,340 (default: all)")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd->add_option("--times", a->times, "or posture times (s)")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd->add_option("--markers", a->markers, "marker names per segment, e.g. PP2=a,b,c;PALM=x,y,z");
  cmd->add_option("--out", a->out, "write the pose JSON here (default: stdout)");
  cmd->callback([a] { ExitCode() = RunMocap(*a); });

  auto c = std::make_shared<CompareSourcesArgs>();
  CLI::App* cmp = app.add_subcommand(
      "compare-sources", "MRI versus MoCap: residuals of two fitted models and Student's t-test");
  cmp->add_option("MRI_MODEL", c->mri, "model JSON fitted to MRI poses")->required();
  cmp->add_option("MOCAP_MODEL", c->mocap, "model JSON fitted to motion capture")->required();
  cmp->add_option("--html", c->html, "also write the comparison as an HTML page");
  cmp->callback([c] { ExitCode() = RunCompareSources(*c); });
}

}  // namespace handkin::cli
