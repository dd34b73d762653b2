// Small helpers shared by the subcommands.
#pragma once

#include <string>
#include <vector>

#include "core/hand/topology.h"
#include "core/util/status.h"

namespace handkin::cli {

// Prints "handkin: error: <message> [<reason>]" on stderr and returns the exit code 1.
int ReportError(const Status& status);

// "MC2,PP2" -> bones; empty text -> empty list. Unknown names: reason "bones-invalid".
StatusOr<std::vector<Bone>> ParseBoneList(const std::string& text);

}  // namespace handkin::cli
