// Small helpers shared by the subcommands.
#pragma once

#include "core/util/status.h"

namespace handkin::cli {

// Prints "handkin: error: <message> [<reason>]" on stderr and returns the exit code 1.
int ReportError(const Status& status);

}  // namespace handkin::cli
