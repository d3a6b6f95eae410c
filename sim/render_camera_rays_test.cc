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

// The shared table is built once per camera model and equals a freshly built one.
TEST(CameraRayTableTest, SharedTableIsReusedPerModelAndEqualsAFreshOne) {
  const Rig rig = MakeExampleLabRig();
  const PinholeCamera first = rig.cameras.front().Pinhole();
  const PinholeCamera last = rig.cameras.back().Pinhole();
  const auto a = SharedCameraRayTable(first, 4);
  EXPECT_EQ(SharedCameraRayTable(first, 4).get(), a.get());  // the same object
  EXPECT_NE(SharedCameraRayTable(first, 8).get(), a.get());  // another spacing
  EXPECT_NE(SharedCameraRayTable(last, 4).get(), a.get());   // another camera
  const CameraRayTable fresh(first, 4);
  for (double v = -0.5; v <= first.height() - 0.5; v += 13.1) {
    for (double u = -0.5; u <= first.width() - 0.5; u += 11.7) {
      ASSERT_EQ(a->Normalized(u, v), fresh.Normalized(u, v)) << u << " " << v;
    }
  }
  // A changed model gets its own table.
  BrownConradyIntrinsics changed = first.intrinsics();
  changed.k1 += 1e-3;
  const PinholeCamera other(changed, first.width(), first.height());
  const auto b = SharedCameraRayTable(other, 4);
  EXPECT_NE(b.get(), a.get());
  EXPECT_NE(b->Normalized(0.0, 0.0), a->Normalized(0.0, 0.0));
  // More models than the cache keeps: the oldest is rebuilt, still equal.
  for (size_t i = 0; i < kMaxSharedRayTables + 1; ++i) {
    BrownConradyIntrinsics k = first.intrinsics();
    k.fx += 1.0 + static_cast<double>(i);
    SharedCameraRayTable(PinholeCamera(k, 64, 48), 4);
  }
  const auto again = SharedCameraRayTable(first, 4);
  EXPECT_EQ(again->Normalized(100.3, 200.7), fresh.Normalized(100.3, 200.7));
}

}  // namespace
}  // namespace footscan
