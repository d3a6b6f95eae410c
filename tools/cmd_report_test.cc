// `footscan report` and `footscan export` on a tiny simulated session's fit and recon folders
// (report/report_test_util.h): exit codes, the --json summaries, the files they name, errors.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <iostream>
#include <sstream>

#include "report/report_test_util.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

struct Result {
  int code;
  std::string out;  // the subcommands print on std::cout
  std::string err;
};

Result RunCli(std::vector<std::string> args) {
  args.insert(args.begin(), "footscan");
  std::vector<const char*> argv;
  for (const std::string& arg : args) argv.push_back(arg.c_str());
  std::ostringstream out, err, captured;
  std::streambuf* previous = std::cout.rdbuf(captured.rdbuf());
  const int code = RunFootscan(static_cast<int>(argv.size()), argv.data(), out, err);
  std::cout.rdbuf(previous);
  return {code, out.str() + captured.str(), err.str()};
}

TEST(CmdReport, ReportAndExportOfAFittedSession) {
  const testing::TinySession tiny = testing::MakeTinySession(testing::TestDir("cmd_report_test"));
  const fs::path report = tiny.dir / "report";
  const Result written = RunCli({"report", "--fit", tiny.fit.string(), "--recon", tiny.recon.string(), "--truth",
                                 tiny.truth.string(), "-o", report.string(), "--render-frames", "2", "--json"});
  ASSERT_EQ(written.code, 0) << written.err;
  const nlohmann::json summary = nlohmann::json::parse(written.out);
  EXPECT_EQ(summary["num_fit_frames"], 3);
  EXPECT_EQ(summary["num_rendered_frames"], 2);
  EXPECT_TRUE(summary["evaluated_against_truth"].get<bool>());
  for (const auto& image : summary["images"]) EXPECT_TRUE(fs::exists(report / image.get<std::string>())) << image;
  EXPECT_TRUE(fs::exists(report / "index.html"));

  const fs::path exported = tiny.dir / "export";
  const Result exports = RunCli({"export", tiny.fit.string(), "--recon", tiny.recon.string(), "-o",
                                 exported.string(), "--format", "obj,gltf,csv", "--json"});
  ASSERT_EQ(exports.code, 0) << exports.err;
  const nlohmann::json export_summary = nlohmann::json::parse(exports.out);
  EXPECT_EQ(export_summary["num_exported_frames"], 3);
  EXPECT_EQ(export_summary["gltf"]["num_frames"], 3);
  EXPECT_EQ(export_summary["gltf"]["times_s"], nlohmann::json(tiny.times_s));
  EXPECT_TRUE(fs::exists(exported / "fit.glb"));
  EXPECT_TRUE(fs::exists(exported / "fit.csv"));
  EXPECT_TRUE(fs::exists(exported / "frames" / "000002-scan.obj"));
  EXPECT_FALSE(fs::exists(exported / "frames" / "000002-scan.ply"));  // not asked for

  // Without a recon the frame times come from the frame rate.
  const Result by_rate = RunCli({"export", tiny.fit.string(), "-o", (tiny.dir / "by-rate").string(), "--format",
                                 "gltf", "--frame-rate", "30", "--json"});
  ASSERT_EQ(by_rate.code, 0) << by_rate.err;
  EXPECT_EQ(nlohmann::json::parse(by_rate.out)["gltf"]["times_s"], nlohmann::json({0.0, 1 / 30.0, 2 / 30.0}));
  const Result text = RunCli({"report", "--fit", tiny.fit.string(), "-o", (tiny.dir / "report-text").string()});
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find("Foot measurements"), std::string::npos) << text.out;
}

TEST(CmdReport, ErrorsNameTheProblem) {
  const Result none = RunCli({"report", "-o", testing::TestDir("cmd_report_none").string()});
  EXPECT_EQ(none.code, 1);
  EXPECT_NE(none.err.find("no input"), std::string::npos) << none.err;
  const Result missing = RunCli({"export", testing::TestDir("cmd_report_no_fit").string(), "-o",
                                 testing::TestDir("cmd_report_no_fit_out").string()});
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("fit.json"), std::string::npos) << missing.err;
  const Result format = RunCli({"export", "x", "-o", "y", "--format", "fbx"});
  EXPECT_EQ(format.code, 1);
  EXPECT_NE(format.err.find("fbx"), std::string::npos) << format.err;
}

}  // namespace
}  // namespace footscan
