#include "server/cli/cli_util.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <sstream>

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

StatusOr<LabelReadOptions> LabelReadOptionsFrom(const std::string& labels) {
  LabelReadOptions read;
  read.require_all_bones = false;
  if (!labels.empty()) {
    HANDKIN_ASSIGN_OR_RETURN(read.mapping, LabelMapping::Parse(labels));
  }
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
