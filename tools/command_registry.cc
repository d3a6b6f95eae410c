#include "tools/command_registry.h"

#include <fmt/format.h>

#include <iostream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/logging.h"
#include "core/parallel.h"
#include "core/version.h"

namespace footscan {

namespace {

std::map<std::string, CommandSetup>& Commands() {
  static auto* commands = new std::map<std::string, CommandSetup>();
  return *commands;
}

void EnableFallthrough(CLI::App& app) {
  app.fallthrough();
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) EnableFallthrough(*sub);
}

}  // namespace

bool RegisterCommand(const std::string& name, CommandSetup setup) {
  Commands()[name] = std::move(setup);
  return true;
}

CLI::App* GetOrAddCommandGroup(CLI::App& app, const std::string& name,
                               const std::string& description) {
  try {
    return app.get_subcommand(name);
  } catch (const CLI::OptionNotFound&) {
  }
  CLI::App* group = app.add_subcommand(name, description);
  group->require_subcommand(1);
  return group;
}

void SetupCommands(CLI::App& app, GlobalOptions& global) {
  app.set_version_flag("--version", fmt::format("footscan {} ({})", FOOTSCAN_VERSION,
                                                FOOTSCAN_GIT_DESCRIBE));
  app.add_flag("--json", global.json, "Print the summary as JSON on stdout");
  app.add_option("--log-level", global.log_level,
                 "Default log level: trace, debug, info, warn, error, off "
                 "(per category: FOOTSCAN_LOG=capture:debug,calib:info)")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--threads", global.threads, "Worker threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("-q,--quiet", global.quiet, "No progress bars");
  app.require_subcommand(1);
  for (const auto& [name, setup] : Commands()) setup(app, global);
  EnableFallthrough(app);
  // Applies the global options before any subcommand callback runs.
  app.parse_complete_callback([&global] {
    if (!global.log_level.empty()) SetDefaultLogLevel(ParseLogLevel(global.log_level));
    if (global.threads > 0) SetNumThreads(global.threads);
    if (global.quiet) ::setenv("FOOTSCAN_PROGRESS", "0", 1);
  });
}

int RunFootscan(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app("footscan: 4D foot scanning: capture, calibration with refraction, "
               "reconstruction and SUPR-Foot fitting",
               "footscan");
  GlobalOptions global;
  SetupCommands(app, global);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err);
  } catch (const footscan::Error& e) {
    err << "footscan: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    err << "footscan: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace footscan
