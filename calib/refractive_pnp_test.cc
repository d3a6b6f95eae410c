// Refractive PnP of one view through the glass slab (calib/refractive_pnp.h): the pinhole PnP
// pose of a board seen through 12 mm of glass is millimetres off; refined through the slab it
// is exact, from the plate normal in the camera frame alone.
#include "calib/refractive_pnp.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <cmath>
#include <numbers>
#include <random>

#include "calib/board.h"
#include "calib/plate_crossing.h"
#include "calib/refractive_camera.h"

namespace footscan {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

BrownConradyIntrinsics LabIntrinsics() {
  return BrownConradyIntrinsics{1700.0, 1702.0, 640.0, 512.0, -0.05, 0.02, 0.0005, -0.0003, 0.0};
}

BoardDefinition Board() {
  BoardDefinition board;
  board.id = "charuco-9x7";
  board.type = BoardType::kCharuco;
  board.squares_x = 9;
  board.squares_y = 7;
  board.square_size_m = 0.02;
  board.marker_size_m = 0.015;
  board.dictionary = "DICT_5X5_100";
  return board;
}

// A view through the glass and its pinhole PnP pose.
struct SlabView {
  Rigid3d cam_from_world;
  Rigid3d world_from_board;
  std::vector<Eigen::Vector3d> corners;  // board frame
  std::vector<Eigen::Vector2d> pixels;
  Rigid3d pinhole_cam_from_board;
};

// Camera at `center` looking at the board centre; the board tilted by `tilt_rad` about x;
// `downward`: the camera above the glass, the board under it.
SlabView MakeView(const Eigen::Vector3d& center, const Eigen::Vector3d& board_center,
                  double tilt_rad, bool downward, double noise_px) {
  const GlassPlate plate;  // top at z = 0, 12 mm, n 1.52
  const BoardDefinition board = Board();
  SlabView view;
  // Board: front face (board -z) towards the camera side of the glass.
  const Eigen::Matrix3d facing = downward ? Eigen::Matrix3d(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()))
                                          : Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()) * facing;
  const Eigen::Vector3d half(0.5 * board.PatternWidth(), 0.5 * board.PatternHeight(), 0.0);
  view.world_from_board = Rigid3d(Eigen::Quaterniond(rotation), board_center - rotation * half);
  // Camera: optical axis towards the board centre.
  const Eigen::Vector3d z = (board_center - center).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitY()).normalized();
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, z.cross(x), z;
  view.cam_from_world = Rigid3d(Eigen::Quaterniond(world_from_cam.transpose()),
                                -(world_from_cam.transpose() * center));
  std::array<double, kPlateNumParams> parameters = plate.ToArray();
  if (downward) {
    const std::array<double, kPlateNumParams> upright = parameters;
    FlippedPlate(upright.data(), parameters.data());
  }
  const std::array<double, kPinholeNumParams> k = LabIntrinsics().ToArray();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const Eigen::Vector3d& corner : BoardCornerPositions(board)) {
    const Eigen::Vector3d point = view.world_from_board * corner;
    Eigen::Vector2d pixel;
    EXPECT_EQ(RefractiveProject(k.data(), view.cam_from_world.rotation.coeffs().data(),
                                view.cam_from_world.translation.data(), parameters.data(),
                                plate.refractive_index, point.data(), pixel.data()),
              ProjectionStatus::kOk);
    pixel += Eigen::Vector2d(noise(rng), noise(rng));
    view.corners.push_back(corner);
    view.pixels.push_back(pixel);
    object.emplace_back(corner.x(), corner.y(), corner.z());
    image.emplace_back(pixel.x(), pixel.y());
  }
  cv::Mat camera_matrix = (cv::Mat_<double>(3, 3) << k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1);
  cv::Mat distortion = (cv::Mat_<double>(5, 1) << k[4], k[5], k[6], k[7], k[8]);
  cv::Mat rvec, tvec;
  cv::solvePnP(object, image, camera_matrix, distortion, rvec, tvec);
  view.pinhole_cam_from_board = Rigid3d::FromAngleAxis(
      Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
      Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  return view;
}

double CentreErrorMm(const Rigid3d& estimate, const Rigid3d& truth) {
  const Eigen::Vector3d centre(0.08, 0.06, 0.0);
  return 1e3 * (estimate * centre - truth * centre).norm();
}

double RotationErrorDeg(const Rigid3d& estimate, const Rigid3d& truth) {
  return Eigen::AngleAxisd(estimate.rotation * truth.rotation.inverse()).angle() / kDeg;
}

SlabInCamera Slab(const SlabView& view, bool downward) {
  const GlassPlate plate;
  const Eigen::Vector3d away = downward ? -plate.normal : plate.normal;
  return SlabInCamera{view.cam_from_world.rotation * away, plate.thickness_m, plate.refractive_index};
}

// A camera 0.35 m under the glass, the board lying 4 cm above it, seen at about 25 deg: PnP
// puts the board about 4 mm nearer; refined through the slab it is within a micron.
TEST(RefractivePnpTest, CameraBelowTheGlass) {
  const SlabView view = MakeView({-0.15, 0.0, -0.35}, {0.0, 0.0, 0.04}, 0.2, false, 0.0);
  const Rigid3d truth = view.cam_from_world * view.world_from_board;
  EXPECT_GT(CentreErrorMm(view.pinhole_cam_from_board, truth), 3.0);
  const std::optional<Rigid3d> refined = RefinePoseThroughSlab(
      LabIntrinsics(), Slab(view, false), view.corners, view.pixels, view.pinhole_cam_from_board);
  ASSERT_TRUE(refined.has_value());
  EXPECT_LT(CentreErrorMm(*refined, truth), 1e-3);
  EXPECT_LT(RotationErrorDeg(*refined, truth), 1e-4);
}

// A camera above the glass seeing a board held 4 cm under it at about 55 deg of incidence:
// the pinhole pose is millimetres off; refined it is within a micron, and with 0.2 px noise
// within 0.3 mm (the noise alone, at 0.5 m).
TEST(RefractivePnpTest, CameraAboveSeeingABoardUnderTheGlass) {
  const SlabView exact = MakeView({-0.40, 0.0, 0.30}, {0.0, 0.0, -0.05}, 0.6, true, 0.0);
  const Rigid3d truth = exact.cam_from_world * exact.world_from_board;
  EXPECT_GT(CentreErrorMm(exact.pinhole_cam_from_board, truth), 3.0);
  const std::optional<Rigid3d> refined = RefinePoseThroughSlab(
      LabIntrinsics(), Slab(exact, true), exact.corners, exact.pixels, exact.pinhole_cam_from_board);
  ASSERT_TRUE(refined.has_value());
  EXPECT_LT(CentreErrorMm(*refined, truth), 1e-3);
  EXPECT_LT(RotationErrorDeg(*refined, truth), 1e-4);

  const SlabView noisy = MakeView({-0.40, 0.0, 0.30}, {0.0, 0.0, -0.05}, 0.6, true, 0.2);
  const std::optional<Rigid3d> from_noisy = RefinePoseThroughSlab(
      LabIntrinsics(), Slab(noisy, true), noisy.corners, noisy.pixels, noisy.pinhole_cam_from_board);
  ASSERT_TRUE(from_noisy.has_value());
  EXPECT_LT(CentreErrorMm(*from_noisy, truth), 0.3);
}

// The camera's rotation relative to the glass is only known roughly before the adjustment:
// a normal 0.5 deg off moves the refined pose by a small fraction of the pinhole error.
TEST(RefractivePnpTest, ToleratesARoughNormal) {
  const SlabView view = MakeView({-0.15, 0.0, -0.35}, {0.0, 0.0, 0.04}, 0.2, false, 0.0);
  const Rigid3d truth = view.cam_from_world * view.world_from_board;
  SlabInCamera slab = Slab(view, false);
  slab.normal_in_cam = Eigen::AngleAxisd(0.5 * kDeg, Eigen::Vector3d::UnitX()) * slab.normal_in_cam;
  const std::optional<Rigid3d> refined = RefinePoseThroughSlab(
      LabIntrinsics(), slab, view.corners, view.pixels, view.pinhole_cam_from_board);
  ASSERT_TRUE(refined.has_value());
  EXPECT_LT(CentreErrorMm(*refined, truth), 0.1 * CentreErrorMm(view.pinhole_cam_from_board, truth));
}

// A board nearer than twice the slab thickness cannot lie beyond the slab: no refinement; nor
// with mismatched corners and pixels.
TEST(RefractivePnpTest, RejectsImpossibleGeometry) {
  const SlabView view = MakeView({-0.15, 0.0, -0.35}, {0.0, 0.0, 0.04}, 0.2, false, 0.0);
  SlabInCamera slab = Slab(view, false);
  slab.thickness_m = 0.3;
  EXPECT_FALSE(RefinePoseThroughSlab(LabIntrinsics(), slab, view.corners, view.pixels,
                                     view.pinhole_cam_from_board)
                   .has_value());
  std::vector<Eigen::Vector2d> fewer = view.pixels;
  fewer.pop_back();
  EXPECT_FALSE(RefinePoseThroughSlab(LabIntrinsics(), Slab(view, false), view.corners, fewer,
                                     view.pinhole_cam_from_board)
                   .has_value());
}

}  // namespace
}  // namespace footscan
