// The fusion stage on depth of known surfaces: a sphere pressed onto the glass (flat contact disc)
// seen by the six pods of the lab rig, with noise on depth and normals.
#include "recon/fusion_stage.h"

#include <gtest/gtest.h>

#include <cmath>

#include "calib/example_rigs.h"
#include "core/error.h"
#include "recon/fusion_stage_synthetic.h"
#include "recon/mesh_distance.h"

namespace footscan {
namespace {

constexpr double kRadius = 0.04;
constexpr double kCentreZ = 0.03;  // the sphere is cut by the glass: a contact disc of 26.5 mm

struct Scene {
  Rig rig = MakeExampleLabRig();
  TriMesh truth = PressedEllipsoid(Eigen::Vector3d::Constant(kRadius), kCentreZ);
  std::vector<DepthMap> depth;
  Scene() {
    const MeshDistanceQuery query(truth);
    SyntheticDepthOptions options;
    options.pixel_stride = 2;
    options.depth_noise_m = 0.0002;
    options.normal_noise_rad = 0.05;
    depth = SyntheticDepthMaps(rig, query, options);
  }
};

const Scene& SharedScene() {
  static const Scene scene;
  return scene;
}

TEST(FusionStage, PressedSphereIsAccurateCompleteWatertightAndFlatOnTheGlass) {
  const Scene& scene = SharedScene();
  ASSERT_EQ(scene.depth.size(), 6u);  // 4 pods above, 2 below
  FusionOptions options;
  const FusionResult fused = FuseDepthMaps(scene.rig, scene.depth, options);
  const FusionSummary& s = fused.summary;
  SCOPED_TRACE(s.FullReport());
  EXPECT_TRUE(s.watertight());
  EXPECT_EQ(ComputeMeshStats(fused.mesh).boundary_edges, 0u);
  EXPECT_LE(fused.mesh.n_faces(), options.cleanup.target_faces);

  const MeshComparison cmp = CompareMeshes(fused.mesh, scene.truth);
  SCOPED_TRACE(cmp.BriefReport());
  EXPECT_LE(cmp.accuracy.median_m, 0.0003);
  EXPECT_LE(cmp.accuracy.p95_m, 0.0010);
  EXPECT_GE(cmp.completeness, 0.95);

  // The contact disc: every vertex inside it (2 mm from its rim) lies on the glass within 0.2 mm,
  // and nothing is below the glass.
  const double disc = std::sqrt(kRadius * kRadius - kCentreZ * kCentreZ) - 0.002;
  size_t on_disc = 0;
  double worst = 0.0, lowest = 1.0;
  for (const auto v : fused.mesh.vertices()) {
    const auto p = fused.mesh.point(v);
    lowest = std::min(lowest, p[2]);
    if (std::hypot(p[0], p[1]) < disc && p[2] < kCentreZ) {
      ++on_disc;
      worst = std::max(worst, std::abs(p[2]));
    }
  }
  EXPECT_GT(on_disc, 50u);
  EXPECT_LE(worst, 0.0002);
  EXPECT_GE(lowest, 0.0);
}

TEST(FusionStage, RejectsUnknownCameraAndEmptyInput) {
  const Scene& scene = SharedScene();
  std::vector<DepthMap> depth = {scene.depth.front()};
  depth[0].camera_id = 999;
  EXPECT_THROW(FuseDepthMaps(scene.rig, depth, FusionOptions{}), NotFound);
  depth[0] = scene.depth.front();
  depth[0].samples.clear();
  EXPECT_THROW(FuseDepthMaps(scene.rig, depth, FusionOptions{}), NotFound);
  FusionOptions bad;
  bad.tsdf.voxel_size_m = -0.001;
  EXPECT_THROW(FuseDepthMaps(scene.rig, scene.depth, bad), InvalidArgument);
}

TEST(FusionStage, VolumeBeyondTheMemoryBoundIsRefused) {
  const Scene& scene = SharedScene();
  FusionOptions options;
  options.tsdf.max_voxels = 1000;
  EXPECT_THROW(FuseDepthMaps(scene.rig, scene.depth, options), FailedPrecondition);
}

}  // namespace
}  // namespace footscan
