// The `footscan` command is a thin dispatcher: each module's subcommands live in their own
// tools/cmd_<name>.cc, which registers a setup function at static-initialisation time:
//
//   namespace {
//   void SetupRig(CLI::App& app, const footscan::GlobalOptions& global) {
//     CLI::App* rig = app.add_subcommand("rig", "Validate rig files and project points");
//     ...
//   }
//   const bool kRegistered = footscan::RegisterCommand("rig", &SetupRig);
//   }  // namespace
//
// tools/CMakeLists.txt compiles every cmd_*.cc into the executable as an OBJECT library, so
// registrations are never dropped by the linker. docs/architecture.md has the full recipe.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <iosfwd>
#include <string>

namespace footscan {

// Options every subcommand accepts (CLI11 fallthrough), filled before any callback runs.
struct GlobalOptions {
  bool json = false;        // --json: print the summary machine-readably on stdout
  std::string log_level;    // --log-level: default level for every log category
  int threads = 0;          // --threads: worker threads (0 = all cores)
  bool quiet = false;       // --quiet: no progress bars
};

using CommandSetup = std::function<void(CLI::App& app, const GlobalOptions& global)>;

// Adds a top-level subcommand; returns true so it can initialise a static constant.
bool RegisterCommand(const std::string& name, CommandSetup setup);

// The subcommand `name` of `app`, added (requiring one subcommand of its own) if no module has
// added it yet: how modules share a group such as `footscan eval`.
CLI::App* GetOrAddCommandGroup(CLI::App& app, const std::string& name,
                               const std::string& description);

// Builds the whole command tree (used by main and by tests).
void SetupCommands(CLI::App& app, GlobalOptions& global);

// Runs the command line as `footscan` would, with output to the given streams; returns the
// exit code (0 success, 1 runtime error, 2 usage error). Exceptions from footscan::Error are
// reported as "footscan: error: <message>".
int RunFootscan(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace footscan
