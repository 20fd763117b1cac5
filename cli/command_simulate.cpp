/// \file
/// `covprop simulate`: placeholder until its issue lands (see commands.hpp).

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"

namespace covprop::cli {

CommandAction SetupSimulate(CLI::App* command) {
  command->allow_extras();
  return [] () -> int { throw CliError(kExitFailure, "'simulate' is not available in this build yet"); };
}

}  // namespace covprop::cli
