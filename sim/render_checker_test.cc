// A checkerboard corner, the feature calibration detects, renders where the camera model
// projects the board point: the corner found as the intersection of the two edge lines
// (measured along rows and columns, exact for area sampling) is within 0.05 px of the
// projection, for a board seen from above and for one lying on the glass seen from below.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "calib/example_rigs.h"
#include "calib/refractive_camera.h"
#include "sim/render.h"
#include "sim/render_test_util.h"
#include "sim/scene_primitives.h"

namespace footscan {
namespace {

using render_test::Bisect;

constexpr double kSquare = 0.025;  // checker square, metres (about 19 px in the tests)

// Board frame: origin at a corner between four squares, axes along the squares' edges.
struct Board {
  Eigen::Vector3d origin;
  Eigen::Vector3d axis_x;  // unit
  Eigen::Vector3d axis_y;  // unit
  Eigen::Vector3d At(double x, double y) const { return origin + x * axis_x + y * axis_y; }
};

SceneMesh CheckerMesh(const Board& board) {
  SceneMesh mesh = MakeRectangleMesh(board.origin, 0.06 * board.axis_x, 0.06 * board.axis_y);
  mesh.name = "checker";
  mesh.albedo_function = [board](const Eigen::Vector3d& p) {
    const Eigen::Vector3d d = p - board.origin;
    const int i = static_cast<int>(std::floor(d.dot(board.axis_x) / kSquare));
    const int j = static_cast<int>(std::floor(d.dot(board.axis_y) / kSquare));
    return ((i + j) & 1) ? 0.1 : 0.9;
  };
  return mesh;
}

// Fits x = a + b t + c t^2 by least squares and returns (a, b, c).
Eigen::Vector3d FitQuadratic(const std::vector<Eigen::Vector2d>& t_x) {
  Eigen::MatrixXd a(t_x.size(), 3);
  Eigen::VectorXd b(t_x.size());
  for (size_t i = 0; i < t_x.size(); ++i) {
    const double t = t_x[i].x();
    a.row(static_cast<Eigen::Index>(i)) << 1.0, t, t * t;
    b(static_cast<Eigen::Index>(i)) = t_x[i].y();
  }
  return a.colPivHouseholderQr().solve(b);
}

// Measures the corner near `guess`: samples each board line along rows or columns (whichever
// it crosses more steeply) at 4..10 px from the corner on both sides, fits a quadratic to
// each line, and intersects them.
template <typename Project>
Eigen::Vector2d MeasureCorner(const cv::Mat1f& signal, const Board& board,
                              const Project& project) {
  const Eigen::Vector2d corner = project(board.origin);
  std::vector<Eigen::Vector3d> lines;  // (a, b, c) and whether it is parameterised by rows
  std::vector<bool> by_rows;
  for (const Eigen::Vector3d& axis : {board.axis_x, board.axis_y}) {
    const Eigen::Vector2d direction = project(board.origin + 0.002 * axis) - corner;
    const bool rows = std::abs(direction.y()) > std::abs(direction.x());
    std::vector<Eigen::Vector2d> samples;  // (row or column, edge position)
    for (int offset = -10; offset <= 10; ++offset) {
      if (std::abs(offset) < 4) continue;
      const double line = (rows ? corner.y() : corner.x()) + offset;
      const int index = static_cast<int>(std::lround(line));
      // Where the board line crosses this row (column): bisection on the projected line.
      auto coordinate = [&](double s) {
        const Eigen::Vector2d p = project(board.origin + s * axis);
        return rows ? p.y() - index : p.x() - index;
      };
      const auto s = Bisect(coordinate, -0.02, 0.02);
      if (!s) continue;
      const Eigen::Vector2d p = project(board.origin + *s * axis);
      const int center = static_cast<int>(std::lround(rows ? p.x() : p.y()));
      const double edge = rows ? render_test::RowEdge(signal, index, center - 3, center + 3)
                               : render_test::ColumnEdge(signal, index, center - 3, center + 3);
      samples.emplace_back(index, edge);
    }
    EXPECT_GE(samples.size(), 10u);
    lines.push_back(FitQuadratic(samples));
    by_rows.push_back(rows);
  }
  EXPECT_NE(by_rows[0], by_rows[1]) << "the board lines must cross at a good angle";
  // Intersect: fixed-point iteration on (u, v).
  Eigen::Vector2d p = corner;
  for (int iteration = 0; iteration < 50; ++iteration) {
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector3d& c = lines[k];
      if (by_rows[k]) {
        p.x() = c(0) + c(1) * p.y() + c(2) * p.y() * p.y();
      } else {
        p.y() = c(0) + c(1) * p.x() + c(2) * p.x() * p.x();
      }
    }
  }
  return p;
}

RenderOptions PreciseOptions() {
  RenderOptions options;
  options.samples_per_axis = 12;
  options.sensor.noise = false;
  options.keep_signal = true;
  return options;
}

Scene LitScene() {
  Scene scene;
  scene.ambient_irradiance = 1.0;
  scene.background_radiance = 0.0;
  scene.frame.enabled = false;
  return scene;
}

TEST(RenderCheckerTest, CornerSeenFromAboveLandsAtItsProjection) {
  const Eigen::Vector3d center(0.08, -0.33, 0.27);
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kAbove, LookAt(center, {0.01, 0.0, 0.02}, {0, 0, 1}));
  const Rig rig = render_test::OneCameraRig(camera, false);
  // A tilted board, rotated about its normal so no edge is aligned with the pixel grid.
  const Board board{Eigen::Vector3d(0.012, 0.006, 0.03),
                    Eigen::Vector3d(0.94, 0.30, 0.16).normalized(),
                    Eigen::Vector3d(-0.30, 0.95, 0.08).normalized()};
  Board orthogonal = board;
  orthogonal.axis_y = (board.axis_y - board.axis_y.dot(board.axis_x) * board.axis_x).normalized();
  Scene scene = LitScene();
  scene.meshes.push_back(CheckerMesh(orthogonal));
  const CameraRender render = RenderFrameset(scene, rig, PreciseOptions()).cameras[0];
  const PinholeCamera pinhole = camera.Pinhole();
  auto project = [&](const Eigen::Vector3d& p) {
    return pinhole.ProjectFromCam(camera.cam_from_world * p).pixel;
  };
  const Eigen::Vector2d measured = MeasureCorner(render.signal_dn, orthogonal, project);
  const Eigen::Vector2d expected = project(orthogonal.origin);
  EXPECT_LT((measured - expected).norm(), 0.05)
      << "measured " << measured.transpose() << " expected " << expected.transpose();
  RecordProperty("corner_error_px", std::to_string((measured - expected).norm()));
}

TEST(RenderCheckerTest, CornerOnTheGlassSeenFromBelowLandsAtItsRefractiveProjection) {
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kBelow, LookAt({-0.05, 0.03, -0.30}, {0.0, 0.0, 0.0}, {0, 1, 0}));
  const Rig rig = render_test::OneCameraRig(camera, true);
  const Board board{Eigen::Vector3d(0.006, -0.004, 0.0),
                    Eigen::Vector3d(0.95, 0.31, 0.0).normalized(),
                    Eigen::Vector3d(-0.31, 0.95, 0.0).normalized()};
  Scene scene = LitScene();
  scene.meshes.push_back(CheckerMesh(board));
  const CameraRender render = RenderFrameset(scene, rig, PreciseOptions()).cameras[0];
  const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
  auto project = [&](const Eigen::Vector3d& p) { return refractive.Project(p).pixel; };
  const Eigen::Vector2d measured = MeasureCorner(render.signal_dn, board, project);
  const Eigen::Vector2d expected = project(board.origin);
  EXPECT_LT((measured - expected).norm(), 0.05)
      << "measured " << measured.transpose() << " expected " << expected.transpose();
}

}  // namespace
}  // namespace footscan
