#include "calib/calib_export.h"

#include <opencv2/core/eigen.hpp>
#include <opencv2/core/persistence.hpp>

#include <fmt/format.h>

#include "core/error.h"
#include "core/file_util.h"

namespace footscan {
namespace {

void CreateFolder(const std::filesystem::path& folder) {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) throw IoError(fmt::format("{}: cannot create the folder: {}", folder.string(), error.message()));
}

}  // namespace

void ExportOpenCvYaml(const Rig& rig, const std::filesystem::path& folder) {
  CreateFolder(folder);
  for (const RigCamera& camera : rig.cameras) {
    const BrownConradyIntrinsics& k = camera.intrinsics;
    const cv::Mat matrix = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    const cv::Mat distortion = (cv::Mat_<double>(1, 5) << k.k1, k.k2, k.p1, k.p2, k.k3);
    cv::Mat rotation;
    cv::eigen2cv(Eigen::Matrix3d(camera.cam_from_world.rotation.toRotationMatrix()), rotation);
    cv::Mat translation;
    cv::eigen2cv(Eigen::Vector3d(camera.cam_from_world.translation), translation);
    cv::FileStorage storage(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    storage << "format" << "footscan-opencv-camera" << "version" << 1;
    storage << "name" << camera.name << "role" << std::string(CameraRoleName(camera.role));
    storage << "image_width" << camera.width << "image_height" << camera.height;
    storage << "camera_matrix" << matrix << "distortion_coefficients" << distortion;
    storage << "rotation_cam_from_world" << rotation << "translation_cam_from_world_m" << translation;
    const bool refractive = camera.role == CameraRole::kBelow && rig.plate.has_value();
    storage << "refractive" << (refractive ? 1 : 0);
    if (refractive) {
      const GlassPlate& plate = *rig.plate;
      storage << "plate_normal" << std::vector<double>{plate.normal.x(), plate.normal.y(), plate.normal.z()};
      storage << "plate_offset_m" << plate.offset_m << "plate_thickness_m" << plate.thickness_m;
      storage << "plate_refractive_index" << plate.refractive_index;
    }
    WriteFileAtomic(folder / (camera.name + ".yaml"), storage.releaseAndGetString());
  }
}

void ExportColmapText(const Rig& rig, const std::filesystem::path& folder) {
  CreateFolder(folder);
  std::string cameras =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
      "# footscan: OPENCV = fx fy cx cy k1 k2 p1 p2 (k3 is not in COLMAP's OPENCV model);\n"
      "# cameras below the glass are pinhole approximations (COLMAP has no refractive model).\n";
  std::string images =
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  int index = 1;
  for (const RigCamera& camera : rig.cameras) {
    const BrownConradyIntrinsics& k = camera.intrinsics;
    cameras += fmt::format("{} OPENCV {} {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n",
                           index, camera.width, camera.height, k.fx, k.fy, k.cx, k.cy, k.k1, k.k2,
                           k.p1, k.p2);
    const Eigen::Quaterniond& q = camera.cam_from_world.rotation;
    const Eigen::Vector3d& t = camera.cam_from_world.translation;
    const bool approximate = camera.role == CameraRole::kBelow;
    images += fmt::format("{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {} {}{}\n\n",
                          index, q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z(), index,
                          camera.name, approximate ? "#approx-refractive" : "");
    ++index;
  }
  WriteFileAtomic(folder / "cameras.txt", cameras);
  WriteFileAtomic(folder / "images.txt", images);
  WriteFileAtomic(folder / "points3D.txt",
                  "# 3D point list with one line of data per point:\n"
                  "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n");
}

}  // namespace footscan
