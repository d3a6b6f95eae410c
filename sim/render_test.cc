// The renderer puts known geometry where the camera models say: the silhouette of an exact
// sphere and the edges of a plane, through a distorted pinhole camera, to 0.05 px; the ground
// truth (depth, mask) describes the surface that was hit.
#include "sim/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "calib/example_rigs.h"
#include "core/error.h"
#include "sim/render_test_util.h"
#include "sim/scene_primitives.h"

namespace footscan {
namespace {

using render_test::Bisect;
using render_test::RowEdge;

constexpr double kEdgeTolerancePx = 0.05;

RenderOptions PreciseOptions(int samples_per_axis = 16) {
  RenderOptions options;
  options.samples_per_axis = samples_per_axis;
  options.sensor.noise = false;
  options.keep_signal = true;
  return options;
}

Scene DarkScene() {
  Scene scene;
  scene.ambient_irradiance = 1.0;  // uniform light: flat, shading-free regions
  scene.background_radiance = 0.05;
  scene.frame.enabled = false;
  return scene;
}

// The u where the projected 3D curve P(s), s in [lo, hi], crosses image row `row`.
template <typename Curve>
std::optional<double> CurveCrossing(const PinholeCamera& camera, const Rigid3d& cam_from_world,
                                    const Curve& curve, double lo, double hi, double row) {
  auto pixel = [&](double s) { return camera.ProjectFromCam(cam_from_world * curve(s)).pixel; };
  const auto s = Bisect([&](double t) { return pixel(t).y() - row; }, lo, hi);
  if (!s) return std::nullopt;
  return pixel(*s).x();
}

struct EdgeStats {
  int count = 0;
  double max_error_px = 0.0;
};

void CompareEdge(const cv::Mat1f& signal, int row, double expected_u, EdgeStats* stats) {
  const int center = static_cast<int>(std::lround(expected_u));
  const double measured = RowEdge(signal, row, center - 4, center + 4);
  stats->max_error_px = std::max(stats->max_error_px, std::abs(measured - expected_u));
  ++stats->count;
}

TEST(RenderTest, SphereSilhouetteLandsWhereTheCameraModelProjectsIt) {
  const Eigen::Vector3d camera_center(0.05, -0.42, 0.25);
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kAbove, LookAt(camera_center, Eigen::Vector3d(0, 0, 0.04), {0, 0, 1}));
  const Rig rig = render_test::OneCameraRig(camera, /*with_plate=*/false);
  Scene scene = DarkScene();
  SceneSphere sphere;
  sphere.center = Eigen::Vector3d(0.03, 0.0, 0.06);  // off the optical axis: distortion matters
  sphere.radius_m = 0.04;
  sphere.albedo = 0.8;
  scene.spheres.push_back(sphere);
  const FramesetRender frameset = RenderFrameset(scene, rig, PreciseOptions());
  const cv::Mat1f& signal = frameset.cameras[0].signal_dn;

  // The silhouette is the projection of the circle where the view cone touches the sphere.
  const Eigen::Vector3d axis = sphere.center - camera_center;
  const double d = axis.norm(), r = sphere.radius_m;
  const Eigen::Vector3d m = camera_center + axis * ((d * d - r * r) / (d * d));
  const double rho = r * std::sqrt(d * d - r * r) / d;
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.normalized().cross(e1);
  auto circle = [&](double theta) {
    return Eigen::Vector3d(m + rho * (std::cos(theta) * e1 + std::sin(theta) * e2));
  };
  const PinholeCamera pinhole = camera.Pinhole();
  // Rows through the middle of the disc, where the edge is steep; each crossing of the row by
  // the projected circle is found between sampled angles.
  const Eigen::Vector2d disc_center =
      pinhole.ProjectFromCam(camera.cam_from_world * sphere.center).pixel;
  EdgeStats stats;
  for (int row = static_cast<int>(disc_center.y()) - 20; row <= disc_center.y() + 20; row += 4) {
    constexpr int kSteps = 720;
    for (int k = 0; k < kSteps; ++k) {
      const double lo = 2 * std::numbers::pi * k / kSteps, hi = lo + 2 * std::numbers::pi / kSteps;
      const auto u = CurveCrossing(pinhole, camera.cam_from_world, circle, lo, hi, row);
      if (u) CompareEdge(signal, row, *u, &stats);
    }
  }
  EXPECT_EQ(stats.count, 2 * 11);
  EXPECT_LT(stats.max_error_px, kEdgeTolerancePx);
  RecordProperty("sphere_max_edge_error_px", std::to_string(stats.max_error_px));
}

TEST(RenderTest, PlaneEdgesLandWhereTheCameraModelProjectsThem) {
  const Eigen::Vector3d camera_center(-0.12, -0.30, 0.32);
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kAbove, LookAt(camera_center, Eigen::Vector3d(0.01, 0, 0.02), {0, 0, 1}));
  const Rig rig = render_test::OneCameraRig(camera, /*with_plate=*/false);
  Scene scene = DarkScene();
  // A tilted square, 80 mm wide, whose left and right edges run roughly up the image.
  const Eigen::Vector3d center(0.0, 0.02, 0.03);
  const Eigen::Vector3d half_u(0.04, 0.0, 0.004), half_v(0.0, 0.035, 0.012);
  SceneMesh plane = MakeRectangleMesh(center, half_u, half_v);
  plane.albedo = 0.9;
  scene.meshes.push_back(plane);
  const FramesetRender frameset = RenderFrameset(scene, rig, PreciseOptions());
  const cv::Mat1f& signal = frameset.cameras[0].signal_dn;

  const PinholeCamera pinhole = camera.Pinhole();
  EdgeStats stats;
  for (double side : {-1.0, 1.0}) {
    auto edge = [&](double s) { return Eigen::Vector3d(center + side * half_u + s * half_v); };
    for (int row = 20; row < camera.height - 20; row += 3) {
      const auto u = CurveCrossing(pinhole, camera.cam_from_world, edge, -0.9, 0.9, row);
      if (u) CompareEdge(signal, row, *u, &stats);
    }
  }
  EXPECT_GE(stats.count, 16);
  EXPECT_LT(stats.max_error_px, kEdgeTolerancePx);
  RecordProperty("plane_max_edge_error_px", std::to_string(stats.max_error_px));
}

TEST(RenderTest, GroundTruthDepthAndMaskDescribeTheHitSurface) {
  const Eigen::Vector3d camera_center(0.0, -0.4, 0.2);
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kAbove, LookAt(camera_center, Eigen::Vector3d(0, 0, 0.03), {0, 0, 1}));
  const Rig rig = render_test::OneCameraRig(camera, /*with_plate=*/false);
  Scene scene = DarkScene();
  SceneSphere sphere;
  sphere.center = Eigen::Vector3d(0.0, 0.0, 0.03);
  sphere.radius_m = 0.03;
  scene.spheres.push_back(sphere);
  SceneMesh wall = MakeRectangleMesh({0, 0.2, 0.03}, {0.3, 0, 0}, {0, 0, 0.3});
  wall.foreground = false;
  scene.meshes.push_back(wall);
  RenderOptions options = PreciseOptions(1);
  options.hit_ids = true;
  const CameraRender render = RenderFrameset(scene, rig, options).cameras[0];
  const PinholeCamera pinhole = camera.Pinhole();
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  int foreground = 0, background = 0;
  for (int y = 0; y < camera.height; y += 3) {
    for (int x = 0; x < camera.width; x += 3) {
      const double depth = render.depth_m(y, x);
      ASSERT_TRUE(std::isfinite(depth)) << "the wall fills the view";
      const Eigen::Vector3d direction =
          world_from_cam.rotation * pinhole.UnprojectToCam(Eigen::Vector2d(x, y))->normalized();
      const Eigen::Vector3d point = camera_center + depth * direction;
      const bool on_sphere = render.mask.Row(y)[x] == 255;
      if (on_sphere) {
        EXPECT_NEAR((point - sphere.center).norm(), sphere.radius_m, 1e-5);
        EXPECT_EQ(render.mesh_index(y, x), -1);
        ++foreground;
      } else {
        EXPECT_NEAR(point.y(), 0.2, 1e-5);
        EXPECT_EQ(render.mesh_index(y, x), 0);
        ++background;
      }
      const cv::Vec3f stored = render.point_in_world(y, x);
      EXPECT_NEAR((Eigen::Vector3d(stored[0], stored[1], stored[2]) - point).norm(), 0.0, 1e-5);
    }
  }
  EXPECT_GT(foreground, 100);
  EXPECT_GT(background, 100);
}

TEST(RenderTest, SameSeedSameImageAndNoiseChangesWithTheFrame) {
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kAbove, LookAt({0, -0.4, 0.2}, {0, 0, 0.03}, {0, 0, 1}), 64, 48, 120);
  const Rig rig = render_test::OneCameraRig(camera, false);
  Scene scene = DarkScene();
  scene.spheres.push_back(SceneSphere{});
  RenderOptions options;
  const Image a = RenderFrameset(scene, rig, options).cameras[0].image;
  const Image b = RenderFrameset(scene, rig, options).cameras[0].image;
  options.frame_index = 1;
  const Image c = RenderFrameset(scene, rig, options).cameras[0].image;
  int differ_ab = 0, differ_ac = 0;
  for (int y = 0; y < a.height(); ++y) {
    for (int x = 0; x < a.width(); ++x) {
      differ_ab += a.Row(y)[x] != b.Row(y)[x];
      differ_ac += a.Row(y)[x] != c.Row(y)[x];
    }
  }
  EXPECT_EQ(differ_ab, 0);
  EXPECT_GT(differ_ac, a.width() * a.height() / 10);
}

TEST(RenderTest, RejectsBadOptionsAndBelowGlassProjectorWithoutPlate) {
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kAbove, LookAt({0, -0.4, 0.2}, {0, 0, 0.03}, {0, 0, 1}), 32, 24, 60);
  const Rig rig = render_test::OneCameraRig(camera, false);
  Scene scene = DarkScene();
  RenderOptions options;
  options.samples_per_axis = 0;
  EXPECT_THROW(RenderFrameset(scene, rig, options), InvalidArgument);
  options = RenderOptions{};
  options.sensor.gain_dn = -1.0;
  EXPECT_THROW(RenderFrameset(scene, rig, options), InvalidArgument);
  SpecklePatternOptions pattern;
  pattern.width = 32;
  pattern.height = 32;
  scene.projectors.push_back(MakeSpeckleProjector("below", CameraRole::kBelow, {0, 0, -0.3},
                                                  {0, 0, 0}, {0, 1, 0}, 0.8, pattern));
  EXPECT_THROW(RenderFrameset(scene, rig, RenderOptions{}), InvalidArgument);
  EXPECT_NO_THROW(RenderFrameset(scene, render_test::OneCameraRig(camera, true), RenderOptions{}));
  EXPECT_THROW(RenderCameras(scene, render_test::OneCameraRig(camera, true), {7}, RenderOptions{}),
               NotFound);
}

}  // namespace
}  // namespace footscan

namespace footscan {
namespace {

// Looking down at the empty plate: through the glass the camera sees the dark room attenuated
// by one pass, outside it the frame bars (not foreground) and the unattenuated background.
TEST(RenderTest, EmptyPlateShowsBackgroundThroughTheGlassAndTheFrame) {
  const RigCamera camera = render_test::SmallCamera(
      1, CameraRole::kAbove, LookAt({0.0, -0.45, 0.30}, {0.0, -0.16, 0.0}, {0, 0, 1}), 160, 128,
      200.0);
  const Rig rig = render_test::OneCameraRig(camera, /*with_plate=*/true);
  Scene scene;
  scene.background_radiance = 0.1;
  scene.ambient_irradiance = 1.0;
  RenderOptions options;
  options.samples_per_axis = 1;
  options.sensor.noise = false;
  options.keep_signal = true;
  const CameraRender render = RenderFrameset(scene, rig, options).cameras[0];
  const double gain = options.sensor.gain_dn, t = scene.glass_transmittance;
  // One (jittered) sample per pixel: every pixel is exactly one of four radiances.
  int glass = 0, frame = 0, other = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      EXPECT_EQ(render.mask.Row(y)[x], 0);
      const double signal = render.signal_dn(y, x);
      if (std::abs(signal - gain * 0.1 * t) < 1e-3) {
        ++glass;  // the dark room through the plate
      } else if (std::abs(signal - gain * scene.frame.albedo) < 1e-3) {
        ++frame;
      } else if (std::abs(signal - gain * scene.frame.albedo * t) >= 1e-3 &&
                 std::abs(signal - gain * 0.1) >= 1e-3) {
        ++other;  // neither the frame's inner face through the glass nor the room beside it
      }
    }
  }
  EXPECT_EQ(other, 0);
  EXPECT_GT(glass, 1000);
  EXPECT_GT(frame, 200);
}

}  // namespace
}  // namespace footscan
