#include "calib/detection_cache.h"

#include <fmt/format.h>

#include <system_error>

#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"

namespace footscan {
namespace {

constexpr const char* kFormat = "footscan-calib-detections";
constexpr int kVersion = 1;
constexpr const char* kBoardFile = "board.json";

nlohmann::json OptionsJson(const DetectOptions& o) {
  return {{"min_corners", o.min_corners},
          {"min_area_fraction", o.min_area_fraction},
          {"subpixel_half_window_px", o.subpixel_half_window_px},
          {"subpixel_max_iterations", o.subpixel_max_iterations},
          {"subpixel_epsilon_px", o.subpixel_epsilon_px},
          {"adaptive_chessboard", o.adaptive_chessboard}};
}

nlohmann::json CameraJson(const CachedCameraDetection& camera) {
  nlohmann::json faces = nlohmann::json::array();
  for (const BoardDetection& face : camera.detection.faces) {
    nlohmann::json pixels = nlohmann::json::array();
    for (const Eigen::Vector2d& p : face.pixels) pixels.push_back({p.x(), p.y()});
    faces.push_back({{"face", face.face == BoardFace::kFront ? "front" : "back"},
                     {"corner_ids", face.corner_ids},
                     {"pixels", pixels}});
  }
  return {{"dropped", camera.dropped}, {"width", camera.width}, {"height", camera.height},
          {"faces", faces}, {"rejected", camera.detection.rejected}};
}

// A cached detection is used as if just detected (its corner ids index the board's corners),
// so everything a detection guarantees is checked: an image size for a frame that was not
// dropped, corner ids of this board, as many pixels as ids.
CachedCameraDetection CameraFromJson(const JsonReader& r, int num_corners) {
  CachedCameraDetection camera;
  camera.dropped = r.Get<bool>("dropped");
  camera.width = r.Get<int>("width");
  camera.height = r.Get<int>("height");
  if (!camera.dropped && (camera.width <= 0 || camera.height <= 0)) {
    r.Fail("width", "expected an image size > 0 for a frame that was not dropped");
  }
  for (const JsonReader& f : r.Array("faces")) {
    BoardDetection face;
    const std::string name = f.Get<std::string>("face");
    if (name != "front" && name != "back") f.Fail("face", "expected \"front\" or \"back\"");
    face.face = name == "front" ? BoardFace::kFront : BoardFace::kBack;
    face.corner_ids = f.Get<std::vector<int>>("corner_ids");
    for (int id : face.corner_ids) {
      if (id < 0 || id >= num_corners) {
        f.Fail("corner_ids", fmt::format("expected corner ids in [0, {}) (the board's corners), got {}",
                                         num_corners, id));
      }
    }
    for (const JsonReader& p : f.Array("pixels")) {
      const std::vector<double> xy = p.As<std::vector<double>>();
      if (xy.size() != 2) p.Fail("", "expected [u, v]");
      face.pixels.emplace_back(xy[0], xy[1]);
    }
    if (face.pixels.size() != face.corner_ids.size()) {
      f.Fail("pixels", "expected as many pixels as corner_ids");
    }
    camera.detection.faces.push_back(std::move(face));
  }
  camera.detection.rejected = r.Get<std::vector<std::string>>("rejected");
  return camera;
}

}  // namespace

DetectionCache::DetectionCache(std::filesystem::path folder, const BoardDefinition& board,
                               const DetectOptions& options)
    : folder_(std::move(folder)), options_(options), num_corners_(board.NumCorners()) {
  std::error_code error;
  const std::filesystem::path board_file = folder_ / kBoardFile;
  bool valid = false;
  if (std::filesystem::exists(board_file, error)) {
    try {
      const std::vector<BoardDefinition> cached = LoadBoardFile(board_file);
      valid = cached.size() == 1 && cached.front() == board;
    } catch (const Error&) {
      valid = false;
    }
  }
  if (!valid && std::filesystem::exists(folder_, error)) {
    FOOTSCAN_LOG_INFO("calib", "detection cache {} is for another board: cleared", folder_.string());
    std::filesystem::remove_all(folder_, error);
  }
  std::filesystem::create_directories(folder_, error);
  if (error) {
    throw IoError(fmt::format("{}: cannot create the detection cache folder: {}", folder_.string(),
                              error.message()));
  }
  if (!valid) SaveBoardFile(board_file, {board});
}

std::filesystem::path DetectionCache::FramesetFile(size_t index) const {
  return folder_ / fmt::format("{:06d}.json", index);
}

std::optional<std::vector<CachedCameraDetection>> DetectionCache::Load(size_t index,
                                                                       size_t num_cameras) const {
  const std::filesystem::path file = FramesetFile(index);
  std::error_code error;
  if (!std::filesystem::exists(file, error)) return std::nullopt;
  try {
    const nlohmann::json doc = ReadJsonFile(file);
    const JsonReader root(doc, file.string());
    if (root.Get<std::string>("format") != kFormat || root.Get<int>("version") != kVersion ||
        root.Get<size_t>("frameset") != index || root.value().at("options") != OptionsJson(options_)) {
      return std::nullopt;
    }
    std::vector<CachedCameraDetection> cameras;
    for (const JsonReader& camera : root.Array("cameras")) cameras.push_back(CameraFromJson(camera, num_corners_));
    if (cameras.size() != num_cameras) return std::nullopt;
    return cameras;
  } catch (const std::exception& e) {
    FOOTSCAN_LOG_WARN("calib", "ignoring the detection cache file {}: {}", file.string(), e.what());
    return std::nullopt;
  }
}

void DetectionCache::Store(size_t index, const std::vector<CachedCameraDetection>& cameras) const {
  nlohmann::json list = nlohmann::json::array();
  for (const CachedCameraDetection& camera : cameras) list.push_back(CameraJson(camera));
  WriteJsonFileAtomic(FramesetFile(index), {{"format", kFormat},
                                            {"version", kVersion},
                                            {"frameset", index},
                                            {"options", OptionsJson(options_)},
                                            {"cameras", list}});
}

}  // namespace footscan
