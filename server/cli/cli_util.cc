#include "server/cli/cli_util.h"

#include <cstdio>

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

}  // namespace handkin::cli
