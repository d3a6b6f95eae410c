#include "calib/calibrate_session.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "capture/session_layout.h"
#include "capture/session_reader.h"
#include "calib/detection_cache.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include "core/image.h"
#include "core/parallel.h"
#include "core/progress.h"

namespace footscan {
namespace {

[[noreturn]] void ThrowStatus(const Status& status, const std::filesystem::path& folder) {
  const std::string message = fmt::format("{}: {}", folder.string(), status.ToString());
  if (status.code() == StatusCode::kNotFound) throw NotFound(message);
  throw IoError(message);
}

// The camera of the session, with role/intrinsics from the prior when it has it.
RigCamera SessionRigCamera(const SessionCamera& session_camera, const std::optional<Rig>& prior) {
  RigCamera camera;
  camera.id = session_camera.id;
  camera.name = session_camera.name;
  camera.role = session_camera.role == "under_glass" || session_camera.role == "below"
                    ? CameraRole::kBelow
                    : CameraRole::kAbove;
  if (!prior) return camera;
  const RigCamera* match = nullptr;
  for (const RigCamera& c : prior->cameras) {
    if (c.name == camera.name) match = &c;
  }
  for (const RigCamera& c : prior->cameras) {
    if (match == nullptr && c.id == camera.id) match = &c;
  }
  if (match == nullptr) return camera;
  camera.role = match->role;
  camera.pod = match->pod;
  camera.model = match->model;
  camera.intrinsics = match->intrinsics;
  camera.cam_from_world = match->cam_from_world;
  return camera;
}

cv::Mat GrayOf(const Image& image) {
  const cv::Mat mat = ToCvMat(image);
  cv::Mat gray;
  if (mat.channels() == 3) {
    cv::cvtColor(mat, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = mat;
  }
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U, 1.0 / 256.0);
  return gray;
}

// Reads frameset i and detects the board in each camera's frame (in parallel).
std::vector<CachedCameraDetection> DetectFrameset(const SessionReader& session, size_t i,
                                                  size_t num_cameras, const BoardDefinition& board,
                                                  const DetectOptions& options,
                                                  const std::filesystem::path& folder) {
  Expected<Frameset> set = session.ReadFrameset(i);
  if (!set) ThrowStatus(set.status(), folder);
  std::vector<CachedCameraDetection> cameras(num_cameras);
  ParallelFor(0, num_cameras, [&](size_t c) {
    if (c >= set->frames.size() || !set->frames[c]) {
      cameras[c].dropped = true;
      return;
    }
    const cv::Mat gray = GrayOf(set->frames[c]->image);
    cameras[c].width = gray.cols;
    cameras[c].height = gray.rows;
    cameras[c].detection = DetectBoard(gray, board, options);
  });
  return cameras;
}

// Adds the detections of frameset i to the result (sizes checked, rejections named).
void AddFrameset(size_t i, std::vector<CachedCameraDetection> cameras,
                 const std::filesystem::path& folder, SessionDetections& result) {
  CalibrationData& data = result.data;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (cameras[c].dropped) {
      ++result.num_dropped;
      continue;
    }
    RigCamera& camera = data.cameras[c];
    if (camera.width == 0) {
      camera.width = cameras[c].width;
      camera.height = cameras[c].height;
    } else if (camera.width != cameras[c].width || camera.height != cameras[c].height) {
      throw InvalidArgument(fmt::format("{}: frameset {} of camera {} is {}x{}, its others {}x{}",
                                        folder.string(), i, camera.name, cameras[c].width,
                                        cameras[c].height, camera.width, camera.height));
    }
    ++result.num_images;
    ImageDetection& detection = cameras[c].detection;
    for (const std::string& reason : detection.rejected) {
      result.rejected[c].push_back(fmt::format("frameset {}: {}", i, reason));
    }
    if (detection.faces.empty() && detection.rejected.empty()) {
      result.rejected[c].push_back(fmt::format("frameset {}: no board found", i));
    }
    for (BoardDetection& face : detection.faces) {
      data.views.push_back({static_cast<int>(c), static_cast<int>(i), std::move(face)});
    }
  }
}

}  // namespace

SessionDetections DetectInSession(const std::filesystem::path& folder, const BoardDefinition& board,
                                  const std::optional<std::filesystem::path>& rig_prior_file,
                                  const DetectOptions& options, ProgressReporter* progress,
                                  const std::filesystem::path& cache_folder) {
  board.Check();
  options.Check();
  Expected<SessionReader> session = SessionReader::Open(folder);
  if (!session) ThrowStatus(session.status(), folder);
  SessionDetections result;
  if (rig_prior_file) {
    result.prior_source = rig_prior_file->string();
  } else if (std::filesystem::exists(folder / kRigFile)) {
    result.prior_source = (folder / kRigFile).string();
  }
  if (!result.prior_source.empty()) result.prior = ReadRigFile(result.prior_source);
  CalibrationData& data = result.data;
  data.board = board;
  if (result.prior) data.plate = result.prior->plate;
  for (const SessionCamera& camera : session->cameras()) {
    data.cameras.push_back(SessionRigCamera(camera, result.prior));
  }
  data.num_frames = static_cast<int>(session->num_framesets());
  result.rejected.resize(data.cameras.size());
  std::optional<DetectionCache> cache;
  if (!cache_folder.empty()) cache.emplace(cache_folder, board, options);
  const size_t num_cameras = data.cameras.size();
  for (size_t i = 0; i < session->num_framesets(); ++i) {
    std::optional<std::vector<CachedCameraDetection>> cameras;
    if (cache) cameras = cache->Load(i, num_cameras);
    if (cameras) {
      ++result.num_cached_framesets;
    } else {
      cameras = DetectFrameset(*session, i, num_cameras, board, options, folder);
      if (cache) cache->Store(i, *cameras);
    }
    AddFrameset(i, std::move(*cameras), folder, result);
    if (progress) progress->Advance();
  }
  if (data.views.empty()) {
    throw NotFound(fmt::format("calibration: board \"{}\" ({} {}x{} squares) was found in none of "
                               "the {} frames of session {}; check the board file",
                               board.id, BoardTypeName(board.type), board.squares_x,
                               board.squares_y, result.num_images, folder.string()));
  }
  return result;
}

WorldFrame SessionWorldFrame(const CalibrationData& data) {
  if (!data.plate) return WorldFrame::kFirstCamera;
  for (const RigCamera& camera : data.cameras) {
    if (camera.role == CameraRole::kBelow) return WorldFrame::kBoardOnGlass;
  }
  return WorldFrame::kFirstCamera;
}

}  // namespace footscan
