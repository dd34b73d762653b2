// The handkin subcommands. Each Register* adds one subcommand to the application; its
// callback runs the command and sets the process exit code.
#pragma once

#include <CLI/CLI.hpp>

namespace handkin::cli {

// Set by a subcommand's callback; main() returns it.
int& ExitCode();

void RegisterInspectCommand(CLI::App& app);
void RegisterPhantomCommand(CLI::App& app);
void RegisterRegisterCommand(CLI::App& app);
void RegisterCompareCommand(CLI::App& app);
void RegisterFitCommand(CLI::App& app);
void RegisterExportCommand(CLI::App& app);
void RegisterMocapCommands(CLI::App& app);  // mocap, compare-sources
void RegisterServeCommand(CLI::App& app);

}  // namespace handkin::cli
