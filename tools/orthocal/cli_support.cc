#include "cli_support.h"

#include <exception>
#include <iostream>

#include "orthocal/core/error.h"

namespace orthocal::cli {

int RunMain(int argc, char** argv) {
  CLI::App app{
      "orthocal: calibrate a camera as a coordinate-and-brightness measuring device with "
      "polynomials orthonormal on the calibration lattice.",
      "orthocal"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "orthocal 0.1.0");
  std::vector<Command> commands;
  commands.push_back(AddPaperCommand(app));
  commands.push_back(AddTargetCommand(app));
  commands.push_back(AddSimulateCommand(app));
  commands.push_back(AddDetectCommand(app));
  commands.push_back(AddCalibrateCommand(app));
  commands.push_back(AddUndistortCommand(app));
  commands.push_back(AddMapCommand(app));
  commands.push_back(AddCompareCommand(app));

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string where = "orthocal";
    for (const CLI::App* sub : app.get_subcommands()) where += " " + sub->get_name();
    std::cerr << where << ": " << e.what() << "; run '" << where << " --help' for usage\n";
    return kExitBadInput;
  }
  for (const Command& command : commands) {
    if (!command.app->parsed()) continue;
    try {
      return command.run();
    } catch (const InputError& e) {
      std::cerr << "orthocal " << command.app->get_name() << ": " << e.what() << "\n";
      return kExitBadInput;
    } catch (const std::exception& e) {
      std::cerr << "orthocal " << command.app->get_name() << ": internal error: " << e.what()
                << "\n";
      return kExitFailure;
    }
  }
  return kExitBadInput;  // unreachable: require_subcommand(1)
}

}  // namespace orthocal::cli
