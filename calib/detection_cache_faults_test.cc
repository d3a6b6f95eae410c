// Damaged or hostile detection cache files (found by fuzz/detection_cache_fuzz): a cached
// detection is used as if just detected, and its corner ids index the board's corners in the
// calibration, so a file whose ids lie outside the board, or that gives no image size for a
// frame that was not dropped, must be ignored (detected again), never returned.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "calib/detection_cache.h"
#include "core/json_io.h"

namespace footscan {
namespace {

class DetectionCacheFaultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = std::filesystem::temp_directory_path() /
              ("footscan_detection_cache_faults_" + std::to_string(::getpid()));
    std::filesystem::remove_all(folder_);
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  // A valid frameset file of one camera with the given corner ids, stored by the cache, then
  // `edit`ed in its JSON.
  nlohmann::json StoredFile(const DetectionCache& cache, std::vector<int> ids) {
    CachedCameraDetection camera;
    camera.width = 640;
    camera.height = 512;
    BoardDetection face;
    face.face = BoardFace::kFront;
    for (int id : ids) {
      face.corner_ids.push_back(id);
      face.pixels.emplace_back(10.0 + id, 20.0);
    }
    camera.detection.faces.push_back(face);
    cache.Store(0, {camera});
    return ReadJsonFile(cache.FramesetFile(0));
  }

  std::filesystem::path folder_;
};

BoardDefinition Board() {
  BoardDefinition board;  // 9 x 7 squares: 48 corners
  board.id = "board";
  return board;
}

TEST_F(DetectionCacheFaultsTest, CornerIdsOutsideTheBoardAreNotReturned) {
  const BoardDefinition board = Board();
  ASSERT_EQ(board.NumCorners(), 48);
  const DetectionCache cache(folder_, board, DetectOptions{});
  nlohmann::json file = StoredFile(cache, {0, 1, 47});
  const auto good = cache.Load(0, 1);
  ASSERT_TRUE(good);
  EXPECT_EQ((*good)[0].detection.faces[0].corner_ids, (std::vector<int>{0, 1, 47}));
  for (int bad : {48, -1, 2147483647}) {
    file["cameras"][0]["faces"][0]["corner_ids"][2] = bad;
    WriteJsonFileAtomic(cache.FramesetFile(0), file);
    EXPECT_FALSE(cache.Load(0, 1)) << "corner id " << bad << " was returned";
  }
}

TEST_F(DetectionCacheFaultsTest, AFrameWithoutImageSizeIsNotReturned) {
  const DetectionCache cache(folder_, Board(), DetectOptions{});
  nlohmann::json file = StoredFile(cache, {3, 4, 5});
  file["cameras"][0]["width"] = 0;
  WriteJsonFileAtomic(cache.FramesetFile(0), file);
  EXPECT_FALSE(cache.Load(0, 1));
  file["cameras"][0]["width"] = 640;
  file["cameras"][0]["height"] = -5;
  WriteJsonFileAtomic(cache.FramesetFile(0), file);
  EXPECT_FALSE(cache.Load(0, 1));
  // A dropped frame has no size and no faces: that is what the cache writes for it.
  file["cameras"][0] = {{"dropped", true}, {"width", 0}, {"height", 0},
                        {"faces", nlohmann::json::array()}, {"rejected", nlohmann::json::array()}};
  WriteJsonFileAtomic(cache.FramesetFile(0), file);
  const auto dropped = cache.Load(0, 1);
  ASSERT_TRUE(dropped);
  EXPECT_TRUE((*dropped)[0].dropped);
}

}  // namespace
}  // namespace footscan
