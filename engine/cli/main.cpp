// `kvp`: the offline command line over the engine (plan, validate, decompose,
// robot ...). Exit codes are documented in docs/cli.md and cli/command.h.

#include <algorithm>
#include <iostream>

#include "cli/command.h"
#include "core/error.h"
#include "kvp/version.h"

namespace kvp::cli {

std::vector<Registered>& registry() {
  static std::vector<Registered> commands;
  return commands;
}

}  // namespace kvp::cli

int main(int argc, char** argv) {
  using namespace kvp::cli;
  CLI::App app{"kvp — task planning with knowledge and volumes"};
  app.set_version_flag("--version", kvp::versionString());
  app.require_subcommand(1);
  int exit_code = kExitOk;
  // Static registration order depends on link order; sort for a stable --help.
  auto& commands = registry();
  std::sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& command : commands) command.add(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitBadInput;
  } catch (const kvp::Error& e) {
    std::cerr << "kvp: error: " << e.what() << "\n";
    return e.code() == kvp::ErrorCode::kInternal ? kExitInternal : kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "kvp: internal error: " << e.what() << "\n";
    return kExitInternal;
  }
  return exit_code;
}
