// The report folder of a real calibration (OpenCV's stereo chessboard images, 640 x 480):
// every file is written, the pictures are PNGs of the documented sizes, the plots show what
// they should (coverage where corners are, none where not), report.md has a row per camera.
#include "calib/calib_report_folder.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "calib/calibrate_images.h"
#include "core/error.h"

namespace footscan {
namespace {

const std::string kDataDir = std::string(FOOTSCAN_SOURCE_DIR) + "/tests/data/opencv-chessboard-stereo";

const CalibrationResult& StereoResult() {
  static const CalibrationResult result = [] {
    BoardDefinition board;
    board.id = "opencv-9x6";
    board.type = BoardType::kChessboard;
    board.squares_x = 10;
    board.squares_y = 7;
    board.square_size_m = 1.0;
    board.marker_size_m = 0.5;
    const ImageSetDetections detections =
        DetectInImageSources({kDataDir + "/left*.jpg", kDataDir + "/right*.jpg"}, board);
    CalibrateOptions options;
    options.world = WorldFrame::kFirstCamera;
    options.bundle.num_threads = 2;
    return CalibrateRig(detections.data, options);
  }();
  return result;
}

std::filesystem::path TempFolder(const std::string& name) {
  const std::filesystem::path folder =
      std::filesystem::path(FOOTSCAN_BINARY_DIR) / "tmp" / "calib_report_folder_test" / name;
  std::filesystem::remove_all(folder);
  return folder;
}

bool IsPng(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  return in && std::string(magic, 8) == std::string("\x89PNG\r\n\x1a\n", 8);
}

TEST(CalibrationReportFolderTest, WritesEveryFileAsPngOfTheExpectedSize) {
  const CalibrationResult& result = StereoResult();
  ASSERT_EQ(result.rig.cameras.size(), 2u);
  const std::filesystem::path folder = TempFolder("all");
  const std::vector<std::filesystem::path> files = WriteCalibrationReport(result, folder);
  EXPECT_EQ(files.size(), 2u * 2u + 3u);
  for (const RigCamera& camera : result.rig.cameras) {
    for (const std::string suffix : {"_residuals.png", "_coverage.png"}) {
      const std::filesystem::path path = folder / (camera.name + suffix);
      ASSERT_TRUE(std::filesystem::exists(path)) << path;
      EXPECT_TRUE(IsPng(path)) << path;
      const cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(image.empty()) << path;
      EXPECT_EQ(image.cols, 640) << path;
      EXPECT_EQ(image.rows, 480) << path;
      EXPECT_EQ(image.channels(), 3) << path;
    }
  }
  const cv::Mat histogram = cv::imread((folder / "residual_histogram.png").string());
  EXPECT_TRUE(IsPng(folder / "residual_histogram.png"));
  EXPECT_EQ(histogram.cols, 800);
  EXPECT_EQ(histogram.rows, 480);
  // No temporaries left behind by the atomic writes.
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    ++entries;
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  }
  EXPECT_EQ(entries, 7);
}

TEST(CalibrationReportFolderTest, HtmlEmbedsEveryPictureByRelativePath) {
  const CalibrationResult& result = StereoResult();
  const std::filesystem::path folder = TempFolder("html");
  WriteCalibrationReport(result, folder);
  std::ifstream in(folder / "report.html");
  std::stringstream text;
  text << in.rdbuf();
  const std::string html = text.str();
  ASSERT_FALSE(html.empty());
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("</html>"), std::string::npos);
  // One table row per camera (plus the header row), named.
  size_t rows = 0;
  for (size_t at = html.find("<tr>"); at != std::string::npos; at = html.find("<tr>", at + 1)) ++rows;
  EXPECT_EQ(rows, result.rig.cameras.size() + 1);
  for (const RigCamera& camera : result.rig.cameras) {
    EXPECT_NE(html.find("<td>" + camera.name + "</td>"), std::string::npos) << camera.name;
  }
  // Every PNG of the folder is embedded by its relative name, and every embedded file exists.
  int embedded = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (entry.path().extension() != ".png") continue;
    const std::string name = entry.path().filename().string();
    EXPECT_NE(html.find("<img src=\"" + name + "\""), std::string::npos) << name;
    ++embedded;
  }
  EXPECT_EQ(embedded, 5);
  for (size_t at = html.find("<img src=\""); at != std::string::npos;
       at = html.find("<img src=\"", at + 1)) {
    const size_t begin = at + 10;
    const std::string name = html.substr(begin, html.find('"', begin) - begin);
    EXPECT_TRUE(std::filesystem::exists(folder / name)) << name;
    EXPECT_EQ(name.find('/'), std::string::npos) << name;
  }
  EXPECT_NE(html.find(fmt::format("{:.4f} px", result.bundle.summary.final_rms_px)), std::string::npos);
  EXPECT_NE(html.find("No plate"), std::string::npos);
}

TEST(CalibrationReportFolderTest, MarkdownHasOneRowPerCamera) {
  const CalibrationResult& result = StereoResult();
  const std::filesystem::path folder = TempFolder("markdown");
  WriteCalibrationReport(result, folder);
  std::ifstream in(folder / "report.md");
  std::stringstream text;
  text << in.rdbuf();
  std::istringstream lines(text.str());
  std::string line;
  int table_rows = 0;
  std::vector<std::string> names;
  while (std::getline(lines, line)) {
    if (line.rfind("| ", 0) != 0 || line.rfind("| camera", 0) == 0) continue;
    ++table_rows;
    names.push_back(line.substr(2, line.find(" |", 2) - 2));
  }
  EXPECT_EQ(table_rows, 2);
  ASSERT_EQ(names.size(), 2u);
  EXPECT_EQ(names[0], result.rig.cameras[0].name);
  EXPECT_EQ(names[1], result.rig.cameras[1].name);
  EXPECT_NE(text.str().find(fmt::format("{:.4f} px", result.bundle.summary.final_rms_px)),
            std::string::npos);
  EXPECT_NE(text.str().find("![residual_histogram.png](residual_histogram.png)"), std::string::npos);
  EXPECT_NE(text.str().find("No plate"), std::string::npos);
}

TEST(CalibrationReportFolderTest, CoverageIsColouredOnlyWhereCornersWereSeen) {
  const CalibrationResult& result = StereoResult();
  CalibrationReportOptions options;
  options.coverage_cell_px = 32;
  const cv::Mat map = DrawCoverageMap(result, 0, options);
  // Cells without corners are the neutral grey (200, 200, 200); cells with corners are not.
  std::vector<std::vector<bool>> seen(15, std::vector<bool>(20, false));
  for (const CornerObservation& o : result.input.observations) {
    if (o.camera_index == 0) seen[static_cast<int>(o.pixel.y()) / 32][static_cast<int>(o.pixel.x()) / 32] = true;
  }
  int seen_cells = 0, empty_cells = 0;
  for (int y = 2; y < 15; ++y) {  // rows 0-1 hold the label
    for (int x = 0; x < 20; ++x) {
      const cv::Vec3b pixel = map.at<cv::Vec3b>(y * 32 + 16, x * 32 + 16);
      const bool grey = pixel == cv::Vec3b(200, 200, 200);
      EXPECT_EQ(grey, !seen[y][x]) << x << "," << y;
      seen[y][x] ? ++seen_cells : ++empty_cells;
    }
  }
  EXPECT_GT(seen_cells, 50);
  EXPECT_GT(empty_cells, 0);
}

TEST(CalibrationReportFolderTest, LargeCamerasAreScaledDownAndBadOptionsAreRejected) {
  CalibrationReportOptions options;
  EXPECT_EQ(ReportPlotSize(2448, 2048, options), cv::Size(1024, 857));
  EXPECT_EQ(ReportPlotSize(640, 480, options), cv::Size(640, 480));
  options.coverage_cell_px = 0;
  EXPECT_THROW(WriteCalibrationReport(StereoResult(), TempFolder("bad"), options), InvalidArgument);
  EXPECT_THROW(DrawResidualPlot(StereoResult(), 2, {}), InvalidArgument);
}

}  // namespace
}  // namespace footscan
