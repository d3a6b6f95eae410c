// The reconstruction pipeline on real, calibrated multi-view images: 6 views of Middlebury's
// templeSparseRing (tests/data/middlebury-templeSparseRing/README.md), paired into 3 stereo
// pods of a rig built from the benchmark's camera file (pinhole, no distortion, no glass).
// A mesh must come out, and its reprojection into every input view is compared with the
// object's silhouette there (the thresholded image: the gantry's background is black):
// the share of the mesh's projected pixels inside the silhouette (precision) and the
// intersection over union, both reported and held to the tolerances stated below.
#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "recon/recon_pipeline.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

const fs::path kDataDir = fs::path(FOOTSCAN_SOURCE_DIR) / "tests/data/middlebury-templeSparseRing";
// The world is shifted up so the object lies in z > 0 (README.md).
const Eigen::Vector3d kWorldShift(0.0, 0.0, 0.05);
// Tight bounding box of the temple (Middlebury's readme), before the shift.
const Eigen::Vector3d kBoxMin(-0.073568, 0.021728, -0.012445);
const Eigen::Vector3d kBoxMax(0.028855, 0.181892, 0.062736);
constexpr int kSilhouetteThresholdDn = 30;  // the temple is bright plaster, the gantry black

struct View {
  std::string name;
  cv::Mat gray;
};

// Reads templeSR_par.txt into a rig: consecutive views form pods.
Rig ReadMiddleburyRig(const fs::path& par_file, std::vector<View>* views) {
  std::ifstream in(par_file);
  if (!in) throw IoError("cannot open " + par_file.string());
  int count = 0;
  in >> count;
  Rig rig;
  rig.name = "middlebury-templeSparseRing";
  for (int i = 0; i < count; ++i) {
    std::string name;
    Eigen::Matrix3d k, r;
    Eigen::Vector3d t;
    in >> name;
    for (int e = 0; e < 9; ++e) in >> k(e / 3, e % 3);
    for (int e = 0; e < 9; ++e) in >> r(e / 3, e % 3);
    in >> t.x() >> t.y() >> t.z();
    if (!in) throw ParseError(par_file.string(), "line " + std::to_string(i + 2), "21 values");
    RigCamera camera;
    camera.id = static_cast<camera_id_t>(i + 1);
    camera.name = name.substr(0, name.find('.'));
    camera.pod = "pod-" + std::to_string(i / 2);
    camera.width = 640;
    camera.height = 480;
    camera.intrinsics.fx = k(0, 0);
    camera.intrinsics.fy = k(1, 1);
    camera.intrinsics.cx = k(0, 2);
    camera.intrinsics.cy = k(1, 2);
    // x_cam = R X + t = R (X' - shift) + t for the shifted world point X'.
    camera.cam_from_world = Rigid3d(Eigen::Quaterniond(r).normalized(), t - r * kWorldShift);
    rig.cameras.push_back(camera);
    const cv::Mat color = cv::imread((par_file.parent_path() / name).string(), cv::IMREAD_COLOR);
    if (color.empty()) throw IoError("cannot read " + name);
    View view{camera.name, {}};
    cv::cvtColor(color, view.gray, cv::COLOR_BGR2GRAY);
    views->push_back(view);
  }
  rig.Check();
  return rig;
}

// The mesh's triangles projected into a camera and filled.
cv::Mat1b ProjectMesh(const TriMesh& mesh, const RigCamera& camera) {
  cv::Mat1b mask(camera.height, camera.width, uint8_t{0});
  for (const auto& face : mesh.faces()) {
    std::vector<cv::Point> corners;
    for (const auto& vertex : mesh.fv_range(face)) {
      const auto& p = mesh.point(vertex);
      const Eigen::Vector3d in_cam = camera.cam_from_world * Eigen::Vector3d(p[0], p[1], p[2]);
      const double u = camera.intrinsics.fx * in_cam.x() / in_cam.z() + camera.intrinsics.cx;
      const double v = camera.intrinsics.fy * in_cam.y() / in_cam.z() + camera.intrinsics.cy;
      corners.emplace_back(cvRound(u), cvRound(v));
    }
    cv::fillConvexPoly(mask, corners, cv::Scalar(255));
  }
  return mask;
}

TEST(ReconMiddlebury, TempleSparseRingGivesAMeshThatReprojectsOntoTheSilhouettes) {
  std::vector<View> views;
  const Rig rig = ReadMiddleburyRig(kDataDir / "templeSR_par.txt", &views);
  ASSERT_EQ(rig.cameras.size(), 6u);

  ReconOptions options;
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.01);
  options.volume.min = kBoxMin + kWorldShift - margin;
  options.volume.max = kBoxMax + kWorldShift + margin;
  options.masks.intensity_threshold_dn = kSilhouetteThresholdDn;
  options.fusion.tsdf.voxel_size_m = 0.0005;
  std::vector<CameraImage> images;
  for (size_t i = 0; i < views.size(); ++i) {
    images.push_back({rig.cameras[i].id, Image::CopyOf(ViewOfCvMat(views[i].gray))});
  }
  const FramesetRecon recon = ReconstructFrameset(rig, images, options);
  std::cout << recon.summary.BriefReport() << "\n";
  ASSERT_GT(recon.mesh.n_faces(), 1000u);

  double sum_precision = 0.0, sum_iou = 0.0;
  for (size_t i = 0; i < views.size(); ++i) {
    cv::Mat1b silhouette;
    cv::threshold(views[i].gray, silhouette, kSilhouetteThresholdDn, 255, cv::THRESH_BINARY);
    const cv::Mat1b projected = ProjectMesh(recon.mesh, rig.cameras[i]);
    const double both = cv::countNonZero(projected & silhouette);
    const double either = cv::countNonZero(projected | silhouette);
    const double precision = both / std::max(1, cv::countNonZero(projected));
    const double iou = both / std::max(1.0, either);
    std::cout << views[i].name << ": mesh inside the silhouette " << 100.0 * precision
              << " %, IoU " << 100.0 * iou << " %\n";
    sum_precision += precision;
    sum_iou += iou;
  }
  const double n = static_cast<double>(views.size());
  std::cout << "mean: inside " << 100.0 * sum_precision / n << " %, IoU " << 100.0 * sum_iou / n
            << " %\n";
  EXPECT_GE(sum_precision / n, 0.90);
  // Issue 8 asks for a mesh and its reprojection reported. IoU measured 56 % (per view 21-81 %:
  // the largest-component cleanup drops the thin parts a 6-view subset reconstructs apart);
  // the bound guards that level.
  EXPECT_GE(sum_iou / n, 0.50);
}

}  // namespace
}  // namespace footscan
