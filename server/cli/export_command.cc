// `handkin export MODEL.json --reference LABELS [--out hand.zip]`: the .osim bundle of a
// fitted model (handkin fit --json --out, or GET /v1/models/{id}) from the reference
// posture's segmentation, the same bundle GET /v1/models/{id}/osim serves.
#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/export/osim_bundle.h"
#include "core/io/model_json.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"
#include "server/cli/console_progress.h"

namespace handkin::cli {
namespace {

struct ExportArgs {
  std::string model;
  std::string reference;
  LabelArgs labels;
  std::string out = "hand_osim.zip";
  std::string name = "handkin_hand";
  int max_triangles = BoneMeshOptions{}.max_triangles;
  bool quiet = false;
};

int RunExport(const ExportArgs& a) {
  std::ifstream f(a.model);
  const nlohmann::json model = nlohmann::json::parse(f, nullptr, false);
  if (!f || model.is_discarded() || !model.is_object()) {
    return ReportError(InvalidArgumentError(
        "model-invalid", fmt::format("{} is not a model JSON document", a.model)));
  }
  const auto read = LabelReadOptionsFrom(a.labels);
  if (!read.ok()) return ReportError(read.status());
  auto labels = ReadLabelVolume(a.reference, *read);
  if (!labels.ok()) return ReportError(labels.status().WithContext(a.reference));

  ConsoleProgress progress("export", a.quiet);
  OsimBundleOptions options;
  options.name = a.name;
  options.mesh.max_triangles = a.max_triangles;
  const StatusOr<Model> decoded = ModelFromJson(model);
  if (!decoded.ok()) return ReportError(decoded.status().WithContext(a.model));
  const auto quoted = [](const std::optional<std::string>& s) {
    return s ? nlohmann::json(*s).dump() : std::string("null");
  };
  options.credits =
      fmt::format("handkin model {} of hand {}", quoted(decoded->id), quoted(decoded->hand));
  options.progress = [&](int done, int total, std::string_view message) {
    progress.Update(done, total, message);
  };
  auto summary = WriteOsimBundle(KinematicsOf(*decoded), *labels, a.out, options);
  progress.Finish();
  if (!summary.ok()) return ReportError(summary.status());
  fmt::print("{}: {} bodies, {} meshes ({} triangles), {:.1f} kB\n", a.out, summary->bodies,
             summary->meshes, summary->triangles, summary->zip_bytes / 1e3);
  return 0;
}

}  // namespace

void RegisterExportCommand(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "export", "Write the OpenSim bundle (.osim + Geometry/*.vtp, zipped) of a fitted model");
  cmd->add_option("MODEL", a->model, "model JSON (handkin fit --json --out, or the API's)")
      ->required();
  cmd->add_option("--reference", a->reference,
                  "label map of the reference posture (NIfTI or NRRD): meshes and masses")
      ->required();
  AddLabelOptions(cmd, &a->labels);
  cmd->add_option("--out", a->out, "the zip to write")->capture_default_str();
  cmd->add_option("--name", a->name, "model name, and its folder in the zip")
      ->capture_default_str();
  cmd->add_option("--max-triangles", a->max_triangles, "per bone mesh")->capture_default_str();
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  cmd->callback([a] { ExitCode() = RunExport(*a); });
}

}  // namespace handkin::cli
