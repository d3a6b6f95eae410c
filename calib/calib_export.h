// Exports of a calibrated rig for other tools:
//  - OpenCV YAML per camera (cv::FileStorage): image_width, image_height, camera_matrix,
//    distortion_coefficients (k1 k2 p1 p2 k3), and the extrinsics rotation (3x3, cam_from_world)
//    and translation (m), plus role; cameras below the glass carry "refractive: 1" and the
//    plate, since a pinhole model alone does not describe them.
//  - A COLMAP sparse model in text form (cameras.txt with OPENCV cameras, images.txt with one
//    image per camera at its pose, points3D.txt empty). COLMAP has no refractive model: the
//    entries of cameras below the glass are approximations, marked in the image name suffix
//    "#approx-refractive" and in a header comment.
#pragma once

#include <filesystem>

#include "calib/rig.h"

namespace footscan {

// Writes <folder>/<camera name>.yaml for every camera; creates the folder.
void ExportOpenCvYaml(const Rig& rig, const std::filesystem::path& folder);

// Writes cameras.txt, images.txt, points3D.txt into `folder` (created).
void ExportColmapText(const Rig& rig, const std::filesystem::path& folder);

}  // namespace footscan
