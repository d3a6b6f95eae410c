// `footscan calibrate --images ...` end to end in-process on OpenCV's stereo chessboard images,
// and `footscan calibrate SESSION` on a small rendered session: the rig, the report folder and
// the exports are written; with a board that is in no image the command fails and writes
// nothing (no rig file, no report, no temporary). A calibration SIGKILLed after its first
// cached detections and started again resumes and writes the same rig as an uninterrupted run
// (issue 13).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/board.h"
#include "calib/calibrate_session_test_util.h"
#include "calib/rig_io.h"
#include "core/file_util.h"
#include "core/json_io.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

const std::string kDataDir = std::string(FOOTSCAN_SOURCE_DIR) + "/tests/data/opencv-chessboard-stereo";

std::filesystem::path TempFolder(const std::string& name) {
  const std::filesystem::path folder =
      std::filesystem::path(FOOTSCAN_BINARY_DIR) / "tmp" / "cmd_calibrate_test" / name;
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  return folder;
}

std::filesystem::path WriteBoard(const std::filesystem::path& folder, int squares_x, int squares_y) {
  BoardDefinition board;
  board.id = "chessboard";
  board.type = BoardType::kChessboard;
  board.squares_x = squares_x;
  board.squares_y = squares_y;
  board.square_size_m = 0.025;
  board.marker_size_m = 0.0125;
  const std::filesystem::path path = folder / "board.json";
  SaveBoardFile(path, {board});
  return path;
}

int RunCommand(std::vector<std::string> args, std::string* out = nullptr) {
  args.insert(args.begin(), "footscan");
  std::vector<const char*> argv;
  for (const std::string& a : args) argv.push_back(a.c_str());
  std::ostringstream out_stream, err_stream;
  // Commands print their summary on std::cout; capture it.
  std::ostringstream captured;
  std::streambuf* old = std::cout.rdbuf(captured.rdbuf());
  const int code = RunFootscan(static_cast<int>(argv.size()), argv.data(), out_stream, err_stream);
  std::cout.rdbuf(old);
  if (out != nullptr) *out = captured.str() + out_stream.str();
  if (code != 0) std::cerr << err_stream.str();
  return code;
}

TEST(CmdCalibrateTest, ImagesWriteRigReportAndExports) {
  const std::filesystem::path folder = TempFolder("ok");
  const std::filesystem::path board = WriteBoard(folder, 10, 7);
  std::string out;
  ASSERT_EQ(RunCommand({"--json", "calibrate", "--images", kDataDir + "/left*.jpg", kDataDir + "/right*.jpg",
                 "--board", board.string(), "-o", (folder / "rig.json").string()},
                &out),
            0);
  const nlohmann::json json = nlohmann::json::parse(out);
  EXPECT_LT(json.at("rms_px").get<double>(), 0.3);
  ASSERT_EQ(json.at("cameras").size(), 2u);
  const std::filesystem::path report = folder / "rig_report";
  EXPECT_EQ(json.at("report").get<std::string>(), report.string());
  const Rig rig = ReadRigFile(folder / "rig.json");
  ASSERT_EQ(rig.cameras.size(), 2u);
  for (const RigCamera& camera : rig.cameras) {
    EXPECT_TRUE(std::filesystem::exists(report / (camera.name + "_residuals.png")));
    EXPECT_TRUE(std::filesystem::exists(report / (camera.name + "_coverage.png")));
    EXPECT_TRUE(std::filesystem::exists(report / "opencv" / (camera.name + ".yaml")));
  }
  EXPECT_TRUE(std::filesystem::exists(report / "residual_histogram.png"));
  EXPECT_TRUE(std::filesystem::exists(report / "report.html"));
  EXPECT_TRUE(std::filesystem::exists(report / "report.md"));
  for (const char* name : {"cameras.txt", "images.txt", "points3D.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(report / "colmap" / name)) << name;
  }
}

TEST(CmdCalibrateTest, NoBoardInAnyImageLeavesNoRigFile) {
  const std::filesystem::path folder = TempFolder("no_board");
  const std::filesystem::path board = WriteBoard(folder, 8, 5);  // not the board in the images
  const std::filesystem::path rig = folder / "rig.json";
  EXPECT_EQ(RunCommand({"calibrate", "--images", kDataDir + "/left0*.jpg", "--board", board.string(),
                 "-o", rig.string(), "--report", (folder / "report").string()}),
            1);
  EXPECT_FALSE(std::filesystem::exists(rig));
  EXPECT_FALSE(std::filesystem::exists(folder / "report"));
  // Only the board file: no temporaries of atomic writes either.
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    ++entries;
    EXPECT_EQ(entry.path().filename(), "board.json");
  }
  EXPECT_EQ(entries, 1);
}

TEST(CmdCalibrateTest, SessionWritesRigWithTheSessionCamerasAndJsonSummary) {
  const std::filesystem::path folder = TempFolder("session");
  const BoardDefinition board = testing::SessionTestBoard();
  SaveBoardFile(folder / "board.json", {board});
  const Rig truth = testing::SessionTestRig();
  testing::WriteBoardSession(folder / "session", truth, board, testing::SessionTestPoses(board, 12, 3));
  std::string out;
  ASSERT_EQ(RunCommand({"--json", "calibrate", (folder / "session").string(), "--board",
                        (folder / "board.json").string(), "-o", (folder / "rig.json").string()},
                       &out),
            0);
  const nlohmann::json json = nlohmann::json::parse(out);
  EXPECT_EQ(json.at("num_images").get<int>(), 24);
  EXPECT_EQ(json.at("rig_prior").get<std::string>(), "");
  ASSERT_EQ(json.at("cameras").size(), 2u);
  EXPECT_EQ(json.at("cameras")[0].at("name"), "left");
  EXPECT_EQ(json.at("cameras")[1].at("id").get<int>(), 22);
  EXPECT_GT(json.at("cameras")[1].at("num_observations").get<int>(), 200);
  EXPECT_LT(json.at("cameras")[0].at("rms_px").get<double>(), 0.3);
  EXPECT_TRUE(json.contains("plate"));
  const Rig rig = ReadRigFile(folder / "rig.json");
  ASSERT_EQ(rig.cameras.size(), 2u);
  EXPECT_NEAR(rig.cameras[0].intrinsics.fx, 600.0, 3.0);
  EXPECT_NEAR(rig.cameras[1].intrinsics.fx, 620.0, 3.1);
  EXPECT_TRUE(std::filesystem::exists(folder / "rig_report" / "report.md"));
  EXPECT_TRUE(std::filesystem::exists(folder / "rig_report" / "right_coverage.png"));
}

TEST(CmdCalibrateTest, SessionWithoutBoardLeavesNoRigFile) {
  const std::filesystem::path folder = TempFolder("session_empty");
  const BoardDefinition board = testing::SessionTestBoard();
  SaveBoardFile(folder / "board.json", {board});
  testing::WriteBoardSession(folder / "session", testing::SessionTestRig(), board,
                             testing::SessionTestPoses(board, 3, 3), /*draw_board=*/false);
  EXPECT_EQ(RunCommand({"calibrate", (folder / "session").string(), "--board",
                        (folder / "board.json").string(), "-o", (folder / "rig.json").string()}),
            1);
  EXPECT_FALSE(std::filesystem::exists(folder / "rig.json"));
  EXPECT_FALSE(std::filesystem::exists(folder / "rig_report"));
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    ++entries;
    EXPECT_TRUE(entry.path().filename() == "board.json" || entry.path().filename() == "session")
        << entry.path();
  }
  EXPECT_EQ(entries, 2);
}

// --truth must be the truth folder of a simulated calibration session; anything else fails
// before detection, naming the folder, and writes nothing.
TEST(CmdCalibrateTest, TruthThatIsNotACalibrationTruthFailsAndWritesNothing) {
  const std::filesystem::path folder = TempFolder("bad_truth");
  const BoardDefinition board = testing::SessionTestBoard();
  SaveBoardFile(folder / "board.json", {board});
  testing::WriteBoardSession(folder / "session", testing::SessionTestRig(), board,
                             testing::SessionTestPoses(board, 4, 3));
  std::string out;
  EXPECT_EQ(RunCommand({"--quiet", "calibrate", (folder / "session").string(), "--board",
                        (folder / "board.json").string(), "-o", (folder / "rig.json").string(),
                        "--truth", (folder / "no-such-truth").string()},
                       &out),
            1);
  EXPECT_FALSE(std::filesystem::exists(folder / "rig.json"));
  EXPECT_FALSE(std::filesystem::exists(folder / "rig_report"));
}

TEST(CmdCalibrateTest, NeedsASessionOrImages) {
  const std::filesystem::path folder = TempFolder("usage");
  const std::filesystem::path board = WriteBoard(folder, 10, 7);
  EXPECT_NE(RunCommand({"calibrate", "--board", board.string(), "-o", (folder / "rig.json").string()}), 0);
  EXPECT_FALSE(std::filesystem::exists(folder / "rig.json"));
}

// The footscan binary of this build tree, started as a child process (stdout and stderr to
// `log`); returns its pid.
pid_t SpawnFootscan(const std::vector<std::string>& args, const std::filesystem::path& log) {
  const std::string binary = std::string(FOOTSCAN_BINARY_DIR) + "/bin/footscan";
  std::vector<std::string> all = {binary};
  all.insert(all.end(), args.begin(), args.end());
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (std::string& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    FILE* out = std::freopen(log.c_str(), "w", stdout);
    if (out != nullptr) ::dup2(::fileno(stdout), 2);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

int WaitFor(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WEXITSTATUS(status);
}

int CountDetectionFiles(const std::filesystem::path& cache) {
  int count = 0;
  std::error_code error;
  for (auto it = std::filesystem::directory_iterator(cache, error);
       !error && it != std::filesystem::directory_iterator(); it.increment(error)) {
    const std::string name = it->path().filename().string();
    count += name != "board.json" && name.size() == 11 && name.ends_with(".json");
  }
  return count;
}

// Issue 13: `footscan calibrate` SIGKILLed once its first framesets' detections are cached,
// then started again, resumes from the cache and writes the same rig file as an uninterrupted
// run, byte for byte (the detections are stored with round-trip precision and the bundle
// adjustment is deterministic for the same detections on one thread).
TEST(CmdCalibrateTest, KilledAndRestartedCalibrationEqualsUninterruptedRun) {
  const std::filesystem::path folder = TempFolder("killed");
  const BoardDefinition board = testing::SessionTestBoard();
  SaveBoardFile(folder / "board.json", {board});
  testing::WriteBoardSession(folder / "session", testing::SessionTestRig(), board,
                             testing::SessionTestPoses(board, 60, 5));
  const std::string session = (folder / "session").string();
  const std::string board_file = (folder / "board.json").string();
  ASSERT_EQ(RunCommand({"--threads", "1", "--quiet", "calibrate", session, "--board", board_file,
                        "-o", (folder / "a.json").string()}),
            0);

  const std::filesystem::path cache = folder / "b_report" / "detections";
  const pid_t pid = SpawnFootscan({"--threads", "1", "--quiet", "calibrate", session, "--board",
                                   board_file, "-o", (folder / "b.json").string()},
                                  folder / "b1.log");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (CountDetectionFiles(cache) < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  ASSERT_EQ(WaitFor(pid), 128 + SIGKILL) << ReadFileToString(folder / "b1.log");
  const int cached = CountDetectionFiles(cache);
  EXPECT_GE(cached, 2);
  EXPECT_LT(cached, 60) << "the calibration finished detecting before it was killed";
  EXPECT_FALSE(std::filesystem::exists(folder / "b.json"));
  // Every file in the cache is complete (atomic writes): each parses.
  for (const auto& entry : std::filesystem::directory_iterator(cache)) {
    EXPECT_NO_THROW(ReadJsonFile(entry.path())) << entry.path();
  }

  std::string out;
  ASSERT_EQ(RunCommand({"--threads", "1", "--json", "calibrate", session, "--board", board_file,
                        "-o", (folder / "b.json").string()},
                       &out),
            0);
  const nlohmann::json json = nlohmann::json::parse(out);
  EXPECT_GE(json.at("num_cached_framesets").get<int>(), cached);
  EXPECT_EQ(json.at("num_images").get<int>(), 120);
  EXPECT_EQ(ReadFileToString(folder / "b.json"), ReadFileToString(folder / "a.json"));
}

}  // namespace
}  // namespace footscan
