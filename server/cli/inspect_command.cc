// `handkin inspect FILE`: what a volume file holds, as handkin reads it.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "core/volume/volume.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"

namespace handkin::cli {
namespace {

struct InspectArgs {
  std::string path;
  LabelArgs labels;
  std::string image;
  bool grey = false;
  bool allow_unknown = false;
  bool json = false;
};

nlohmann::json GridJson(const Grid& g) {
  nlohmann::json m = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    m.push_back({g.index_to_scanner(r, 0), g.index_to_scanner(r, 1), g.index_to_scanner(r, 2),
                 g.index_to_scanner(r, 3)});
  }
  const Eigen::Vector3d s = g.Spacing();
  return {{"dims", g.dims}, {"spacing_mm", {s[0], s[1], s[2]}}, {"index_to_scanner", m}};
}

int RunInspect(const InspectArgs& args) {
  auto header = ReadVolumeHeader(args.path);
  if (!header.ok()) return ReportError(header.status());
  nlohmann::json out = {{"path", args.path},
                        {"format", VolumeFormatName(header->format)},
                        {"scalar_type", ScalarTypeName(header->scalar_type)},
                        {"orientation", header->orientation_source},
                        {"grid", GridJson(header->grid)}};
  std::string text = fmt::format(
      "{}: {} {}, {}, orientation from {}\n", args.path, VolumeFormatName(header->format),
      ScalarTypeName(header->scalar_type), header->grid.Describe(), header->orientation_source);
  const Eigen::Vector3d o = header->grid.Origin();
  text += fmt::format("  voxel (0,0,0) at ({:.2f}, {:.2f}, {:.2f}) mm\n", o[0], o[1], o[2]);

  if (args.grey) {
    auto grey = ReadGreyVolume(args.path);
    if (!grey.ok()) return ReportError(grey.status());
    double lo = INFINITY, hi = -INFINITY, sum = 0;
    for (float v : grey->values) {
      lo = std::min<double>(lo, v);
      hi = std::max<double>(hi, v);
      sum += v;
    }
    const double mean = sum / static_cast<double>(grey->values.size());
    out["values"] = {{"min", lo}, {"max", hi}, {"mean", mean}};
    text += fmt::format("  grey values {:.4g} .. {:.4g}, mean {:.4g}\n", lo, hi, mean);
  } else {
    StatusOr<LabelReadOptions> read = LabelReadOptionsFrom(args.labels);
    if (!read.ok()) return ReportError(read.status());
    LabelReadOptions options = *read;
    if (args.allow_unknown) options.allow_unknown_labels = true;  // = --other background
    auto labels = ReadLabelVolume(args.path, options);
    if (!labels.ok()) return ReportError(labels.status());
    nlohmann::json bones = nlohmann::json::object();
    const double voxel_mm3 = labels->grid.VoxelVolume();
    text += fmt::format("  {} bones (mapping {}):\n", labels->BonesPresent().size(),
                        labels->mapping.ToString());
    for (const auto& b : AllBones()) {
      const int64_t n = labels->voxel_counts[Index(b.bone)];
      if (n == 0 && !labels->mapping.Contains(b.bone)) continue;
      bones[std::string(b.name)] = {{"voxels", n}, {"volume_mm3", n * voxel_mm3}};
      text += fmt::format("    {:<4} {:>9} voxels {:>9.1f} mm3{}\n", b.name, n, n * voxel_mm3,
                          n == 0 ? "  MISSING" : "");
    }
    out["bones"] = bones;
    if (!labels->unknown_labels.empty()) {
      out["unknown_labels"] = labels->unknown_labels;
    }
    if (!args.image.empty()) {
      auto image = ReadVolumeHeader(args.image);
      if (!image.ok()) return ReportError(image.status());
      Status same = CheckSameGrid(labels->grid, image->grid);
      if (!same.ok()) return ReportError(same.WithContext(args.image));
      text += fmt::format("  image {} lies on the same grid\n", args.image);
      out["image"] = {{"path", args.image}, {"same_grid", true}};
    }
  }
  if (args.json) {
    fmt::print("{}\n", out.dump(2));
  } else {
    fmt::print("{}", text);
  }
  return 0;
}

}  // namespace

void RegisterInspectCommand(CLI::App& app) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* cmd = app.add_subcommand(
      "inspect", "Read a volume (NIfTI, NRRD, .seg.nrrd) and show its grid, orientation and bones");
  cmd->add_option("FILE", args->path, "the volume file")->required();
  AddLabelOptions(cmd, &args->labels);
  cmd->add_option("--image", args->image, "check that this grey image lies on the same grid");
  cmd->add_flag("--grey", args->grey, "read FILE as a grey-value image instead of a label map");
  cmd->add_flag("--allow-unknown", args->allow_unknown, "the same as --other background");
  cmd->add_flag("--json", args->json, "print JSON");
  cmd->callback([args] { ExitCode() = RunInspect(*args); });
}

}  // namespace handkin::cli
