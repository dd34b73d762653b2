// Small helpers shared by the subcommands.
#pragma once

#include <string>
#include <vector>

#include "core/hand/topology.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin::cli {

// Prints "handkin: error: <message> [<reason>]" on stderr and returns the exit code 1.
int ReportError(const Status& status);

// How the commands read label maps: bones may be missing, and `labels` (a --labels mapping,
// "MC1:1,PP1:2,...") replaces the default mapping when not empty.
StatusOr<LabelReadOptions> LabelReadOptionsFrom(const std::string& labels);

// "MC2,PP2" -> bones; empty text -> empty list. Unknown names: reason "bones-invalid".
StatusOr<std::vector<Bone>> ParseBoneList(const std::string& text);

}  // namespace handkin::cli
