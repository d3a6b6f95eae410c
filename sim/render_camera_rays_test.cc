#include "sim/render_camera_rays.h"

#include <gtest/gtest.h>

#include "calib/example_rigs.h"
#include "core/error.h"

namespace footscan {
namespace {

// The interpolated rays reproject onto the sample position through the exact forward model.
TEST(CameraRayTableTest, InterpolatedRaysReprojectWithinAThousandthOfAPixel) {
  const Rig rig = MakeExampleLabRig();
  for (const RigCamera& camera : {rig.cameras.front(), rig.cameras.back()}) {
    const PinholeCamera pinhole = camera.Pinhole();
    const CameraRayTable table(pinhole, 4);
    double max_error = 0.0;
    for (double v = -0.5; v <= camera.height - 0.5; v += 7.37) {
      for (double u = -0.5; u <= camera.width - 0.5; u += 5.91) {
        const Eigen::Vector2d xy = table.Normalized(u, v);
        const ProjectionResult back = pinhole.ProjectFromCam(Eigen::Vector3d(xy.x(), xy.y(), 1));
        ASSERT_TRUE(back.ok());
        max_error = std::max(max_error, (back.pixel - Eigen::Vector2d(u, v)).norm());
      }
    }
    EXPECT_LT(max_error, 1e-3) << camera.name;
    RecordProperty("max_error_px_" + camera.name, std::to_string(max_error));
  }
}

TEST(CameraRayTableTest, RejectsABadSpacing) {
  const PinholeCamera camera(BrownConradyIntrinsics{500, 500, 50, 40}, 100, 80);
  EXPECT_THROW(CameraRayTable(camera, 0), InvalidArgument);
}

}  // namespace
}  // namespace footscan
