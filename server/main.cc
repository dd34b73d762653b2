// handkin: MRI scans of one hand in many postures -> a skeletal movement model.
#include <CLI/CLI.hpp>

#include "server/cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"handkin: skeletal hand movement models from MRI (Stillfried et al.)", "handkin"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "handkin 0.1.0");
  handkin::cli::RegisterInspectCommand(app);
  handkin::cli::RegisterPhantomCommand(app);
  handkin::cli::RegisterRegisterCommand(app);
  handkin::cli::RegisterCompareCommand(app);
  handkin::cli::RegisterFitCommand(app);
  handkin::cli::RegisterExportCommand(app);
  handkin::cli::RegisterMocapCommands(app);
  handkin::cli::RegisterServeCommand(app);
  CLI11_PARSE(app, argc, argv);
  return handkin::cli::ExitCode();
}
