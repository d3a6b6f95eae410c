// Cameras and projectors under the glass: the renderer's refracted rays agree with the
// calibration model's exact forward projection (calib/refractive_camera.h). A dark marker on a
// plane lying on the glass top lands where RefractiveCamera::Project puts it (0.05 px), a dot
// cast by a projector under the glass lands where the model says, and the ground-truth depth
// along the refracted ray reaches the glass top.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "calib/example_rigs.h"
#include "calib/refractive_camera.h"
#include "sim/render.h"
#include "sim/render_test_util.h"
#include "sim/scene_primitives.h"

namespace footscan {
namespace {

const Eigen::Vector3d kMarkerCenter(0.008, -0.004, 0.0);
constexpr double kMarkerRadius = 0.004;

RigCamera BelowCamera() {
  return render_test::SmallCamera(
      1, CameraRole::kBelow, LookAt({0.07, 0.04, -0.30}, {0.0, 0.0, 0.0}, {0, 1, 0}), 200, 160,
      900.0);
}

Scene MarkedPlaneScene() {
  Scene scene;
  scene.ambient_irradiance = 1.0;
  scene.background_radiance = 0.0;
  SceneMesh plane = MakeRectangleMesh({0, 0, 0}, {0.06, 0, 0}, {0, 0.06, 0});
  plane.name = "marked_plane";
  plane.albedo_function = [](const Eigen::Vector3d& p) {
    return (p - kMarkerCenter).norm() < kMarkerRadius ? 0.1 : 0.9;
  };
  scene.meshes.push_back(plane);
  return scene;
}

RenderOptions PreciseOptions() {
  RenderOptions options;
  options.samples_per_axis = 12;
  options.sensor.noise = false;
  options.keep_signal = true;
  return options;
}

// Weighted centroid of (white - signal) in a window: the dark marker's image centroid.
Eigen::Vector2d DarkCentroid(const cv::Mat1f& signal, const Eigen::Vector2d& guess, int reach,
                             double white, double black) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double weight = 0.0;
  for (int y = static_cast<int>(guess.y()) - reach; y <= guess.y() + reach; ++y) {
    for (int x = static_cast<int>(guess.x()) - reach; x <= guess.x() + reach; ++x) {
      const double w = (white - signal(y, x)) / (white - black);
      sum += w * Eigen::Vector2d(x, y);
      weight += w;
    }
  }
  return sum / weight;
}

// Centroid of the region bounded by the projected marker outline (shoelace formula).
Eigen::Vector2d ProjectedDiscCentroid(const RefractiveCamera& camera) {
  constexpr int kPoints = 2000;
  std::vector<Eigen::Vector2d> outline;
  for (int k = 0; k < kPoints; ++k) {
    const double a = 2.0 * std::numbers::pi * k / kPoints;
    const Eigen::Vector3d point =
        kMarkerCenter + kMarkerRadius * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
    const ProjectionResult result = camera.Project(point);
    EXPECT_TRUE(result.ok());
    outline.push_back(result.pixel);
  }
  double area = 0.0;
  Eigen::Vector2d moment = Eigen::Vector2d::Zero();
  for (int k = 0; k < kPoints; ++k) {
    const Eigen::Vector2d& p = outline[k];
    const Eigen::Vector2d& q = outline[(k + 1) % kPoints];
    const double cross = p.x() * q.y() - q.x() * p.y();
    area += 0.5 * cross;
    moment += cross * (p + q) / 6.0;
  }
  return moment / area;
}

TEST(RenderRefractionTest, MarkerOnTheGlassLandsWhereTheRefractiveModelProjectsIt) {
  const RigCamera camera = BelowCamera();
  const Rig rig = render_test::OneCameraRig(camera, /*with_plate=*/true);
  const Scene scene = MarkedPlaneScene();
  const CameraRender render = RenderFrameset(scene, rig, PreciseOptions()).cameras[0];

  const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
  const Eigen::Vector2d expected = ProjectedDiscCentroid(refractive);
  const double gain = RenderOptions{}.sensor.gain_dn * scene.glass_transmittance;
  const Eigen::Vector2d measured =
      DarkCentroid(render.signal_dn, expected, 18, gain * 0.9, gain * 0.1);
  EXPECT_LT((measured - expected).norm(), 0.05)
      << "measured " << measured.transpose() << " expected " << expected.transpose();
  RecordProperty("marker_error_px", std::to_string((measured - expected).norm()));

  // Without the glass the marker would be far off: the test sees refraction.
  const ProjectionResult pinhole_only =
      camera.Pinhole().ProjectFromCam(camera.cam_from_world * kMarkerCenter);
  EXPECT_GT((pinhole_only.pixel - expected).norm(), 3.0);
}

TEST(RenderRefractionTest, DepthAlongTheRefractedRayReachesTheGlassTop) {
  const RigCamera camera = BelowCamera();
  const Rig rig = render_test::OneCameraRig(camera, true);
  RenderOptions options;
  options.samples_per_axis = 1;
  const CameraRender render = RenderFrameset(MarkedPlaneScene(), rig, options).cameras[0];
  const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
  int checked = 0;
  for (int y = 0; y < camera.height; y += 7) {
    for (int x = 0; x < camera.width; x += 7) {
      const auto ray = refractive.Unproject(Eigen::Vector2d(x, y));
      ASSERT_TRUE(ray.has_value());
      ASSERT_EQ(render.mask.Row(y)[x], 255) << "the plane fills the view";
      const Eigen::Vector3d point = ray->origin + render.depth_m(y, x) * ray->direction;
      EXPECT_NEAR(point.z(), 0.0, 1e-6);
      EXPECT_NEAR(render.depth_m(y, x), 0.0, 1e-6);  // the plane lies on the glass top
      ++checked;
    }
  }
  EXPECT_GT(checked, 500);
}

TEST(RenderRefractionTest, DotFromAProjectorUnderTheGlassLandsWhereTheModelSays) {
  const RigCamera camera = BelowCamera();
  const Rig rig = render_test::OneCameraRig(camera, true);
  Scene scene = MarkedPlaneScene();
  scene.meshes[0].albedo_function = nullptr;
  scene.meshes[0].albedo = 0.8;
  scene.ambient_irradiance = 0.0;
  scene.background_radiance = 0.0;
  // A projector beside the camera with one small Gaussian dot off its axis.
  SpecklePatternOptions pattern_options;
  pattern_options.width = 64;
  pattern_options.height = 48;
  Projector projector = MakeSpeckleProjector("below", CameraRole::kBelow, {-0.03, 0.0, -0.28},
                                             {0.0, 0.0, 0.0}, {0, 1, 0}, 0.3, pattern_options);
  // At a pattern pixel, so the bilinear reconstruction of the sampled dot is symmetric about it.
  const Eigen::Vector2d dot(37.0, 19.0);
  for (int y = 0; y < projector.pattern.height; ++y) {
    for (int x = 0; x < projector.pattern.width; ++x) {
      const double r2 = (Eigen::Vector2d(x, y) - dot).squaredNorm();
      projector.pattern.values[static_cast<size_t>(y) * projector.pattern.width + x] =
          static_cast<float>(std::exp(-0.5 * r2 / (0.5 * 0.5)));
    }
  }
  scene.projectors.push_back(projector);
  const CameraRender render = RenderFrameset(scene, rig, PreciseOptions()).cameras[0];

  // Where the dot lands: the projector pixel's ray refracted through the plate.
  const RefractiveCamera projector_model(
      PinholeCamera(projector.intrinsics, pattern_options.width, pattern_options.height),
      projector.projector_from_world, *rig.plate);
  const auto lit = projector_model.Unproject(dot);
  ASSERT_TRUE(lit.has_value());
  EXPECT_NEAR(lit->origin.z(), 0.0, 1e-9);
  const RefractiveCamera refractive(camera.Pinhole(), camera.cam_from_world, *rig.plate);
  const ProjectionResult expected = refractive.Project(lit->origin);
  ASSERT_TRUE(expected.ok());
  // Bright centroid around the expected pixel.
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double weight = 0.0;
  const int cx = static_cast<int>(std::lround(expected.pixel.x()));
  const int cy = static_cast<int>(std::lround(expected.pixel.y()));
  for (int y = cy - 8; y <= cy + 8; ++y) {
    for (int x = cx - 8; x <= cx + 8; ++x) {
      sum += render.signal_dn(y, x) * Eigen::Vector2d(x, y);
      weight += render.signal_dn(y, x);
    }
  }
  ASSERT_GT(weight, 10.0) << "the dot is not in the window";
  // The dot's image is a slightly sheared Gaussian; its centroid sits within 0.1 px of the
  // projection of the dot centre.
  EXPECT_LT((sum / weight - expected.pixel).norm(), 0.1)
      << "measured " << (sum / weight).transpose() << " expected " << expected.pixel.transpose();
}

}  // namespace
}  // namespace footscan
