#pragma once
// How a file under cli/ adds subcommands to `kvp`: define a function that
// adds them to the app and register it at namespace scope:
//
//   static kvp::cli::Registrar reg{"plan", &addPlanCommands};
//
// A subcommand's callback stores its exit status in the int it is given.

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace kvp::cli {

// Documented exit codes of `kvp` (docs/cli.md).
enum ExitCode : int {
  kExitOk = 0,        // solved / valid / done
  kExitNoResult = 1,  // unsolvable, limit reached, plan invalid
  kExitBadInput = 2,  // a parse, type or validation error in the input
  kExitInternal = 3,  // a bug in KVP
};

using AddCommands = std::function<void(CLI::App& app, int& exit_code)>;

struct Registered {
  std::string name;
  AddCommands add;
};

std::vector<Registered>& registry();

struct Registrar {
  Registrar(std::string name, AddCommands add) { registry().push_back({std::move(name), std::move(add)}); }
};

}  // namespace kvp::cli
