#pragma once
// Shared plumbing of the orthocal command-line tool: subcommand registration and exit codes.
//
// Exit codes (design.md): 0 ok, 1 runtime failure, 2 bad usage or bad input.

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace orthocal::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

// A subcommand: its CLI11 app, and what runs when it was chosen. run returns the exit code.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

// Each subcommand registers itself on the top-level app.
Command AddPaperCommand(CLI::App& app);
Command AddTargetCommand(CLI::App& app);
Command AddSimulateCommand(CLI::App& app);
Command AddDetectCommand(CLI::App& app);
Command AddCalibrateCommand(CLI::App& app);
Command AddUndistortCommand(CLI::App& app);
Command AddMapCommand(CLI::App& app);
Command AddCompareCommand(CLI::App& app);

// Parses argv, runs the chosen subcommand, and maps every error to one line on stderr and its
// exit code.
int RunMain(int argc, char** argv);

}  // namespace orthocal::cli
