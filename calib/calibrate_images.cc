#include "calib/calibrate_images.h"

#include <opencv2/imgcodecs.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <map>

#include "core/error.h"
#include "core/progress.h"

namespace footscan {
namespace {

bool IsImageFile(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".png" || extension == ".jpg" || extension == ".jpeg" ||
         extension == ".bmp" || extension == ".tif" || extension == ".tiff" || extension == ".pgm";
}

}  // namespace

std::vector<std::pair<std::string, std::filesystem::path>> ListImageSource(
    const std::string& source) {
  namespace fs = std::filesystem;
  std::vector<std::pair<std::string, fs::path>> files;
  const fs::path path(source);
  const std::string name = path.filename().string();
  const size_t star = name.find('*');
  if (star == std::string::npos) {
    if (!fs::is_directory(path)) {
      throw NotFound(fmt::format("{}: not a directory (give a directory of images or a pattern "
                                 "like DIR/left*.jpg)", source));
    }
    for (const fs::directory_entry& entry : fs::directory_iterator(path)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) {
        files.emplace_back(entry.path().stem().string(), entry.path());
      }
    }
  } else {
    const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
    const std::string prefix = name.substr(0, star);
    const std::string suffix = name.substr(star + 1);
    if (fs::is_directory(folder)) {
      for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
        const std::string file = entry.path().filename().string();
        if (!entry.is_regular_file() || file.size() < prefix.size() + suffix.size() ||
            file.compare(0, prefix.size(), prefix) != 0 ||
            file.compare(file.size() - suffix.size(), suffix.size(), suffix) != 0) {
          continue;
        }
        files.emplace_back(file.substr(prefix.size(), file.size() - prefix.size() - suffix.size()),
                           entry.path());
      }
    }
  }
  if (files.empty()) throw NotFound(fmt::format("{}: no image files", source));
  std::sort(files.begin(), files.end());
  return files;
}

ImageSetDetections DetectInImageSources(const std::vector<std::string>& sources,
                                        const BoardDefinition& board,
                                        const DetectOptions& options,
                                        ProgressReporter* progress) {
  board.Check();
  options.Check();
  ImageSetDetections result;
  result.data.board = board;
  std::vector<std::vector<std::pair<std::string, std::filesystem::path>>> lists;
  std::map<std::string, int> frame_of_key;
  for (const std::string& source : sources) {
    lists.push_back(ListImageSource(source));
    for (const auto& [key, path] : lists.back()) frame_of_key.emplace(key, 0);
  }
  for (auto& [key, index] : frame_of_key) {
    index = static_cast<int>(result.frame_keys.size());
    result.frame_keys.push_back(key);
  }
  result.data.num_frames = static_cast<int>(result.frame_keys.size());
  result.rejected.resize(sources.size());
  for (size_t c = 0; c < sources.size(); ++c) {
    RigCamera camera;
    camera.id = static_cast<camera_id_t>(c + 1);
    camera.name = fmt::format("cam{}", c + 1);
    for (const auto& [key, path] : lists[c]) {
      const cv::Mat image = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
      if (image.empty()) throw IoError(fmt::format("{}: cannot read the image", path.string()));
      if (camera.width == 0) {
        camera.width = image.cols;
        camera.height = image.rows;
      } else if (camera.width != image.cols || camera.height != image.rows) {
        throw InvalidArgument(fmt::format("{}: image is {}x{}, the other images of {} are {}x{}",
                                          path.string(), image.cols, image.rows, sources[c],
                                          camera.width, camera.height));
      }
      ++result.num_images;
      ImageDetection detection = DetectBoard(image, board, options);
      for (const std::string& reason : detection.rejected) {
        result.rejected[c].push_back(fmt::format("{}: {}", path.filename().string(), reason));
      }
      if (detection.faces.empty() && detection.rejected.empty()) {
        result.rejected[c].push_back(fmt::format("{}: no board found", path.filename().string()));
      }
      for (BoardDetection& face : detection.faces) {
        result.data.views.push_back(
            {static_cast<int>(c), frame_of_key.at(key), std::move(face)});
      }
      if (progress) progress->Advance();
    }
    result.data.cameras.push_back(camera);
  }
  if (result.data.views.empty()) {
    throw NotFound(fmt::format("calibration: board \"{}\" ({} {}x{} squares) was found in none of "
                               "the {} images; check the board file against the printed board",
                               board.id, BoardTypeName(board.type), board.squares_x,
                               board.squares_y, result.num_images));
  }
  return result;
}

}  // namespace footscan
