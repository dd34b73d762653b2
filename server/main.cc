// handkin: MRI scans of one hand in many postures -> a skeletal movement model.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <new>
#include <string>

#include "server/cli/commands.h"

namespace handkin {
extern const char kVersion[];  // "0.1.0 (commit ...)": the build's version.cc
}  // namespace handkin

int main(int argc, char** argv) {
  CLI::App app{"handkin: skeletal hand movement models from MRI (Stillfried et al.)", "handkin"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("handkin ") + handkin::kVersion);
  handkin::cli::RegisterInspectCommand(app);
  handkin::cli::RegisterPhantomCommand(app);
  handkin::cli::RegisterRegisterCommand(app);
  handkin::cli::RegisterCompareCommand(app);
  handkin::cli::RegisterFitCommand(app);
  handkin::cli::RegisterExportCommand(app);
  handkin::cli::RegisterMocapCommands(app);
  handkin::cli::RegisterServeCommand(app);
  try {
    CLI11_PARSE(app, argc, argv);
  } catch (const std::bad_alloc&) {
    // A command's input bounded badly (the commands bound what they allocate, but a volume
    // the machine cannot hold is still possible): one error line, not an abort.
    std::fprintf(stderr, "handkin: error: out of memory [out-of-memory]\n");
    return 1;
  }
  return handkin::cli::ExitCode();
}
