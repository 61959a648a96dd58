// orthocal: the command-line tool. Subcommands live in <name>_command.cc.
#include "cli_support.h"

int main(int argc, char** argv) { return orthocal::cli::RunMain(argc, argv); }
