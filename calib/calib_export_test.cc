// Exports read back: OpenCV YAML through cv::FileStorage, the COLMAP text model through
// COLMAP itself (`colmap model_converter` to binary, Debian's colmap, offscreen).
#include "calib/calib_export.h"

#include <gtest/gtest.h>
#include <opencv2/core/persistence.hpp>

#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "calib/example_rigs.h"
#include "core/file_util.h"

namespace footscan {
namespace {

std::filesystem::path TempFolder(const std::string& name) {
  const std::filesystem::path folder =
      std::filesystem::path(FOOTSCAN_BINARY_DIR) / "test-tmp" / "calib_export" / name;
  std::filesystem::remove_all(folder);
  return folder;
}

TEST(CalibExportTest, OpenCvYamlReadsBack) {
  const Rig rig = MakeExampleLabRig();
  const std::filesystem::path folder = TempFolder("yaml");
  ExportOpenCvYaml(rig, folder);
  for (const RigCamera& camera : rig.cameras) {
    cv::FileStorage storage((folder / (camera.name + ".yaml")).string(), cv::FileStorage::READ);
    ASSERT_TRUE(storage.isOpened()) << camera.name;
    cv::Mat matrix, distortion, translation;
    storage["camera_matrix"] >> matrix;
    storage["distortion_coefficients"] >> distortion;
    storage["translation_cam_from_world_m"] >> translation;
    EXPECT_EQ(static_cast<int>(storage["version"]), 1);
    EXPECT_EQ(static_cast<int>(storage["image_width"]), camera.width);
    EXPECT_DOUBLE_EQ(matrix.at<double>(0, 0), camera.intrinsics.fx);
    EXPECT_DOUBLE_EQ(matrix.at<double>(1, 2), camera.intrinsics.cy);
    EXPECT_DOUBLE_EQ(distortion.at<double>(0, 4), camera.intrinsics.k3);
    EXPECT_DOUBLE_EQ(translation.at<double>(2), camera.cam_from_world.translation.z());
    EXPECT_EQ(static_cast<int>(storage["refractive"]), camera.role == CameraRole::kBelow ? 1 : 0);
  }
}

TEST(CalibExportTest, ColmapTextModelConvertsWithColmap) {
  const Rig rig = MakeExampleLabRig();
  const std::filesystem::path text = TempFolder("colmap-text");
  const std::filesystem::path binary = TempFolder("colmap-bin");
  ExportColmapText(rig, text);
  std::filesystem::create_directories(binary);
  const std::string command = "QT_QPA_PLATFORM=offscreen colmap model_converter --input_path " +
                              text.string() + " --output_path " + binary.string() +
                              " --output_type BIN > " + (binary / "log.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << ReadFileToString(binary / "log.txt");
  EXPECT_TRUE(std::filesystem::exists(binary / "cameras.bin"));
  // cameras.bin: uint64 count, then per camera int32 id, int32 model, uint64 w, h, 8 doubles.
  const std::string bytes = ReadFileToString(binary / "cameras.bin");
  ASSERT_GE(bytes.size(), 8u + 12 * (4 + 4 + 8 + 8 + 8 * 8));
  uint64_t count = 0;
  std::memcpy(&count, bytes.data(), 8);
  EXPECT_EQ(count, rig.cameras.size());
  const std::string images = ReadFileToString(binary / "images.bin");
  EXPECT_NE(images.find("below-heel-a#approx-refractive"), std::string::npos);
}

}  // namespace
}  // namespace footscan
