// End to end on rendered images: calibration framesets of a reduced lab rig (2 pods above,
// 1 pod below the glass: 6 cameras at 640 x 512 px, the lab field of view) rendered by the
// simulator (sim/render.h) with the board poses of sim/calib_scenes.h, a double-sided ChArUco
// board textured with its printed faces (calib/board.h RenderBoardTexture), detected by the
// real detector (calib/detect.h) and calibrated (calib/calibrate.h), with the errors against
// the true rig. Reduced so that the binary stays fast: 24 moving poses and 1 on the glass,
// images of 640 x 512 px (fx 850) instead of 1280 x 1024 (fx 1700), 4 samples per pixel.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "calib/calib_eval.h"
#include "calib/calibrate.h"
#include "calib/detect.h"
#include "calib/plate_crossing.h"
#include "calib/rig_layout.h"
#include "core/image.h"
#include "sim/calib_scenes.h"
#include "sim/render.h"
#include "sim/scene_primitives.h"

namespace footscan {
namespace {

constexpr double kPaperBlack = 0.05;
constexpr double kPaperWhite = 0.85;

Rig ReducedLabRig() {
  LabRigOptions options;
  options.above_pods = 2;
  options.above_elevations_rad = {0.55, 0.75};  // 31.5 and 43 degrees
  options.below_pods = 1;
  options.width = 640;
  options.height = 512;
  options.focal_px = 850.0;
  return MakeLabRig(options);
}

BoardDefinition RenderBoard() {
  BoardDefinition board;
  board.id = "render-charuco-7x5-30mm-double";
  board.squares_x = 7;
  board.squares_y = 5;
  board.square_size_m = 0.030;
  board.marker_size_m = 0.022;
  board.dictionary = "DICT_5X5_100";
  board.margin_m = 0.008;
  board.double_sided = DoubleSidedOptions{0.004, -1};
  return board;
}

// The board as a slab: the front texture on z = 0, the back texture on z = thickness.
SceneMesh BoardMesh(const BoardDefinition& board, const std::shared_ptr<const BoardTexture>& front,
                    const std::shared_ptr<const BoardTexture>& back, const Rigid3d& world_from_board) {
  SceneMesh mesh = MakeBoxMesh(Eigen::Vector3d(-board.margin_m, -board.margin_m, 0.0),
                               Eigen::Vector3d(board.PatternWidth() + board.margin_m,
                                               board.PatternHeight() + board.margin_m,
                                               board.Thickness()));
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const Eigen::Vector3d p = mesh.vertices.row(v).transpose();
    mesh.vertices.row(v) = (world_from_board * p).transpose();
  }
  mesh.name = board.id;
  mesh.foreground = false;
  mesh.smooth_shading = false;
  const Rigid3d board_from_world = world_from_board.Inverse();
  const Rigid3d back_from_board = FrontFromBack(board).Inverse();
  const double thickness = board.Thickness();
  mesh.albedo_function = [=](const Eigen::Vector3d& p) {
    const Eigen::Vector3d in_board = board_from_world * p;
    const Eigen::Vector3d in_back = back_from_board * in_board;
    const double grey = in_board.z() < 0.5 * thickness ? front->Sample(in_board.x(), in_board.y())
                                                       : back->Sample(in_back.x(), in_back.y());
    return kPaperBlack + (kPaperWhite - kPaperBlack) * grey;
  };
  return mesh;
}

struct RenderedCalibration {
  Rig truth;
  CalibScene scene;
  CalibrationData data;
  int world_frame = -1;              // the board on the glass at the centre
  Eigen::Vector2d world_center_xy;   // its centre and yaw (from the scene's truth)
  double world_yaw_rad = 0.0;
  double detector_rms_px = 0.0;      // detected corners against the true projections
  Eigen::Vector2d detector_mean_px = Eigen::Vector2d::Zero();  // their mean (a bias)
  double detector_median_px = 0.0;   // median error length
  double detector_inlier_rms_px = 0.0;  // RMS of the corners within 1 px of the truth
  int num_detector_outliers = 0;        // corners more than 1 px off (mis-interpolated)
  int num_corners = 0;
};

// Renders every frameset, detects the board in every image and keeps the accepted faces.
const RenderedCalibration& Rendered() {
  static const RenderedCalibration rendered = [] {
    RenderedCalibration r;
    r.truth = ReducedLabRig();
    const BoardDefinition board = RenderBoard();
    CalibSceneOptions scene_options;
    scene_options.moving_board = board;
    scene_options.glass_board = board;
    scene_options.moving_poses = 24;
    scene_options.volume_half_x_m = 0.06;
    scene_options.volume_half_y_m = 0.04;
    scene_options.max_height_m = 0.12;
    scene_options.seed = 3;
    r.scene = MakeCalibScene(r.truth, scene_options);
    const auto front = std::make_shared<const BoardTexture>(RenderBoardTexture(board, BoardFace::kFront, 90));
    const auto back = std::make_shared<const BoardTexture>(RenderBoardTexture(board, BoardFace::kBack, 90));
    r.data.board = board;
    r.data.plate = r.truth.plate;  // nominal plate: normal +z, caliper thickness
    r.data.num_frames = static_cast<int>(r.scene.poses.size());
    for (const RigCamera& camera : r.truth.cameras) {
      RigCamera start = camera;
      start.intrinsics = BrownConradyIntrinsics{};
      start.cam_from_world = Rigid3d::Identity();
      r.data.cameras.push_back(start);
    }
    RenderOptions render_options;
    render_options.ground_truth = false;
    const std::vector<Eigen::Vector3d> corners[2] = {BoardCornerPositions(board, BoardFace::kFront),
                                                     BoardCornerPositions(board, BoardFace::kBack)};
    double sum2 = 0.0;
    std::vector<double> lengths;
    for (const CalibBoardPose& pose : r.scene.poses) {
      Scene scene;
      scene.ambient_irradiance = 1.0;
      scene.meshes.push_back(BoardMesh(board, front, back, pose.world_from_board));
      render_options.frame_index = static_cast<uint64_t>(pose.frameset);
      const FramesetRender frameset = RenderFrameset(scene, r.truth, render_options);
      for (size_t c = 0; c < r.truth.cameras.size(); ++c) {
        const ImageDetection detection = DetectBoard(ToCvMat(frameset.cameras[c].image), board);
        for (const BoardDetection& face : detection.faces) {
          for (size_t i = 0; i < face.size(); ++i) {
            const Eigen::Vector3d point =
                pose.world_from_board * corners[face.face == BoardFace::kFront ? 0 : 1][face.corner_ids[i]];
            const ProjectionResult truth_pixel =
                ProjectAcrossPlate(r.truth.cameras[c], &*r.truth.plate, point);
            if (truth_pixel.ok()) {
              const Eigen::Vector2d difference = face.pixels[i] - truth_pixel.pixel;
              sum2 += difference.squaredNorm();
              r.detector_mean_px += difference;
              lengths.push_back(difference.norm());
              ++r.num_corners;
            }
          }
          r.data.views.push_back({static_cast<int>(c), pose.frameset, face});
        }
      }
      if (pose.on_glass && (r.world_frame < 0 || std::abs(pose.world_from_board.translation.x()) <
                                                      std::abs(r.scene.poses[r.world_frame].world_from_board.translation.x()))) {
        r.world_frame = pose.frameset;
      }
    }
    r.detector_rms_px = r.num_corners > 0 ? std::sqrt(sum2 / r.num_corners) : 0.0;
    r.detector_mean_px /= std::max(r.num_corners, 1);
    std::sort(lengths.begin(), lengths.end());
    r.detector_median_px = lengths.empty() ? 0.0 : lengths[lengths.size() / 2];
    double inlier_sum2 = 0.0;
    for (double length : lengths) {
      if (length <= 1.0) inlier_sum2 += length * length;
    }
    r.num_detector_outliers = static_cast<int>(
        std::count_if(lengths.begin(), lengths.end(), [](double length) { return length > 1.0; }));
    r.detector_inlier_rms_px =
        std::sqrt(inlier_sum2 / std::max<int>(1, r.num_corners - r.num_detector_outliers));
    const Rigid3d& on_glass = r.scene.poses.at(r.world_frame).world_from_board;
    const Eigen::Matrix3d rotation = on_glass.rotation.toRotationMatrix();
    r.world_yaw_rad = std::atan2(rotation(1, 0), rotation(0, 0));
    const Eigen::Vector3d center =
        on_glass * Eigen::Vector3d(0.5 * board.PatternWidth(), 0.5 * board.PatternHeight(), 0.0);
    r.world_center_xy = center.head<2>();
    return r;
  }();
  return rendered;
}

TEST(CalibRender, DetectorFindsTheBoardWithSubpixelAccuracy) {
  const RenderedCalibration& r = Rendered();
  ASSERT_GE(r.world_frame, 0);
  // The world pose is recovered exactly from the scene's truth.
  const Rigid3d expected = BoardLyingOnGlass(r.data.board, r.world_center_xy, r.world_yaw_rad);
  const Rigid3d& truth = r.scene.poses[r.world_frame].world_from_board;
  EXPECT_LT((expected.translation - truth.translation).norm(), 1e-9);
  EXPECT_LT(expected.rotation.angularDistance(truth.rotation), 1e-9);
  // Every camera has views, and every camera below sees the back of the board on the glass.
  std::vector<int> views(r.truth.cameras.size(), 0);
  for (const CalibrationView& view : r.data.views) {
    ++views[view.camera_index];
    if (view.frame_index == r.world_frame && r.truth.cameras[view.camera_index].role == CameraRole::kBelow) {
      EXPECT_EQ(view.detection.face, BoardFace::kBack);
    }
  }
  for (size_t c = 0; c < views.size(); ++c) EXPECT_GE(views[c], 4) << r.truth.cameras[c].name;
  EXPECT_GT(r.num_corners, 1000);
  // Subpixel corners on rendered, noisy, anti-aliased images; a few corners are more than 1 px
  // off (measured 2.3 %), which the bundle adjustment drops as outliers.
  EXPECT_LT(r.detector_median_px, 0.15);
  EXPECT_LT(r.detector_inlier_rms_px, 0.25);
  EXPECT_LT(r.num_detector_outliers, r.num_corners / 20);
  fmt::print("detector: {} corners in {} views, RMS {:.4f} px against the true projections, "
             "median {:.4f} px, within 1 px: RMS {:.4f} px ({} corners farther), mean ({:.4f}, {:.4f}) px\n",
             r.num_corners, r.data.views.size(), r.detector_rms_px, r.detector_median_px,
             r.detector_inlier_rms_px, r.num_detector_outliers,
             r.detector_mean_px.x(), r.detector_mean_px.y());
  for (size_t c = 0; c < views.size(); ++c) fmt::print("  {}: {} views\n", r.truth.cameras[c].name, views[c]);
}

TEST(CalibRender, CalibratesTheRenderedRig) {
  const RenderedCalibration& r = Rendered();
  CalibrateOptions options;
  options.world_frame_index = r.world_frame;
  options.world_board_center_xy = r.world_center_xy;
  options.world_board_yaw_rad = r.world_yaw_rad;
  // No board under the glass in these scenes (the renderer shows the cameras above only the
  // dark room through the glass): the thickness is the caliper value (REFRACTION.md).
  options.bundle.estimate_plate_thickness = false;
  options.bundle.num_threads = 2;
  const CalibrationResult result = CalibrateRig(r.data, options);
  const RigCalibrationError error = CompareRigs(result.rig, r.truth);
  fmt::print("rendered rig: RMS {:.4f} px (detector within 1 px {:.4f} px), {} corners, {} outliers\n{}",
             result.bundle.summary.final_rms_px, r.detector_inlier_rms_px,
             result.bundle.summary.num_observations, result.bundle.summary.num_outliers,
             RigCalibrationErrorText(error));
  // The reprojection RMS of the inliers is at the detector's own error level.
  EXPECT_NEAR(result.bundle.summary.final_rms_px, r.detector_inlier_rms_px, 0.2 * r.detector_inlier_rms_px);
  // 25 framesets (about 22 views per camera) at half the lab rig's resolution. Measured:
  // centres 0.98 mm, rotations 0.30 deg (the principal points of the cameras above, up to
  // 4.5 px off, trade against their pan), focal 0.14 %, plate normal 0.08 deg.
  EXPECT_LT(error.max_center_error_mm, 1.5) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_rotation_error_deg, 0.45) << RigCalibrationErrorText(error);
  EXPECT_LT(error.max_focal_error_percent, 0.25) << RigCalibrationErrorText(error);
  ASSERT_TRUE(error.plate_normal_error_deg.has_value());
  EXPECT_LT(*error.plate_normal_error_deg, 0.15) << RigCalibrationErrorText(error);
}

}  // namespace
}  // namespace footscan
