// Small helpers shared by the subcommands.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "core/hand/topology.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin::cli {

// Prints "handkin: error: <message> [<reason>]" on stderr and returns the exit code 1.
int ReportError(const Status& status);

// The options of every command that reads label maps:
//   --labels MC1:1,PP1:2,...   a mapping that replaces the default
//   --other background|refuse  values that stand for no bone: read as background, or refused
//   --label-table FILE         an ITK-SNAP, Slicer or FreeSurfer label table whose names are
//                              matched to the bones (core/hand/label_table.h); the matches are
//                              printed on stderr before they are used
struct LabelArgs {
  std::string labels;
  std::string other = "refuse";
  std::string label_table;
};
void AddLabelOptions(CLI::App* command, LabelArgs* args);

// How the commands read label maps: bones may be missing; the label options applied.
StatusOr<LabelReadOptions> LabelReadOptionsFrom(const LabelArgs& args);

// "MC2,PP2" -> bones; empty text -> empty list. Unknown names: reason "bones-invalid".
StatusOr<std::vector<Bone>> ParseBoneList(const std::string& text);

}  // namespace handkin::cli
