#include "server/cli/cli_util.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "core/hand/label_table.h"
#include "server/cli/commands.h"

namespace handkin::cli {

int& ExitCode() {
  static int code = 0;
  return code;
}

int ReportError(const Status& status) {
  std::fprintf(stderr, "handkin: error: %s [%s]\n", status.message().c_str(),
               status.reason().c_str());
  return 1;
}

void AddLabelOptions(CLI::App* command, LabelArgs* args) {
  command->add_option("--labels", args->labels,
                      "label mapping that replaces the default, e.g. MC1:1,PP1:2,...");
  command
      ->add_option("--other", args->other,
                   "label values that stand for no bone (carpals, forearm, skin): background "
                   "reads them as background, refuse (default) stops")
      ->check(CLI::IsMember({"background", "refuse"}));
  command->add_option("--label-table", args->label_table,
                      "an ITK-SNAP, 3D Slicer or FreeSurfer label table naming the labels");
}

namespace {

// A name from a file, safe to print on a terminal (no control characters).
std::string Printable(std::string_view s) {
  std::string out;
  for (char c : s) out += static_cast<unsigned char>(c) < 0x20 || c == 0x7f ? '?' : c;
  return out;
}

StatusOr<LabelSpec> SpecFromTable(const std::string& path) {
  HANDKIN_ASSIGN_OR_RETURN(const LabelTable table, ReadLabelTable(path));
  HANDKIN_ASSIGN_OR_RETURN(const LabelTableMatch match, MatchLabelTable(table));
  fmt::print(stderr, "{} ({}): {} bones, {} other structures\n", path, table.format,
             match.bones.size(), match.others.size());
  for (const auto& b : match.bones)
    fmt::print(stderr, "  {:>6}  {:<5} <- '{}'\n", b.value, NameOf(b.bone), Printable(b.name));
  for (const auto& o : match.others)
    fmt::print(stderr, "  {:>6}  other <- '{}' ({})\n", o.value, Printable(o.name),
               Printable(o.why));
  return match.spec;
}

}  // namespace

StatusOr<LabelReadOptions> LabelReadOptionsFrom(const LabelArgs& args) {
  LabelReadOptions read;
  read.require_all_bones = false;
  LabelSpec spec;
  if (!args.label_table.empty()) {
    if (!args.labels.empty()) {
      return InvalidArgumentError("labels-mapping-invalid",
                                  "give --labels or --label-table, not both");
    }
    HANDKIN_ASSIGN_OR_RETURN(spec, SpecFromTable(args.label_table));
  } else if (!args.labels.empty()) {
    HANDKIN_ASSIGN_OR_RETURN(spec.mapping, LabelMapping::Parse(args.labels));
  }
  if (args.other == "background") spec.other_background = true;
  read.Use(spec);
  return read;
}

StatusOr<std::vector<Bone>> ParseBoneList(const std::string& text) {
  std::vector<Bone> bones;
  std::stringstream in(text);
  std::string name;
  while (std::getline(in, name, ',')) {
    if (name.find_first_not_of(" \t") == std::string::npos) continue;
    const auto bone = BoneFromName(name);
    if (!bone) {
      return InvalidArgumentError(
          "bones-invalid",
          fmt::format("unknown bone '{}' (bones are MC1-MC5, PP1-PP5, PM2-PM5, PD1-PD5)", name));
    }
    if (std::find(bones.begin(), bones.end(), *bone) == bones.end()) bones.push_back(*bone);
  }
  return bones;
}

}  // namespace handkin::cli
