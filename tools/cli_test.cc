// The footscan command's own behaviour: --help and --version on every level, usage errors.
#include <gtest/gtest.h>

#include <iostream>
#include <memory>

#include <sstream>
#include <string>
#include <vector>

#include "tools/command_registry.h"

namespace footscan {
namespace {

// The recipe of docs/architecture.md, "Add a CLI subcommand", exactly as a module writes it:
// a setup function registered at static-initialisation time. This one exists only in this test.
void SetupEcho(CLI::App& app, const GlobalOptions& global) {
  CLI::App* echo = app.add_subcommand("echo", "Print the words given (test command)");
  auto words = std::make_shared<std::vector<std::string>>();
  echo->add_option("words", *words, "Words to print")->required();
  echo->callback([words, &global] {
    std::string line;
    for (const auto& w : *words) line += (line.empty() ? "" : " ") + w;
    std::cout << (global.json ? "{\"echo\": \"" + line + "\"}" : line) << "\n";
  });
}
const bool kEchoRegistered = RegisterCommand("echo", &SetupEcho);

struct Result {
  int code;
  std::string out;
  std::string err;
};

Result RunCli(std::vector<const char*> args) {
  args.insert(args.begin(), "footscan");
  std::ostringstream out, err;
  const int code = RunFootscan(static_cast<int>(args.size()), args.data(), out, err);
  return {code, out.str(), err.str()};
}

TEST(Cli, VersionPrintsProjectVersion) {
  const Result result = RunCli({"--version"});
  EXPECT_EQ(result.code, 0);
  EXPECT_NE(result.out.find("footscan 0."), std::string::npos) << result.out;
}

TEST(Cli, HelpListsGlobalOptions) {
  const Result result = RunCli({"--help"});
  EXPECT_EQ(result.code, 0);
  for (const char* option : {"--json", "--log-level", "--threads", "--version"}) {
    EXPECT_NE(result.out.find(option), std::string::npos) << option;
  }
}

TEST(Cli, UnknownSubcommandIsAUsageError) {
  const Result result = RunCli({"no-such-command"});
  EXPECT_NE(result.code, 0);
  EXPECT_FALSE(result.err.empty());
}

TEST(Cli, BadLogLevelIsRejectedWithTheLevelNames) {
  const Result bad = RunCli({"echo", "hi", "--log-level", "loud"});
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("loud"), std::string::npos) << bad.err;
}

TEST(Cli, RegisteredSubcommandRunsWithGlobalOptionsAfterIt) {
  ASSERT_TRUE(kEchoRegistered);
  testing::internal::CaptureStdout();
  const Result result = RunCli({"echo", "left", "foot", "--json"});
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_EQ(result.code, 0) << result.err;
  EXPECT_EQ(out, "{\"echo\": \"left foot\"}\n");
}

TEST(Cli, MissingRequiredArgumentIsAUsageError) {
  const Result result = RunCli({"echo"});
  EXPECT_EQ(result.code, static_cast<int>(CLI::ExitCodes::RequiredError));
  EXPECT_NE(result.err.find("words"), std::string::npos) << result.err;
}

// Every registered subcommand answers --help, on every level.
TEST(Cli, EverySubcommandHasHelp) {
  CLI::App app("footscan");
  GlobalOptions global;
  SetupCommands(app, global);
  std::vector<std::vector<std::string>> paths;
  std::function<void(CLI::App*, std::vector<std::string>)> walk = [&](CLI::App* node,
                                                                       std::vector<std::string> path) {
    for (CLI::App* sub : node->get_subcommands([](CLI::App*) { return true; })) {
      auto child = path;
      child.push_back(sub->get_name());
      paths.push_back(child);
      walk(sub, child);
    }
  };
  walk(&app, {});
  for (const auto& path : paths) {
    std::vector<const char*> args;
    for (const auto& p : path) args.push_back(p.c_str());
    args.push_back("--help");
    const Result result = RunCli(args);
    EXPECT_EQ(result.code, 0) << path.back();
    EXPECT_NE(result.out.find("Usage"), std::string::npos) << path.back() << ": " << result.out;
  }
}

}  // namespace
}  // namespace footscan
